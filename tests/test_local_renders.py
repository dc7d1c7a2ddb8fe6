"""A scene's local renders are made once per (scene, config), their figures once per image content."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lightcheck import localmodel, scenes
from lightcheck.localmodel import PRESETS
from lightcheck.runs.local_renders import LocalRenders

MATTE = """
title = "a matte sphere"
[camera]
eye = [0.0, 1.0, 4.0]
target = [0.0, 0.5, 0.0]
fov = 40.0
resolution = [32, 24]
spp = 2
[materials.m]
kd = [0.6, 0.4, 0.3]
[[objects]]
shape = "sphere"
detail = 12
material = "m"
translate = [0.0, 0.5, 0.0]
[[lights]]
type = "point"
position = [1.0, 2.0, 2.0]
color = [4.0, 4.0, 4.0]
"""


def test_equal_renders_and_equal_images_are_measured_once():
    scene = scenes.loads(MATTE, "matte.toml")
    renders = LocalRenders(repeats=1)
    physical = PRESETS["physical"]
    ref = localmodel.Renderer(scene, config=replace(physical, shading="flat")).render()
    a = renders.measure(scene, physical, ref, hdr_flip=True)
    again = renders.measure(scene, physical, ref, hdr_flip=False)  # the HDR figures hold these
    assert renders.rendered == 1 and renders.reused == 1 and again[2] is a[2]
    # no specular material: the specular switch changes the config, not the image
    classic_specular = replace(physical, specular="classic")
    b = renders.measure(scene, classic_specular, ref, hdr_flip=True)
    assert renders.rendered == 2 and np.array_equal(a[0], b[0])
    assert b[2] is a[2] and renders.figures_reused == 2
    # a switch that changes the image gets its own figures
    c = renders.measure(scene, replace(physical, shading="gouraud"), ref, hdr_flip=True)
    assert c[2] is not a[2] and c[2].headline.ssim != a[2].headline.ssim
    assert renders.figures_reused == 2
