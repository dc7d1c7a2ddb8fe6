"""The hard cases of issue 6 in the local model: no NaN, no Inf, and the analytic limits.

One test per catalogue item (or a few where an item has several cases). Most shade
chosen rays or chosen points (``stress_helpers.local_rays``, or the lighting functions
themselves) rather than whole images, so that the hard point is hit *exactly*: a light
exactly on the shaded point, a cosine exactly 0 or 1, barycentrics where the
interpolated normal is exactly zero.

The documented discontinuities (docs/physics.md, localmodel/*.py) are tested as such:
the classic specular gate at N.L = 0, the one-sided gate at N.V = 0, the hard spot
edge, the lobe's edge at shininess 0 (0^0 := 0, x^0 := 1 for x > 0), and a light
lying exactly on the shaded point (1/d^2 = inf: the light is dropped there).
"""

from __future__ import annotations

import math
from dataclasses import replace

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from lightcheck import localmodel, scenes
from lightcheck.localmodel import illumination, terms
from lightcheck.localmodel.frame import Hit
from lightcheck.localmodel.lights import (
    DirectionalLight,
    Incidence,
    hard_spot_falloff,
    inverse_square,
    smooth_spot_falloff,
)
from lightcheck.localmodel.normals import normal_matrix, transform_normal
from lightcheck.localmodel.numerics import safe_pow
from lightcheck.localmodel.traced import Traced
from lightcheck.scenes import geometry, meshes
from local_helpers import CLASSIC, PHYSICAL, NumpyLocal, cast, physical, render_recorded
from stress_helpers import finite_nonnegative, local_hit_points, local_rays, reduced, scene_of

MESH_DIR = scenes.LIBRARY_DIR / "meshes"


def unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def vec(a):
    """(N, 3) NumPy -> mi.Vector3f."""
    return mi.Vector3f(np.ascontiguousarray(np.asarray(a, np.float32).reshape(-1, 3).T))


def arr(x):
    dr.eval(x)
    return np.array(x, dtype=np.float64).T


def floor_scene(
    lights,
    *,
    kd=(0.6, 0.5, 0.4),
    ks=(0.3, 0.3, 0.3),
    shininess=10.0,
    model="phong",
    ambient=(0.0, 0.0, 0.0),
    eye=(0.3, 3.0, 1.9),
):
    """A 6 x 6 floor (y = 0) under ``lights``, seen from ``eye``."""
    return scene_of(
        {
            "title": "floor",
            "camera": {
                "eye": list(eye),
                "target": [0.5, 0.0, 0.5],
                "fov": 40.0,
                "resolution": [16, 16],
                "spp": 1,
            },
            "ambient": {"color": list(ambient)},
            "materials": {"m": {"model": model, "kd": list(kd), "ks": list(ks), "shininess": shininess}},
            "objects": [{"shape": "plane", "material": "m", "scale": [3.0, 1.0, 3.0]}],
            "lights": lights,
        }
    )


def rays_to(scene, points):
    eye = np.asarray(scene.camera.eye, np.float64)
    d = unit(np.asarray(points, np.float64) - eye)
    return np.broadcast_to(eye, d.shape).copy(), d


DIRECTIONAL = {"type": "directional", "direction": [-0.3, -1.0, -0.2], "color": [0.4, 0.5, 0.6]}


# --- normal transform ----------------------------------------------------------------------


@pytest.mark.parametrize("scale", [[1000.0, 1e-3, 1000.0], [1e-3, 1000.0, 1000.0], [-1000.0, 1e-3, 1000.0]])
def test_normals_under_a_1e6_to_1_scale(scale):
    """Face normals through the cofactor form: unit, outward, perpendicular to A * edges."""
    mesh = meshes.sphere(24)
    a = geometry.rotation([0.3, 1.0, 0.2], 25.0) @ np.diag(scale)
    p = mesh.positions.astype(np.float64)[mesh.faces.astype(np.int64)]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    n_obj = unit(np.cross(e1, e2))
    am = mi.Matrix3f(np.asarray(a, np.float32))
    n = arr(transform_normal(normal_matrix(am), am, vec(n_obj)))
    assert np.all(np.isfinite(n))
    assert np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-6
    for e in (e1, e2, p[:, 2] - p[:, 1]):
        t = unit(e @ a.T)
        assert np.abs(np.einsum("ij,ij->i", n, t)).max() < 1e-5
    centroids = p.mean(axis=1) @ a.T
    assert np.einsum("ij,ij->i", n, centroids).min() > 0  # outward, mirror included


def _disc_and_floor(eps):
    """A unit sphere squashed to [1, eps, 1] and, for comparison, the plane it tends to."""

    def scene(obj):
        return scene_of(
            {
                "title": "squash",
                "camera": {
                    "eye": [0.3, 4.0, 1.0],
                    "target": [0.0, 0.0, 0.0],
                    "fov": 40.0,
                    "resolution": [16, 16],
                    "spp": 1,
                },
                "ambient": {"color": [0.05, 0.05, 0.05]},
                "materials": {"m": {"kd": [0.6, 0.5, 0.4], "ks": [0.3, 0.3, 0.3], "shininess": 20.0}},
                "objects": [obj],
                "lights": [
                    DIRECTIONAL,
                    {"type": "point", "position": [0.4, 2.0, 0.3], "color": [2.0, 2.0, 2.0]},
                ],
            }
        )

    return (
        scene({"shape": "sphere", "detail": 48, "material": "m", "scale": [1.0, eps, 1.0]}),
        scene({"shape": "plane", "material": "m"}),
    )


def test_scale_to_zero_approaches_the_flat_disc():
    """Squashing a sphere to [1, eps, 1]: its top lights like a flat disc as eps -> 0.

    Rays aimed inside radius 0.8 (the ring next to the rim keeps horizontal rim normals
    for every eps > 0); eps = 0 itself is checked on the normals, since the two faces of
    a zero-thickness disc coincide and a ray may report either.
    """
    rng = np.random.default_rng(3)
    r, phi = 0.8 * np.sqrt(rng.random(200)), 2 * np.pi * rng.random(200)
    points = np.stack([r * np.cos(phi), np.zeros_like(r), r * np.sin(phi)], axis=1)
    errors = []
    for eps in (1e-1, 1e-2, 1e-3, 1e-4):
        disc, floor = _disc_and_floor(eps)
        o, d = rays_to(disc, points)
        errors.append(np.abs(local_rays(disc, PHYSICAL, o, d) - local_rays(floor, PHYSICAL, o, d)).max())
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-3, errors

    disc, _ = _disc_and_floor(0.0)
    n = arr(localmodel.Renderer(disc, config=PHYSICAL).frame.prepare().normals)
    n_obj = geometry.object_mesh(disc.objects[0]).normals
    up = np.abs(n_obj[:, 1]) > 1e-3
    assert np.all(np.isfinite(n)) and np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-6
    assert np.abs(n[up] - np.sign(n_obj[up, 1])[:, None] * [0.0, 1.0, 0.0]).max() < 1e-6


MIRROR = np.diag([-1.0, 1.0, 1.0])


def _torus_scene(mirrored: bool):
    """A tilted torus, or its mirror image in x (model matrix, light and camera mirrored)."""
    m = np.eye(4)
    m[:3, :3] = geometry.rotation([1.0, 0.4, 1.0], 30.0)
    m[:3, 3] = [0.4, -0.2, 0.1]
    eye, light, point = np.array([1.0, 2.0, 5.0]), np.array([2.0, 3.0, 2.0]), np.array([0.3, 0.0, 0.0])
    direction = np.array([-0.4, -1.0, -0.3])
    if mirrored:
        m[:3, :] = MIRROR @ m[:3, :]
        eye, light, point, direction = (MIRROR @ x for x in (eye, light, point, direction))
    return scene_of(
        {
            "title": "torus",
            "camera": {
                "eye": list(eye),
                "target": list(point),
                "fov": 40.0,
                "resolution": [16, 16],
                "spp": 1,
            },
            "ambient": {"color": [0.05, 0.05, 0.05]},
            "materials": {"m": {"kd": [0.6, 0.4, 0.2], "ks": [0.4, 0.4, 0.4], "shininess": 30.0}},
            "objects": [
                {"shape": "torus", "detail": 24, "material": "m", "matrix": [list(row) for row in m]}
            ],
            "lights": [
                {"type": "point", "position": list(light), "color": [4.0, 4.0, 4.0]},
                {"type": "directional", "direction": list(direction), "color": [0.5, 0.5, 0.5]},
            ],
        }
    )


@pytest.mark.parametrize(
    "config", [PHYSICAL, CLASSIC, physical(shading="flat")], ids=["physical", "classic", "flat"]
)
def test_mirrored_objects_are_lit_like_their_mirror_image(config):
    """A mirrored torus (det < 0) seen along mirrored rays shades exactly like the original."""
    plain, mirrored = _torus_scene(False), _torus_scene(True)
    rng = np.random.default_rng(1)
    eye = np.asarray(plain.camera.eye)
    d = unit(np.asarray(plain.camera.target) - eye + rng.normal(scale=0.25, size=(400, 3)))
    o = np.broadcast_to(eye, d.shape).copy()
    a = local_rays(plain, config, o, d)
    b = local_rays(mirrored, config, o @ MIRROR, d @ MIRROR)
    lit = a.max(axis=1) > 0.05
    assert lit.sum() > 100
    assert np.abs(a - b).max() < 2e-4, np.abs(a - b).max()


def test_mirrored_sphere_shades_like_the_plain_one():
    def scene(sx):
        return scene_of(
            {
                "title": "s",
                "camera": {
                    "eye": [0.5, 1.0, 4.0],
                    "target": [0.0, 0.0, 0.0],
                    "fov": 40.0,
                    "resolution": [16, 16],
                    "spp": 1,
                },
                "materials": {"m": {"kd": [0.6, 0.4, 0.2], "ks": [0.4, 0.4, 0.4], "shininess": 30.0}},
                "objects": [{"shape": "sphere", "detail": 32, "material": "m", "scale": [sx, 1.0, 1.0]}],
                "lights": [{"type": "point", "position": [2.0, 2.0, 3.0], "color": [6.0, 6.0, 6.0]}],
            }
        )

    a = localmodel.Renderer(scene(1.0), config=PHYSICAL).render()
    b = localmodel.Renderer(scene(-1.0), config=PHYSICAL).render()
    assert a.max() > 0.5 and np.abs(a - b).max() < 1e-4


# --- shininess -----------------------------------------------------------------------------

HARD_SHININESS = (0.0, 1e-6, 1.0, 1e4, 1e6)


@pytest.mark.parametrize("s", HARD_SHININESS)
def test_safe_pow_exact_values(s):
    x = mi.Float([0.0, 1e-30, 0.5, 1.0])
    for exponent in (s, mi.Float(s)):  # constant (squaring) and array paths
        p = np.array(safe_pow(x, exponent), np.float64)
        assert np.all(np.isfinite(p))
        assert p[0] == 0.0 and p[3] == 1.0  # 0^s := 0, 1^s = 1
        if s == 0:
            assert np.all(p[1:] == 1.0)  # x^0 := 1 for x > 0
        np.testing.assert_allclose(p[2], 0.5**s, rtol=1e-5, atol=1e-30)


@pytest.mark.parametrize("s", HARD_SHININESS)
def test_lobes_at_cosines_exactly_zero_and_one(s):
    n = vec([[0.0, 0.0, 1.0]] * 4)
    # Phong: L = N gives R = N; V = N (R.V = 1), V = x (R.V = 0), V beyond 90 degrees of R
    l = vec([[0.0, 0.0, 1.0]] * 4)
    v = vec([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.6, 0.0, -0.8], [0.0, 1.0, 0.0]])
    # Blinn-Phong: L = V = N (N.H = 1); L = V = x (N.H = 0)
    lb = vec([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    for exponent in (s, mi.Float(s)):
        phong = arr(terms.phong_lobe(n, l, v, exponent))
        blinn = arr(terms.blinn_phong_lobe(n, lb, lb, exponent))
        assert np.all(np.isfinite(phong)) and np.all(np.isfinite(blinn))
        assert list(phong) == [1.0, 0.0, 0.0, 0.0]  # beyond 90 degrees: 0, even for s = 0
        assert list(blinn) == [1.0, 0.0, 0.0, 0.0]


def test_cosines_rounding_above_one_do_not_grow_the_lobe():
    """R.V or N.H computed as 1 + 2e-7 raised to s = 1e6 would be 1.27: they are clipped."""
    rng = np.random.default_rng(0)
    n, l = unit(rng.normal(size=(50000, 3))), unit(rng.normal(size=(50000, 3)))
    nf, lf = dr.normalize(vec(n)), dr.normalize(vec(l))
    v = dr.normalize(terms.reflect(lf, nf))  # exactly the mirror direction
    h = dr.normalize(lf + v)
    for exponent in (1e6, mi.Float(1e6)):
        assert arr(terms.phong_lobe(nf, lf, v, exponent)).max() <= 1.0
        assert arr(terms.blinn_phong_lobe(h, lf, v, exponent)).max() <= 1.0


def _glossy_sphere(s, model="phong"):
    return scene_of(
        {
            "title": "glossy",
            "camera": {
                "eye": [0.0, 0.5, 4.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 35.0,
                "resolution": [32, 32],
                "spp": 1,
            },
            "materials": {
                "m": {"model": model, "kd": [0.3, 0.3, 0.3], "ks": [0.5, 0.5, 0.5], "shininess": s}
            },
            "objects": [{"shape": "sphere", "detail": 32, "material": "m"}],
            "lights": [{"type": "point", "position": [2.0, 2.0, 3.0], "color": [8.0, 8.0, 8.0]}, DIRECTIONAL],
        }
    )


@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
def test_shininess_to_zero_approaches_the_shininess_zero_image(model):
    """x^s -> x^0 = 1 for every x > 0: the image converges to the s = 0 image."""
    limit = localmodel.Renderer(_glossy_sphere(0.0, model), config=PHYSICAL).render()
    errors = [
        np.abs(localmodel.Renderer(_glossy_sphere(s, model), config=PHYSICAL).render() - limit).max()
        for s in (1e-1, 1e-2, 1e-4, 1e-6)
    ]
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-4 * limit.max(), errors


@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
def test_huge_shininess_leaves_the_diffuse_image(model):
    """s = 1e6: the highlight is far below a sample; the image is the diffuse one elsewhere."""
    data = _glossy_sphere(1e6, model).model_dump(exclude_none=True)
    data["materials"]["m"]["ks"] = [0.0, 0.0, 0.0]
    diffuse = scene_of(data)
    glossy = localmodel.Renderer(_glossy_sphere(1e6, model), config=PHYSICAL).render()
    plain = localmodel.Renderer(diffuse, config=PHYSICAL).render()
    assert finite_nonnegative(glossy)
    assert np.mean(np.abs(glossy - plain).max(axis=2) > 1e-6) < 0.002


# --- zero-length vectors --------------------------------------------------------------------

POINT_ON_FLOOR = np.array([[0.5, 0.0, 0.5], [-0.7, 0.0, 1.1]])


def _light_at(kind, position, color=(2.0, 2.0, 2.0)):
    light = {"type": kind, "position": [float(x) for x in position], "color": list(color)}
    if kind == "spot":
        light.update(target=[float(position[0]), float(position[1]) - 1.0, float(position[2])], cutoff=40.0)
    return light


@pytest.mark.parametrize("kind", ["point", "spot"])
@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
def test_light_exactly_on_the_shaded_point(kind, model):
    """d = 0: with 1/d^2 the light is dropped there (no finite value is right); without
    attenuation L falls back to N, the limit of a light approaching along the normal."""
    amb = (0.05, 0.05, 0.05)
    without = floor_scene([DIRECTIONAL], ambient=amb, model=model)
    o, d = rays_to(without, POINT_ON_FLOOR[:1])
    p = local_hit_points(without, PHYSICAL, o, d)[0]  # the float32 point it shades
    on = floor_scene([_light_at(kind, p), DIRECTIONAL], ambient=amb, model=model)
    overhead = floor_scene(
        [{"type": "directional", "direction": [0.0, -1.0, 0.0], "color": [2.0, 2.0, 2.0]}, DIRECTIONAL],
        ambient=amb,
        model=model,
    )
    assert np.array_equal(local_hit_points(on, PHYSICAL, o, d)[0], np.float32(on.lights[0].position))
    dropped = local_rays(on, PHYSICAL, o, d)
    assert np.all(np.isfinite(dropped))
    assert np.array_equal(dropped, local_rays(without, PHYSICAL, o, d))
    no_att = physical(attenuation="none")
    np.testing.assert_allclose(
        local_rays(on, no_att, o, d), local_rays(overhead, no_att, o, d), rtol=1e-6, atol=1e-7
    )
    for config in (
        CLASSIC,
        physical(shading="gouraud"),
        physical(shading="flat"),
        physical(interpolate="all"),
        physical(shadows=True),
    ):
        assert finite_nonnegative(local_rays(on, config, o, d)), config


@pytest.mark.parametrize("kind", ["point", "spot"])
@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
def test_light_approaching_the_point_becomes_directional(kind, model):
    """d^2 * I(d) -> the light of a directional source from the approach direction u, as d -> 0.

    Points near the origin, where float32 rounds the light's position by ~6e-11: the
    direction to it is then off by ~6e-11 / d, which bounds how close d can get.
    """
    points = np.array([[0.001, 0.0, 0.002], [-0.0007, 0.0, 0.0011]])
    probe = floor_scene([DIRECTIONAL], model=model, shininess=20.0)
    o, d = rays_to(probe, points)
    p = local_hit_points(probe, PHYSICAL, o, d).astype(np.float64)
    u = unit([0.3, 1.0, -0.2])
    color = (2.0, 1.5, 1.0)
    directional = floor_scene(
        [{"type": "directional", "direction": list(-u), "color": list(color)}], model=model, shininess=20.0
    )
    expected = local_rays(directional, PHYSICAL, o, d)
    assert expected.min() > 0.05
    for dist in (1e-1, 1e-2, 1e-4, 1e-6):
        got = np.zeros_like(expected)
        for i in range(len(p)):
            light = _light_at(kind, p[i] + dist * u, color)
            if kind == "spot":
                light["target"] = list(p[i] - u)  # aimed at the point
            scene = floor_scene([light], model=model, shininess=20.0)
            got[i] = local_rays(scene, PHYSICAL, o[i : i + 1], d[i : i + 1])[0]
        assert np.all(np.isfinite(got))
        np.testing.assert_allclose(got * dist**2, expected, rtol=1e-5 + 1e-8 / dist)


def test_half_vector_of_opposite_light_and_eye():
    """L = -V: H = normalize(0) falls back to N; N.L < 0 there, so no specular anyway."""
    n = vec([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
    l = vec([[0.6, 0.0, -0.8], [0.0, 0.0, -1.0]])
    v = -l
    h = arr(terms.half_vector(l, v, n))
    assert np.all(np.isfinite(h)) and np.allclose(h, arr(n))
    frame = _stub_frame(models={"blinn-phong"}, specular="normalized")
    material = _material(blinn=True)
    for spec in ("normalized", "classic"):
        frame = replace(frame, config=replace(frame.config, specular=spec))
        out = arr(illumination.direct(material, n, l, v, frame))
        assert np.all(np.isfinite(out)) and np.all(out == 0)


def _opposed_normals_frame(config):
    scene = scene_of(
        {
            "title": "opposed",
            "camera": {
                "eye": [0.0, 3.0, 2.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 40.0,
                "resolution": [16, 16],
                "spp": 1,
            },
            "ambient": {"color": [0.05, 0.05, 0.05]},
            "materials": {"m": {"kd": [0.6, 0.5, 0.3], "ks": [0.3, 0.3, 0.3], "shininess": 20.0}},
            "objects": [{"shape": "mesh", "file": str(MESH_DIR / "opposed_normals.obj"), "material": "m"}],
            "lights": [DIRECTIONAL, {"type": "point", "position": [0.5, 1.5, 1.0], "color": [2.0, 2.0, 2.0]}],
        }
    )
    r = localmodel.Renderer(scene, config=config)
    r.frame.prepare()
    return r.frame


@pytest.mark.parametrize("renormalize", [True, False])
def test_interpolated_normal_through_zero(renormalize):
    """Face 0 has normals up, down, up: with weights (1/4, 1/2, 1/4) the normal is exactly 0."""
    frame = _opposed_normals_frame(physical(renormalize_fragment=renormalize))
    faces = np.array(frame.arrays.faces).reshape(-1, 3)
    normals = np.array(frame.vertices.normals).T
    assert [normals[i][1] for i in faces[0]] == [1.0, -1.0, 1.0]
    weights = [(0.25, 0.5, 0.25), (0.2, 0.5, 0.3), (0.45, 0.1, 0.45), (0.25, 0.75, 0.0)]
    n = len(weights)
    hit = Hit(
        valid=mi.Bool([True] * n),
        obj=mi.UInt32([0] * n),
        face=mi.UInt32([0] * n),
        vertices=tuple(mi.UInt32([int(faces[0][k])] * n) for k in range(3)),
        weights=tuple(mi.Float([w[k] for w in weights]) for k in range(3)),
        view=mi.Vector3f(0.0, 0.8320503, 0.5547002),
    )  # towards the eye (0, 3, 2) from ~origin
    color = arr(frame.shade_pixels(hit))
    assert finite_nonnegative(color)
    ambient = np.zeros(3)  # one-sided, back face: the reference reflects nothing, not even the sky
    if renormalize:
        # exactly 0: the first corner's normal (up), so lit; down-weighted: facing away
        assert np.all(color[0] > ambient + 0.05) and np.all(color[2] > ambient + 0.05)
        np.testing.assert_allclose(color[3], ambient, rtol=1e-6)
    else:
        # |N| -> 0: N.V = 0 exactly at the zero, so only the ambient term is left
        np.testing.assert_allclose(color[0], ambient, rtol=1e-6)


def test_degenerate_triangles_are_lit_with_their_mean_normal():
    scene = reduced(scenes.load(scenes.LIBRARY_DIR / "stress" / "degenerate.toml"), 32, 24)
    for config in (CLASSIC, physical(shading="flat")):
        colors = arr(localmodel.Renderer(scene, config=config).frame.prepare().face_colors)
        assert finite_nonnegative(colors)
        # faces 2 and 3 (zero area) of each copy: lit like their vertices' mean normal, not black
        assert colors[[2, 3, 6, 7]].min() > 0.05
    image = localmodel.Renderer(scene).render()
    assert finite_nonnegative(image)


def test_camera_inside_an_object_sees_only_ambient_on_its_inside():
    scene = reduced(scenes.load(scenes.LIBRARY_DIR / "stress" / "camera_inside.toml"), 32, 24, 2)
    """Physical (one-sided): the inside of the shell is black, as in the reference. Classic (no
    one-sided test, like the lecture's shaders): Ka*Ia, plus the directional light where the
    outward normal faces it (the shell's upper half)."""
    for config in (CLASSIC, PHYSICAL):
        rec, renderer = render_recorded(scene, config)
        hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
        shell = rec.all_samples(hits.valid & (hits.obj == 0))
        assert shell.sum() > 100 and finite_nonnegative(rec.image)
        m = scene.materials["shell"]
        if config.one_sided:
            assert np.all(rec.image[shell] == 0.0)
            continue
        ambient = np.asarray(m.ambient_reflectance) * 0.1
        assert np.all(rec.image[shell] >= ambient * (1 - 1e-5))
        only_ambient = np.all(np.abs(rec.image[shell] - ambient) < 1e-5 * ambient, axis=-1)
        assert 0.2 < only_ambient.mean() < 0.9, only_ambient.mean()


# --- grazing --------------------------------------------------------------------------------


def _stub_frame(models=frozenset({"phong"}), specular="normalized", shininess=2.0, clamp=False):
    """A traced spec for the lighting functions: specular on, ambient 0.1, one white light."""
    return Traced(
        config=physical(specular=specular, clamp=clamp, ambient="constant"),
        eye=(0.0, 0.0, 1.0),
        ambient=(0.1, 0.1, 0.1),
        lights=(DirectionalLight(color=(1.0, 1.0, 1.0), to_light=(0.0, 0.0, 1.0)),),
        models=frozenset(models),
        has_specular=True,
        has_ambient=True,
        shininess_bits=0,
        shadings=("phong",),
        distinct_materials=(),
        albedo_keys=(),
    )


def _material(blinn=False, n=1):
    def c(x):
        return mi.Color3f(x, x, x)

    return illumination.SurfaceMaterial(
        kd=c(0.5), ks=c(0.4), ka=c(0.5), shininess=mi.Float(2.0), blinn=mi.Bool(blinn)
    )


@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
def test_n_dot_l_at_zero_and_either_side(model):
    """Diffuse and the normalized specular go to 0 continuously; the classic specular's
    N.L > 0 gate switches Ks*lobe on at once (a documented discontinuity)."""
    eps = [-1e-7, 0.0, 1e-7, 1e-3]
    n = vec([[0.0, 0.0, 1.0]] * 4)
    l = vec([[math.cos(e), 0.0, math.sin(e)] for e in eps])
    v = vec([unit([-1.0, 0.0, 0.3])] * 4)
    out = {}
    for spec in ("normalized", "classic"):
        frame = _stub_frame(models={model}, specular=spec)
        out[spec] = arr(illumination.direct(_material(), n, l, v, frame))[:, 0]
        assert np.all(np.isfinite(out[spec])) and np.all(out[spec] >= 0)
    assert out["normalized"][0] == out["normalized"][1] == 0.0
    assert out["normalized"][2] < 1e-6 and out["normalized"][3] < 1e-2  # -> 0 with N.L
    assert out["classic"][0] == out["classic"][1] == 0.0
    assert out["classic"][2] > 0.1  # the gate: a jump


def test_n_dot_v_at_zero_is_the_one_sided_gate():
    """N.V <= 0: only a constant ambient (one-sided surfaces, like the reference's BSDFs);
    N.V > 0: lit."""
    frame = _stub_frame()
    n = vec([[0.0, 0.0, 1.0]] * 4)
    v = vec([[1.0, 0.0, -1e-7], [1.0, 0.0, 0.0], [1.0, 0.0, 1e-7], [0.0, 0.0, 1.0]])
    l = vec([[0.0, 0.6, 0.8]] * 4)
    color = arr(illumination.shade(frame, _material(), n, v, [Incidence(l, mi.Float(1.0))]))
    ambient = 0.1 * 0.5  # Ka * Ia
    assert np.all(np.isfinite(color))
    np.testing.assert_allclose(color[:2, 0], ambient, rtol=1e-6)
    assert color[2, 0] > ambient + 0.3 and color[3, 0] > ambient + 0.3


def test_back_facing_shading_normals_at_silhouettes():
    """A coarse sphere's interpolated normals turn away from the eye near its outline."""
    scene = scene_of(
        {
            "title": "coarse",
            "camera": {
                "eye": [0.0, 0.0, 3.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 50.0,
                "resolution": [64, 64],
                "spp": 2,
            },
            "ambient": {"color": [0.1, 0.1, 0.1]},
            "materials": {"m": {"kd": [0.5, 0.5, 0.5], "ks": [0.4, 0.4, 0.4], "shininess": 10.0}},
            "objects": [{"shape": "sphere", "detail": 6, "material": "m"}],
            "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "color": [1.0, 1.0, 1.0]}],
        }
    )
    rec, renderer = render_recorded(scene, PHYSICAL)
    hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
    _, diag = NumpyLocal(scene, PHYSICAL).phong_pixels(hits)
    away = hits.valid & (diag["n_dot_v"] < -1e-3)
    assert away.sum() > 20
    assert finite_nonnegative(rec.colors)
    # one-sided: nothing, not even the sky's Ia*(Kd + Ks*A), as in the reference's BSDFs
    np.testing.assert_array_equal(rec.colors[away], 0.0)


def test_phong_highlight_beyond_90_degrees_is_zero():
    n = vec([[0.0, 0.0, 1.0]] * 3)
    l = vec([unit([1.0, 0.0, 1.0])] * 3)  # R = (-1, 0, 1)/sqrt(2)
    v = vec([unit([1.0, 0.0, 0.2]), unit([0.0, 1.0, 0.0]), unit([1.0, 0.0, 1.0])])
    for s in HARD_SHININESS:
        lobe = arr(terms.phong_lobe(n, l, v, s))
        assert np.all(np.isfinite(lobe))
        assert lobe[0] == 0.0 and lobe[1] == 0.0  # R.V < 0 and R.V = 0


# --- spot lights ------------------------------------------------------------------------------


def test_spot_beam_equal_to_cutoff_is_the_hard_cone_and_its_limit():
    theta = np.radians(np.linspace(0.0, 60.0, 20001))
    cos = mi.Float(np.cos(theta).astype(np.float32))
    hard = np.array(hard_spot_falloff(cos, 30.0))
    np.testing.assert_array_equal(np.array(smooth_spot_falloff(cos, 30.0, 30.0)), hard)
    previous = np.inf
    for width in (5.0, 1.0, 1e-1, 1e-2, 1e-4):  # beam -> cutoff
        f = np.array(smooth_spot_falloff(cos, 30.0, 30.0 - width))
        assert f.min() >= 0 and f.max() <= 1
        l1 = np.abs(f - hard).mean()
        assert l1 < previous
        previous = l1
    assert previous < 1e-4


@pytest.mark.parametrize(
    "cutoff,beam", [(30.0, 30.0), (0.5, 0.25), (1e-3, 0.0), (90.0, 67.5), (90.0, 90.0), (30.0, 30.0 - 1e-5)]
)
def test_spot_falloff_stays_in_zero_one(cutoff, beam):
    theta = np.radians(
        np.concatenate([np.linspace(0, 180, 4001), np.linspace(max(beam - 1, 0), cutoff + 1, 4001)])
    )
    for fn in (lambda c: smooth_spot_falloff(c, cutoff, beam), lambda c: hard_spot_falloff(c, cutoff)):
        f = np.array(fn(mi.Float(np.cos(theta).astype(np.float32))))
        assert np.all(np.isfinite(f)) and f.min() >= 0 and f.max() <= 1


def test_spot_pointing_away_contributes_nothing():
    away = {
        "type": "spot",
        "position": [0.0, 2.0, 0.0],
        "target": [0.0, 5.0, 0.0],
        "cutoff": 60.0,
        "color": [100.0, 100.0, 100.0],
    }
    with_spot = reduced(floor_scene([DIRECTIONAL, away], ambient=(0.05,) * 3), 16, 16)
    without = reduced(floor_scene([DIRECTIONAL], ambient=(0.05,) * 3), 16, 16)
    for config in (CLASSIC, PHYSICAL):
        a = localmodel.Renderer(with_spot, config=config).render()
        b = localmodel.Renderer(without, config=config).render()
        assert np.array_equal(a, b)


# --- distances --------------------------------------------------------------------------------


def test_light_1e20_away_is_a_directional_light_without_attenuation():
    u = unit([0.4, 1.0, 0.3])
    far = floor_scene([{"type": "point", "position": list(1e20 * u), "color": [1.0, 1.0, 1.0]}])
    near_far = floor_scene([{"type": "point", "position": list(1e19 * u), "color": [1.0, 1.0, 1.0]}])
    directional = floor_scene([{"type": "directional", "direction": list(-u), "color": [1.0, 1.0, 1.0]}])
    o, d = rays_to(far, np.array([[0.5, 0.0, 0.5], [-1.0, 0.0, 2.0], [2.0, 0.0, -1.0]]))
    no_att = physical(attenuation="none")
    expected = local_rays(directional, no_att, o, d)
    np.testing.assert_allclose(local_rays(far, no_att, o, d), expected, rtol=1e-6)
    np.testing.assert_allclose(
        local_rays(far, CLASSIC, o, d), local_rays(directional, CLASSIC, o, d), rtol=1e-6
    )
    # with 1/d^2: d^2 = 1e40 overflows float32 and the light delivers 0; at 1e19, 1e-38 of it
    assert np.all(local_rays(far, PHYSICAL, o, d) == 0)
    tiny = local_rays(near_far, PHYSICAL, o, d)
    assert np.all(np.isfinite(tiny)) and tiny.max() < 1e-36
    assert inverse_square(mi.Float(1e20))[0] == 0.0 and inverse_square(mi.Float(0.0))[0] == np.inf


def test_light_1e6_above_the_floor_matches_the_closed_form():
    p = np.array([[0.5, 0.0, 0.5], [0.5 + 3e-6, 0.0, 0.5], [0.6, 0.0, 0.45]])
    scene = floor_scene(
        [{"type": "point", "position": [0.5, 1e-6, 0.5], "color": [1.0, 1.0, 1.0]}], ks=(0.0, 0.0, 0.0)
    )
    o, d = rays_to(scene, p)
    got = local_rays(scene, PHYSICAL, o, d)
    q = local_hit_points(scene, PHYSICAL, o, d).astype(np.float64)
    to_light = np.array([0.5, 1e-6, 0.5]) - q
    dist = np.linalg.norm(to_light, axis=1)
    expected = np.array([0.6, 0.5, 0.4]) * (to_light[:, 1] / dist / dist**2)[:, None]
    assert np.all(np.isfinite(got)) and got[0, 0] > 1e11
    np.testing.assert_allclose(got, expected, rtol=1e-4)


# --- colours ----------------------------------------------------------------------------------


def test_colour_zero_light_changes_nothing():
    black = {"type": "point", "position": [0.5, 1.0, 0.5], "color": [0.0, 0.0, 0.0]}
    a = reduced(floor_scene([DIRECTIONAL, black], ambient=(0.05,) * 3), 16, 16)
    b = reduced(floor_scene([DIRECTIONAL], ambient=(0.05,) * 3), 16, 16)
    for config in (CLASSIC, PHYSICAL):
        assert np.array_equal(
            localmodel.Renderer(a, config=config).render(), localmodel.Renderer(b, config=config).render()
        )


def test_colour_1e6_is_linear_and_clipped_by_the_clamp():
    def scene(c):
        return reduced(
            floor_scene([{"type": "point", "position": [0.5, 1.5, 0.5], "color": [c] * 3}], shininess=1e4),
            16,
            16,
        )

    one = localmodel.Renderer(scene(1.0), config=PHYSICAL).render()
    big = localmodel.Renderer(scene(1e6), config=PHYSICAL).render()
    assert np.all(np.isfinite(big)) and big.max() > 1e5
    np.testing.assert_allclose(big, 1e6 * one, rtol=2e-6)
    clamped = localmodel.Renderer(scene(1e6), config=physical(clamp=True)).render()
    np.testing.assert_array_equal(clamped, np.clip(big, 0.0, 1.0))
    assert finite_nonnegative(localmodel.Renderer(scene(1e6), config=CLASSIC).render())


def test_albedo_above_one_is_rendered_as_given_and_flagged():
    scene = reduced(scenes.load(scenes.LIBRARY_DIR / "stress" / "colour_extremes.toml"), 16, 12)
    assert all(m.albedo_exceeds_one for m in scene.materials.values())
    image = localmodel.Renderer(scene, config=PHYSICAL).render()
    assert finite_nonnegative(image) and image.max() > 1.0
