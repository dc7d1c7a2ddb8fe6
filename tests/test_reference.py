"""The Mitsuba reference: analytic checks, the integrator plan, and the cache."""

from __future__ import annotations

import math

import mitsuba as mi
import numpy as np
import pytest

from lightcheck import reference, scenes
from lightcheck.reference import cache
from lightcheck.scenes import stage as stage_module

PLANE = """
title = "plane under a light"
[camera]
eye = [0.0, 12.0, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 30.0
resolution = [48, 48]
spp = 8
[materials.white]
kd = [0.8, 0.8, 0.8]
[[objects]]
shape = "plane"
material = "white"
scale = [4.0, 1.0, 4.0]
[effects]
shadows = true
"""


def positions(scene) -> np.ndarray:
    """Mean world-space hit position per pixel (Mitsuba's ``aov`` integrator, same sampler)."""
    stage = stage_module.load(scene)
    aov = mi.load_dict({"type": "aov", "aovs": "p:position"})
    return np.array(mi.render(stage, integrator=aov), dtype=np.float64)[..., :3]


def with_light(light: str):
    return scenes.loads(PLANE + light, "plane.toml")


def test_point_light_falls_off_as_inverse_square():
    h, c, kd = 2.0, 5.0, 0.8
    scene = with_light(f'[[lights]]\ntype = "point"\nposition = [0.0, {h}, 0.0]\ncolor = [{c}, {c}, {c}]\n')
    image = reference.Renderer(scene).render()
    p = positions(scene)
    d2 = p[..., 0] ** 2 + h**2 + p[..., 2] ** 2
    expected = kd * c * (h / np.sqrt(d2)) / d2  # kd/pi * (pi C) cos / d^2
    np.testing.assert_allclose(image[..., 1], expected, rtol=2e-3)


def test_directional_light_follows_the_cosine():
    scene = with_light('[[lights]]\ntype = "directional"\ndirection = [1.0, -1.0, 0.0]\n')
    image = reference.Renderer(scene).render()
    expected = 0.8 * math.cos(math.radians(45.0))
    np.testing.assert_allclose(image[..., 0], expected, rtol=1e-5)


def test_spot_falloff_at_known_angles():
    h, cutoff, beam = 2.0, 40.0, 20.0
    scene = with_light(
        f'[[lights]]\ntype = "spot"\nposition = [0.0, {h}, 0.0]\n'
        f"target = [0.0, 0.0, 0.0]\ncutoff = {cutoff}\nbeam = {beam}\n"
    )
    image = reference.Renderer(scene).render()[..., 0]
    p = positions(scene)
    r = np.hypot(p[..., 0], p[..., 2])
    theta = np.degrees(np.arctan2(r, h))
    d2 = r**2 + h**2
    lambert = 0.8 * (h / np.sqrt(d2)) / d2
    falloff = np.clip((cutoff - theta) / (cutoff - beam), 0.0, 1.0)
    # Away from the cone's edges, where a pixel's samples straddle two regimes. In the
    # ramp the falloff is curved in image space, so a pixel's mean differs from the value
    # at its mean position by up to ~3e-4 here; a cosine-linear ramp would be off by 4e-3.
    for lo, hi in ((0.0, beam - 2.0), (beam + 2.0, cutoff - 2.0), (cutoff + 2.0, 90.0)):
        mask = (theta > lo) & (theta < hi)
        assert mask.sum() > 20
        np.testing.assert_allclose(image[mask], (lambert * falloff)[mask], rtol=5e-3, atol=5e-4)


def test_emitter_sum_equals_mitsubas_direct_for_one_light():
    """lc_direct samples every emitter once; with one delta light that is Mitsuba's ``direct``."""
    scene = scenes.loads(
        PLANE.replace('shape = "plane"', 'shape = "sphere"\ndetail = 64')
        .replace("scale = [4.0, 1.0, 4.0]", "scale = [1.0, 1.0, 1.0]")
        .replace(
            "[effects]",
            "[materials.glossy]\nkd = [0.3, 0.2, 0.1]\n"
            "ks = [0.5, 0.5, 0.5]\nshininess = 20.0\n"
            '[[objects]]\nshape = "plane"\nmaterial = "glossy"\n'
            "translate = [0.0, -1.0, 0.0]\nscale = [4.0, 1.0, 4.0]\n"
            "[effects]",
        )
        + '[[lights]]\ntype = "point"\nposition = [1.5, 3.0, 1.0]\n'
        "color = [8.0, 8.0, 8.0]\n",
        "sphere.toml",
    )
    ours = reference.Renderer(scene)
    assert ours.plan.integrator == "lc_direct"
    theirs = mi.load_dict({"type": "direct", "emitter_samples": 1, "bsdf_samples": 0, "hide_emitters": True})
    a = ours.render()
    b = np.array(mi.render(ours.stage, integrator=theirs, spp=ours.spp, seed=0))[..., :3]
    assert (a == 0).mean() > 0.05  # the sphere's shadow is on the plane
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize(
    "extra, integrator, spp, converge",
    [
        ('[[lights]]\ntype = "point"\nposition = [0.0, 3.0, 0.0]\n', "lc_direct", 8, False),
        ('[[lights]]\ntype = "area"\nposition = [0.0, 3.0, 0.0]\nradius = 0.5\n', "direct", 256, True),
        ("[ambient]\ncolor = [0.1, 0.1, 0.1]\n", "direct", 256, True),
        ("[effects]\nindirect = true\n", "path", 1024, True),
        ("[reference]\nspp = 33\n", "lc_direct", 33, False),
        ("[ambient]\ncolor = [0.1, 0.1, 0.1]\n[reference]\nspp = 64\n", "direct", 64, False),
    ],
)
def test_plan_follows_the_effects(extra, integrator, spp, converge):
    """Monte Carlo plans converge by measurement (``spp`` is then the nominal single render)."""
    text = PLANE.replace("[effects]\nshadows = true\n", "") + extra
    p = reference.plan(scenes.loads(text))
    assert (p.integrator, p.spp, p.converge) == (integrator, spp, converge)
    assert p.reason
    assert ("converged by measurement" in p.reason) == converge


def test_no_shadows_means_no_shadow_rays():
    text = (
        PLANE.replace("shadows = true", "shadows = false")
        + '[[lights]]\ntype = "point"\nposition = [0.0, 3.0, 0.0]\n'
    )
    p = reference.plan(scenes.loads(text))
    assert p.integrator == "lc_direct"
    assert p.integrator_dict(scenes.loads(text)) == {"type": "lc_direct", "shadows": False}


def test_delta_lights_never_get_more_than_one_emitter_sample():
    """mitsuba3 #1861: emitter_samples > 1 multiplies delta lights."""
    for extra in (
        '[[lights]]\ntype = "point"\nposition = [0.0, 3.0, 0.0]\n[ambient]\ncolor = [0.1, 0.1, 0.1]\n',
    ):
        scene = scenes.loads(PLANE + extra)
        d = reference.plan(scene).integrator_dict(scene)
        assert d.get("emitter_samples", 1) == 1


@pytest.fixture
def tmp_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path))
    return tmp_path / "reference"


def test_cache_hit_and_corruption(tmp_cache):
    scene = with_light('[[lights]]\ntype = "point"\nposition = [0.0, 2.0, 0.0]\n')
    first, meta1 = reference.render_cached(scene)
    assert not meta1["cached"]
    second, meta2 = reference.render_cached(scene)
    assert meta2["cached"]
    np.testing.assert_array_equal(first, second)

    exr = tmp_cache / f"{meta1['key']}.exr"
    exr.write_bytes(exr.read_bytes()[: exr.stat().st_size // 2])  # truncate it
    third, meta3 = reference.render_cached(scene)
    assert not meta3["cached"]
    np.testing.assert_array_equal(first, third)

    (tmp_cache / f"{meta1['key']}.json").write_text("{not json")
    assert not reference.render_cached(scene)[1]["cached"]
    np.testing.assert_array_equal(reference.render(scene), first)  # the plain API: the image


def test_cache_key_ignores_local_settings_and_text_but_not_physics():
    scene = with_light('[[lights]]\ntype = "point"\nposition = [0.0, 2.0, 0.0]\n')
    k = cache.key(scene, 8, "llvm_ad_rgb")
    same = scenes.with_overrides(scene, {"local.shading": "flat", "title": "other", "expect.ssim": 0.5})
    assert cache.key(same, 8, "llvm_ad_rgb") == k
    moved = scenes.with_overrides(scene, {"lights.0.position": [0.0, 2.5, 0.0]})
    assert cache.key(moved, 8, "llvm_ad_rgb") != k
    assert cache.key(scene, 16, "llvm_ad_rgb") != k
    assert cache.key(scene, 8, "cuda_ad_rgb") != k
