"""The local model's branches (``dr.if_stmt``) change the work, never the image.

The pixel kernel shades only where the camera ray hit something, and in a scene with both
lighting models (or several shading modes) each lobe (pipeline) is a branch of its own: a
packet of samples that needs only one side skips the other. With symbolic conditionals off
Dr.Jit evaluates both sides of every branch and selects, as the kernel did before the
branches: the images must be identical to the last bit, in every preset and shading, with
shadow rays too. And a packet that misses everything is black.
"""

from __future__ import annotations

from dataclasses import replace

import drjit as dr
import numpy as np
import pytest

from lightcheck import localmodel
from lightcheck.localmodel.config import PRESETS

# Phong ivory and a Blinn-Phong board (two lobes), a flat, a Gouraud and a Phong object (three
# pipelines), sky around them (misses), a point and a spot light
SCENE = """
format = 2
title = "branches"
[camera]
eye = [0.0, 2.5, 6.0]
target = [0.0, 0.5, 0.0]
fov = 50.0
resolution = [40, 24]
spp = 2
[ambient]
color = [0.05, 0.05, 0.05]
[materials.ivory]
kd = [0.7, 0.65, 0.55]
ks = [0.3, 0.3, 0.3]
shininess = 40.0
[materials.board]
model = "blinn-phong"
kd = [0.35, 0.3, 0.25]
ks = [0.2, 0.2, 0.2]
shininess = 80.0
[[objects]]
shape = "plane"
material = "board"
scale = [2.0, 1.0, 2.0]
[[objects]]
shape = "sphere"
detail = 10
material = "ivory"
translate = [-1.2, 0.5, 0.0]
scale = [0.5, 0.5, 0.5]
{shading_a}
[[objects]]
shape = "pawn"
material = "ivory"
translate = [0.0, 0.0, 0.0]
scale = [0.5, 0.5, 0.5]
{shading_b}
[[objects]]
shape = "sphere"
detail = 10
material = "board"
translate = [1.2, 0.5, 0.0]
scale = [0.5, 0.5, 0.5]
[[lights]]
type = "point"
position = [1.5, 2.5, 1.5]
color = [6.0, 6.0, 6.0]
[[lights]]
type = "spot"
position = [-1.5, 3.0, 1.0]
target = [0.0, 0.0, 0.0]
cutoff = 30.0
color = [8.0, 8.0, 8.0]
"""

MIXED = {"shading_a": 'shading = "flat"', "shading_b": 'shading = "gouraud"'}
PLAIN = {"shading_a": "", "shading_b": ""}


def render(scene, config, symbolic: bool) -> np.ndarray:
    with dr.scoped_set_flag(dr.JitFlag.SymbolicConditionals, symbolic):
        return localmodel.Renderer(scene, config=config).render()


@pytest.mark.parametrize("preset", ["physical", "classic", "naive"])
@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat", "mixed"])
def test_branches_give_the_image_both_sides_and_select_give(scene_from, preset, shading):
    scene = scene_from(SCENE.format(**(MIXED if shading == "mixed" else PLAIN)))
    config = PRESETS[preset] if shading == "mixed" else replace(PRESETS[preset], shading=shading)
    branched = render(scene, config, symbolic=True)
    selected = render(scene, config, symbolic=False)
    assert branched.max() > 0 and (branched == 0).any()  # lit objects and black sky
    assert np.array_equal(branched, selected)


def test_branches_with_shadow_rays(scene_from):
    scene = scene_from(SCENE.format(**MIXED))
    config = replace(PRESETS["physical"], shadows=True)
    assert np.array_equal(render(scene, config, True), render(scene, config, False))


def test_a_frame_that_misses_everything_is_black(scene_from):
    away = SCENE.format(**PLAIN).replace("target = [0.0, 0.5, 0.0]", "target = [0.0, 2.5, 20.0]")
    image = localmodel.Renderer(scene_from(away), config=PRESETS["physical"]).render()
    assert image.shape == (24, 40, 3) and not image.any()
