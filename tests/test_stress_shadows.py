"""Shadow rays without self-shadowing: no acne, and the terminator handled.

The local model casts shadow rays as an extension (``[local] shadows = true``). Its two
measures (localmodel/shadows.py): the shading point is lifted onto its triangle's vertex
tangent planes (Hanika, Ray Tracing Gems II, 2021) against the terminator artifact, and
the ray starts 1e-4 + 16 ulps of p (along the normal) off the surface against acne.
The reference's ``lc_direct`` uses the same offset (Mitsuba's own is 8.9e-5 (1 + max|p|),
8.9 units at 1e5). Each measure is shown to matter: without it the same test fails.
"""

from __future__ import annotations

import numpy as np
import pytest

from lightcheck import localmodel, reference, scenes
from local_helpers import NumpyLocal, cast, physical, ray_sphere, render_recorded
from stress_helpers import reduced, scene_of

LIGHTS = {
    "overhead": {"type": "directional", "direction": [-0.3, -1.0, -0.2], "color": [1.0, 1.0, 1.0]},
    "grazing": {"type": "directional", "direction": [-1.0, -0.02, -0.3], "color": [1.0, 1.0, 1.0]},
    "point_low": {"type": "point", "position": [0.4, 0.05, 0.3], "color": [1.0, 1.0, 1.0]},
    "spot": {
        "type": "spot",
        "position": [0.4, 2.0, 0.0],
        "target": [0.4, 0.0, 0.0],
        "cutoff": 60.0,
        "color": [3.0, 3.0, 3.0],
    },
}


def _lit_plane(offset, light, tilt, size, shadows=True):
    light = dict(light)
    for key in ("position", "target"):
        if key in light:
            light[key] = [light[key][0] + offset, *light[key][1:]]
    return scene_of(
        {
            "title": "plane",
            "camera": {
                "eye": [offset, 3.0, 4.0],
                "target": [offset, 0.0, 0.0],
                "fov": 50.0,
                "resolution": [48, 48],
                "spp": 1,
            },
            "materials": {"m": {"kd": [0.6, 0.6, 0.6], "ks": [0.3, 0.3, 0.3], "shininess": 20.0}},
            "objects": [
                {
                    "shape": "plane",
                    "detail": 5,
                    "material": "m",
                    "translate": [offset, 0.0, 0.0],
                    "rotate": [0.3, 0.0, 1.0, tilt],
                    "scale": [size, 1.0, size],
                }
            ],
            "lights": [light],
            "effects": {"shadows": shadows},
        }
    )


CASES = [
    (offset, light, tilt, size)
    for offset in (0.0, 1e5)
    for light in LIGHTS
    for tilt, size in ((0.0, 3.0), (-12.0, 3.0), (-12.0, 1000.0))
]


@pytest.mark.parametrize("offset,light,tilt,size", CASES)
def test_no_shadow_acne_on_a_lit_plane(offset, light, tilt, size):
    """Nothing occludes a lone plane: shadows on equals shadows off, in every pipeline and
    in the reference, at the origin and 1e5 away, flat and tilted, 6 and 2000 units wide."""
    scene = _lit_plane(offset, LIGHTS[light], tilt, size)
    lit = 0
    for shading in ("phong", "gouraud", "flat"):
        off = localmodel.Renderer(scene, config=physical(shading=shading)).render()
        on = localmodel.Renderer(scene, config=physical(shading=shading, shadows=True)).render()
        assert np.array_equal(on, off), (shading, int((on != off).any(axis=2).sum()))
        lit = max(lit, int((off.max(axis=2) > 0).sum()))
    assert lit > 500
    ref_off = reference.Renderer(_lit_plane(offset, LIGHTS[light], tilt, size, shadows=False)).render()
    ref_on = reference.Renderer(scene).render()
    assert np.array_equal(ref_on, ref_off)


def test_acne_appears_without_the_offset(monkeypatch):
    """The acne test detects acne: with a zero offset both renderers shadow the plane itself."""
    from lightcheck.localmodel import shadows
    from lightcheck.reference import emitter_sum

    scene = _lit_plane(0.0, LIGHTS["overhead"], -12.0, 3.0)
    monkeypatch.setattr(shadows, "epsilon", lambda p, n: 0.0 * p.x)
    monkeypatch.setattr(emitter_sum, "_epsilon", lambda p, n: 0.0 * p.x)
    off = localmodel.Renderer(scene, config=physical()).render()
    on = localmodel.Renderer(scene, config=physical(shadows=True)).render()
    assert (on != off).any(axis=2).mean() > 0.05
    ref_off = reference.Renderer(_lit_plane(0.0, LIGHTS["overhead"], -12.0, 3.0, shadows=False)).render()
    assert (reference.Renderer(scene).render() != ref_off).any(axis=2).mean() > 0.05


def _coarse_sphere(offset, detail, direction):
    return scene_of(
        {
            "title": "coarse",
            "camera": {
                "eye": [offset, 0.0, 4.0],
                "target": [offset, 0.0, 0.0],
                "fov": 40.0,
                "resolution": [48, 48],
                "spp": 2,
            },
            "materials": {"m": {"kd": [0.6, 0.6, 0.6], "ks": [0.3, 0.3, 0.3], "shininess": 20.0}},
            "objects": [
                {"shape": "sphere", "detail": detail, "material": "m", "translate": [offset, 0.0, 0.0]}
            ],
            "lights": [{"type": "directional", "direction": direction, "color": [1.0, 1.0, 1.0]}],
        }
    )


TERMINATOR_CASES = [
    (offset, detail, direction)
    for offset in (0.0, 1e5)
    for detail in (4, 6, 8)
    for direction in ([1.0, 0.0, -0.3], [1.0, 0.5, -0.3], [-0.3, -1.0, -0.3])
]


@pytest.mark.parametrize("offset,detail,direction", TERMINATOR_CASES)
def test_terminator_a_lone_coarse_sphere_does_not_shadow_itself(offset, detail, direction):
    """A convex object alone occludes nothing: shadows on equals off, even with 4 segments."""
    scene = _coarse_sphere(offset, detail, direction)
    for shading in ("phong", "gouraud", "flat"):
        off = localmodel.Renderer(scene, config=physical(shading=shading)).render()
        on = localmodel.Renderer(scene, config=physical(shading=shading, shadows=True)).render()
        assert np.array_equal(on, off), (shading, int((on != off).any(axis=2).sum()))


def test_terminator_artifact_appears_without_the_lift(monkeypatch):
    """Without Hanika's lift, Phong-shaded points on back-facing facets shadow themselves."""
    from lightcheck.localmodel import phong

    monkeypatch.setattr(phong, "terminator_offset", lambda p, *args: p)
    differing = 0
    for detail, direction in ((4, [1.0, 0.0, -0.3]), (8, [1.0, 0.0, -0.3]), (8, [-0.3, -1.0, -0.3])):
        scene = _coarse_sphere(0.0, detail, direction)
        off = localmodel.Renderer(scene, config=physical()).render()
        on = localmodel.Renderer(scene, config=physical(shadows=True)).render()
        differing += int((on != off).any(axis=2).sum())
    assert differing > 100


def test_shadows_only_where_truly_occluded():
    """terminator.toml: the coarse sphere is darkened only where the segment to the light
    passes through the small ball (a sphere of radius 0.3 that its mesh lies within)."""
    scene = reduced(scenes.load(scenes.LIBRARY_DIR / "stress" / "terminator.toml"), 64, 48, 1)
    config = physical(shadows=True)
    rec_on, renderer = render_recorded(scene, config)
    rec_off, _ = render_recorded(scene, physical())
    on, off = rec_on.colors, rec_off.colors
    hits = cast(renderer.stage, rec_on.o, rec_on.d, rec_on.maxt)
    big = hits.valid & (hits.obj == 0)
    light, centre, radius = np.array([4.0, 2.0, 4.0]), np.array([1.07, 0.53, 1.07]), 0.3

    def miss(p):
        """How far the segment p -> light passes from the ball's centre."""
        seg = light - p
        s = np.clip(((centre - p) * seg).sum(axis=1) / (seg * seg).sum(axis=1), 0, 1)
        return np.linalg.norm(p + s[:, None] * seg - centre, axis=1)

    # the shadow ray starts between the facet's point and the smooth sphere it stands for
    mesh_p = NumpyLocal(scene, config).interpolate(hits, NumpyLocal(scene, config).P)
    _, sphere_p = ray_sphere(rec_on.o, rec_on.d, [0.0, 0.0, 0.0], 1.0)
    near = np.minimum(miss(mesh_p), miss(sphere_p))
    far = np.maximum(miss(mesh_p), miss(sphere_p))
    clear = big & (near > 1.1 * radius)
    umbra = big & (far < 0.8 * radius) & (off.max(axis=1) > 0.05)
    assert clear.sum() > 300 and umbra.sum() > 10
    assert np.array_equal(on[clear], off[clear])  # nothing else is shadowed
    assert np.all(on[umbra].max(axis=1) < off[umbra].max(axis=1))
