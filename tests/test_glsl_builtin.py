"""The built-in GLSL shaders against the Dr.Jit local model: flat, Gouraud and Phong shading,
each light type, the lecture's classic switches and the physical ones.

Both render the same sample grid (testkit/glsl_agreement.py), so away from silhouettes they
must agree to float rounding; the brief's bound is a median |diff| below 1e-3.
"""

from __future__ import annotations

import numpy as np
import pytest

from lightcheck import glsl
from testkit.glsl_agreement import agreement, lecture_scene

LIGHTS = {
    "directional": """[[lights]]
type = "directional"
direction = [-1.0, -1.2, -0.8]
color = [0.8, 0.8, 0.75]
""",
    "point": """[[lights]]
type = "point"
position = [1.5, 2.0, 2.0]
color = [0.9, 0.85, 0.8]
""",
    "spot": """[[lights]]
type = "spot"
position = [0.5, 3.0, 1.5]
target = [0.0, 0.0, 0.0]
cutoff = 28.0
beam = 18.0
color = [1.0, 0.95, 0.9]
""",
}

SCENE = """
title = "glsl vs local: {shading}, {light}"
[camera]
eye = [0.5, 2.0, 5.0]
target = [0.0, 0.2, 0.0]
fov = 40.0
resolution = [64, 48]
spp = 16
[ambient]
color = [{ambient}, {ambient}, {ambient}]
[materials.red]
kd = [0.6, 0.15, 0.1]
ks = [0.4, 0.4, 0.4]
shininess = 24.0
[materials.floor]
model = "blinn-phong"
kd = [0.4, 0.4, 0.45]
ks = [0.2, 0.2, 0.2]
shininess = 60.0
[[objects]]
shape = "plane"
material = "floor"
detail = 4
translate = [0.0, -0.6, 0.0]
scale = [3.0, 1.0, 3.0]
[[objects]]
shape = "sphere"
detail = 16
material = "red"
translate = [-0.4, 0.2, 0.0]
rotate = [0.0, 0.0, 1.0, 30.0]
scale = [1.2, 0.6, 0.8]
[[objects]]
shape = "pawn"
detail = 16
material = "red"
translate = [1.2, -0.6, -0.5]
scale = [0.5, 0.5, 0.5]
{lights}
[effects]
shadows = false
[local]
preset = "{preset}"
shading = "{shading}"
"""


def make_scene(scene_from, shading, light, preset="classic", ambient=0.05):
    text = SCENE.format(shading=shading, light=light, lights=LIGHTS[light], preset=preset, ambient=ambient)
    scene = scene_from(text)
    return lecture_scene(scene) if preset == "classic" else scene


@pytest.mark.parametrize("light", sorted(LIGHTS))
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_classic_agrees_with_local_model(scene_from, shading, light):
    a = agreement(make_scene(scene_from, shading, light))
    print(
        f"classic {shading:8s} {light:12s} median {a['median']:.2e} p99 {a['p99']:.2e} "
        f"interior {a['interior']:.2f} band {a['band']:.2f} (band median {a['band_median']:.2e}, "
        f"max {a['band_max']:.2e})"
    )
    assert a["interior"] > 0.2 and a["band"] < 0.4
    assert a["median"] < 1e-3  # the brief's bound
    assert a["p99"] < 1e-4  # the same sample grid: float rounding
    assert a["image"].max() > 0.3  # lit, not black


@pytest.mark.parametrize("light", sorted(LIGHTS))
def test_physical_switches_agree_with_local_model(scene_from, light):
    """Normalized specular, 1/d^2, smooth spot, HDR, one-sided: the local model's physical
    preset (no ambient: its ambient term is not built into the shaders)."""
    scene = make_scene(scene_from, "phong", light, preset="physical", ambient=0.0)
    a = agreement(scene)
    print(f"physical {light:12s} median {a['median']:.2e} p99 {a['p99']:.2e}")
    assert a["median"] < 1e-3 and a["p99"] < 1e-4


def test_switches_change_the_image(scene_from):
    """Each #define switch acts (so the agreement above is not vacuous)."""
    scene = make_scene(scene_from, "phong", "spot")
    base = glsl.Renderer(scene, config=glsl.from_scene(scene)).render()
    for change in (
        {"specular": "normalized"},
        {"attenuation": "inverse-square"},
        {"spot": "smooth"},
    ):  # clamp: test_hdr_values_are_not_clipped
        other = glsl.Renderer(scene, config=glsl.from_scene(scene, **change)).render()
        assert np.abs(other - base).max() > 1e-2, change


def test_hdr_values_are_not_clipped(scene_from):
    """Float32 targets: without the clamp a bright light gives values above 1."""
    scene = make_scene(scene_from, "phong", "point")
    scene = scene.model_copy(
        update={"lights": [scene.lights[0].model_copy(update={"color": (20.0, 20.0, 20.0)})]}
    )
    image = glsl.Renderer(scene, config=glsl.from_scene(scene, clamp=False)).render()
    assert image.max() > 5.0
    clamped = glsl.Renderer(scene, config=glsl.from_scene(scene)).render()
    assert clamped.max() <= 1.0


def test_supersampling_factor():
    assert glsl.renderer.supersampling(16, 64, 48) == (4, 1)
    assert glsl.renderer.supersampling(17, 64, 48) == (5, 1)
    assert glsl.renderer.supersampling(1, 64, 48) == (1, 1)
    q, t = glsl.renderer.supersampling(256, 2048, 2048)  # 16x would be 32768^2 pixels
    assert q * t >= 16 and q * q * 2048 * 2048 <= glsl.renderer.MAX_SUPERSAMPLED_PIXELS


def test_several_passes_agree_with_one(scene_from):
    """Sub-pixel passes (t > 1, forced by a small memory cap) give the same grid average."""
    scene = make_scene(scene_from, "phong", "directional")
    one = glsl.Renderer(scene).render()
    old = glsl.renderer.MAX_SUPERSAMPLED_PIXELS
    glsl.renderer.MAX_SUPERSAMPLED_PIXELS = 64 * 48 * 4  # q = 2, t = 2
    try:
        r = glsl.Renderer(scene)
        assert (r.q, r.t) == (2, 2)
        four = r.render()
    finally:
        glsl.renderer.MAX_SUPERSAMPLED_PIXELS = old
    assert np.abs(four - one).max() < 1e-4  # summation order: float rounding
