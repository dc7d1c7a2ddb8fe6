"""The hard cases of issue 6 in the reference (Mitsuba 3 with our BSDFs and integrators).

Mitsuba's point and spot emitters divide by d^2: a light lying on the shaded point
gives inf (d < 5e-20) or NaN (d = 0, where the direction is 0/0). The reference drops
such a contribution (``lc_direct``) or sample (``emitter_sum.finite`` around Mitsuba's
``direct`` and ``path``); these tests put a light *exactly* on Mitsuba's own hit point.
The BSDFs' hard cases (grazing wi, shininess 0 .. 1e6, pdf > 0 where eval > 0, no NaN
weight) are in test_bsdfs.py and, as properties, in test_properties.py.
"""

from __future__ import annotations

import mitsuba as mi
import numpy as np
import pytest

from lightcheck import localmodel, reference
from lightcheck.reference import emitter_sum
from local_helpers import PHYSICAL, physical, to_rays
from stress_helpers import (
    finite_nonnegative,
    local_rays,
    reduced,
    reference_hit_points,
    reference_rays,
    scene_of,
)
from test_stress_local import DIRECTIONAL, floor_scene, rays_to, unit

AMBIENT = (0.05, 0.05, 0.05)


def _with(scene, **changes):
    data = scene.model_dump(exclude_none=True)
    data.update(changes)
    return scene_of(data)


def _light(kind, position, color=(2.0, 2.0, 2.0), axis=(0.0, -1.0, 0.0)):
    light = {"type": kind, "position": [float(x) for x in position], "color": list(color)}
    if kind == "spot":
        light.update(target=[float(p + a) for p, a in zip(position, axis)], cutoff=40.0)
    return light


@pytest.mark.parametrize("kind", ["point", "spot"])
@pytest.mark.parametrize("effects", ["lc_direct", "direct", "path"])
def test_light_exactly_on_the_shaded_point(kind, effects):
    base = floor_scene([DIRECTIONAL])
    if effects != "lc_direct":
        base = _with(base, ambient={"color": list(AMBIENT)})  # a non-delta emitter: direct
    if effects == "path":
        base = _with(base, effects={"indirect": True, "max_depth": 3})
    o, d = rays_to(base, np.array([[0.5, 0.0, 0.5], [-0.7, 0.0, 1.1]]))
    p = reference_hit_points(base, o, d)
    for i in range(len(p)):
        scene = _with(base, lights=[_light(kind, p[i]), DIRECTIONAL])
        assert reference.plan(scene).integrator == effects
        assert np.array_equal(reference_hit_points(scene, o[i : i + 1], d[i : i + 1])[0], p[i])
        # Mitsuba's own emitter sample there: direction 0/0, weight inf or NaN
        r = reference.Renderer(scene, spp=1)
        si = r.stage.ray_intersect(to_rays(o[i : i + 1], d[i : i + 1]))
        emitter = [e for e in r.stage.emitters() if not e.is_environment()][0]
        ds, weight = emitter.sample_direction(si, mi.Point2f(0.5, 0.5))
        assert not np.all(np.isfinite(np.array(weight))) or not np.all(np.isfinite(np.array(ds.d)))
        # 256 samples of that one ray: Mitsuba's direct and path pick one emitter per sample
        many = np.repeat(o[i : i + 1], 256, axis=0), np.repeat(d[i : i + 1], 256, axis=0)
        got = reference_rays(scene, *many)
        assert np.all(np.isfinite(got)) and np.all(got >= 0), (effects, got)
        if effects == "lc_direct":
            # the light on the point is dropped; the directional light is still there
            np.testing.assert_allclose(got, reference_rays(base, *many), rtol=1e-6)


@pytest.mark.parametrize("kind", ["point", "spot"])
def test_light_approaching_the_surface_becomes_directional(kind):
    """d^2 * L(d) -> the directional light from the approach direction (pi C irradiance)."""
    points = np.array([[0.001, 0.0, 0.002], [-0.0007, 0.0, 0.0011]])
    base = floor_scene([DIRECTIONAL], shininess=20.0)
    o, d = rays_to(base, points)
    p = reference_hit_points(base, o, d).astype(np.float64)
    u = unit([0.3, 1.0, -0.2])
    color = (2.0, 1.5, 1.0)
    directional = _with(base, lights=[{"type": "directional", "direction": list(-u), "color": list(color)}])
    expected = reference_rays(directional, o, d)
    assert expected.min() > 0.05
    for dist in (1e-1, 1e-3, 1e-6):
        got = np.array(
            [
                reference_rays(
                    _with(base, lights=[_light(kind, p[i] + dist * u, color, -u)]), o[i : i + 1], d[i : i + 1]
                )[0]
                for i in range(len(p))
            ]
        )
        np.testing.assert_allclose(got * dist**2, expected, rtol=1e-5 + 1e-8 / dist)


def test_light_1e20_away_delivers_nothing_and_1e19_a_finite_trace():
    u = unit([0.4, 1.0, 0.3])
    o, d = rays_to(floor_scene([DIRECTIONAL]), np.array([[0.5, 0.0, 0.5], [-1.0, 0.0, 2.0]]))
    for dist, most in ((1e20, 0.0), (1e19, 1e-36)):
        scene = floor_scene([{"type": "point", "position": list(dist * u), "color": [1.0, 1.0, 1.0]}])
        got = reference_rays(scene, o, d)
        assert np.all(np.isfinite(got)) and got.max() <= most
        np.testing.assert_allclose(got, local_rays(scene, PHYSICAL, o, d), atol=1e-37)


@pytest.mark.parametrize(
    "cutoff,beam", [(30.0, 30.0), (30.0, 30.0 - 1e-4), (0.5, 0.25), (1e-3, 0.0), (90.0, 90.0), (90.0, 67.5)]
)
def test_spot_extremes_agree_with_the_local_model(cutoff, beam):
    """beam = cutoff (Mitsuba's 1/(cutoff - beam) is inf: a hard edge), tiny and 90 degree cones.

    Rays aimed at floor points at angles around the cone's edge; both renderers in the
    physical preset (smooth falloff, 1/d^2): equal but for the edge itself, where float32
    cos/acos put a point on either side.
    """
    spot = {
        "type": "spot",
        "position": [0.0, 1.0, 0.0],
        "target": [0.0, 0.0, 0.0],
        "cutoff": cutoff,
        "beam": beam,
        "color": [1.0, 1.0, 1.0],
    }
    scene = _with(
        floor_scene([spot], ks=(0.0, 0.0, 0.0)),
        camera={
            "eye": [0.0, 3.0, 0.01],
            "target": [0.0, 0.0, 0.0],
            "fov": 40.0,
            "resolution": [16, 16],
            "spp": 1,
        },
    )
    theta = np.radians(
        np.concatenate(
            [np.linspace(0.0, min(cutoff + 5.0, 70.0), 400), cutoff + np.linspace(-1e-3, 1e-3, 41)]
        )
    )
    theta = theta[theta < np.radians(70.0)]  # on the floor (tan 70 < 3)
    points = np.stack([np.tan(theta), np.zeros_like(theta), np.zeros_like(theta)], axis=1)
    o, d = rays_to(scene, points)
    ref, local = reference_rays(scene, o, d), local_rays(scene, PHYSICAL, o, d)
    assert finite_nonnegative(ref) and finite_nonnegative(local)
    full = local_rays(_with(scene, lights=[{**spot, "cutoff": 90.0, "beam": 90.0}]), PHYSICAL, o, d)
    f_ref, f_local = ref[:, 0] / full[:, 0], local[:, 0] / full[:, 0]  # the two falloffs
    # float32 cosines near 1 are 6e-8 apart: an angle is known to ~6e-8 / sin(theta), the
    # ramp (width cutoff - beam) to that over the width; a point on the edge may fall either way
    width = np.radians(cutoff - beam)
    tol = 1e-5 + (16 * 6e-8 / (np.sin(np.maximum(theta, 1e-9)) * width) if width > 0 else 0.0)
    edge = np.abs(theta - np.radians(cutoff)) < 1e-4
    assert np.all(np.abs(f_ref - f_local)[~edge] <= np.broadcast_to(tol, theta.shape)[~edge])
    lit = ref[:, 0] > 0
    if cutoff < 1e-2:
        assert not lit.any()  # cos(cutoff) rounds to 1: nothing is lit
    else:
        assert lit[theta < np.radians(cutoff) * 0.99].all() and not lit[theta > np.radians(cutoff)].any()


def test_finite_wrapper_changes_nothing_elsewhere():
    """emitter_sum.finite around Mitsuba's direct: the same image where nothing overflows."""
    scene = reduced(
        _with(floor_scene([DIRECTIONAL, _light("point", (0.3, 1.0, 0.2))]), ambient={"color": list(AMBIENT)}),
        24,
        16,
        2,
    )
    r = reference.Renderer(scene, spp=4)
    assert isinstance(r.integrator, emitter_sum.FiniteIntegrator)
    wrapped = r.render()
    raw = np.array(mi.render(r.stage, integrator=r.integrator.inner, spp=4, seed=0))[..., :3]
    np.testing.assert_array_equal(wrapped, raw)
    lc = reference.Renderer(floor_scene([DIRECTIONAL]))
    assert emitter_sum.finite(lc.integrator) is lc.integrator


def test_reference_light_on_surface_scene_renders_finite_at_every_sample():
    """light_on_surface.toml through both integrators, many samples, no NaN anywhere."""
    from lightcheck import scenes

    scene = reduced(scenes.load(scenes.LIBRARY_DIR / "stress" / "light_on_surface.toml"), 48, 32, 4)
    for extra in ({}, {"ambient": {"color": list(AMBIENT)}}):
        image = reference.Renderer(_with(scene, **extra), spp=4).render()
        assert finite_nonnegative(image)
    assert finite_nonnegative(localmodel.Renderer(scene, config=physical(interpolate="all")).render())
