"""Rendered pixels of the local model against closed forms computed in NumPy.

Which ray a sample used: the render records the exact rays ``mi.render`` hands the
integrator (``localmodel.Renderer.render_samples``; sample i belongs to pixel i // spp, the
film's box filter averages them). The closed forms are evaluated at those very rays, so
the random sample position inside a pixel costs no tolerance; a pixel is compared with the
mean of its samples' closed-form values. Planes are exact (ray/plane intersection in
float64); the sphere is a tessellated mesh, so it is compared both with the exact
interpolated mesh normal at the hit (tight) and with the analytic sphere (a tessellation
tolerance).
"""

from __future__ import annotations

from dataclasses import replace

import mitsuba as mi
import numpy as np
import pytest

from lightcheck import localmodel, scenes
from lightcheck.localmodel.lights import hard_spot_falloff, smooth_spot_falloff
from local_helpers import (
    CLASSIC,
    NumpyLocal,
    cast,
    physical,
    ray_plane_y,
    ray_sphere,
    render_recorded,
    spot_falloff,
)

DOWN_CAMERA = """
[camera]
eye = [0.0, 3.0, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 60.0
resolution = [64, 64]
spp = {spp}
"""


def unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


# --- a Lambert sphere under a directional light ------------------------------------------

SPHERE = """
title = "lambert sphere"
[camera]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
fov = 35.0
resolution = [64, 64]
spp = 2
[materials.m]
kd = [0.7, 0.5, 0.3]
[[objects]]
shape = "sphere"
detail = 96
material = "m"
[[lights]]
type = "directional"
direction = [-1.0, -0.6, -0.8]
color = [1.2, 1.0, 0.8]
[local]
preset = "physical"
"""


def test_lambert_sphere_directional(scene_from):
    scene = scene_from(SPHERE)
    rec, renderer = render_recorded(scene)
    kd, c = np.array([0.7, 0.5, 0.3]), np.array([1.2, 1.0, 0.8])
    l = -unit([-1.0, -0.6, -0.8])

    # (a) the exact normal the mesh stands for at the hit: interpolated vertex normals
    hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
    mesh = NumpyLocal(scene, physical())
    n = mesh.interpolate(hits, mesh.N)
    n /= np.where(hits.valid, np.linalg.norm(n, axis=1), 1.0)[:, None]
    per_sample = np.where(hits.valid[:, None], kd * c * np.maximum(n @ l, 0.0)[:, None], 0.0)
    expected = rec.per_pixel(per_sample)
    err_mesh = np.abs(rec.image - expected).max()
    assert err_mesh < 2e-6, err_mesh

    # (b) the analytic unit sphere: N = P at the ray/sphere hit. Compared where every sample of
    # the pixel hits both the sphere and the mesh, away from the silhouette (|N.view| > 0.5).
    # The mesh is inscribed: the error is the tessellation's, and it shrinks like 1/detail^2.
    def analytic_error(rec, hits):
        valid, p = ray_sphere(rec.o, rec.d, (0, 0, 0), 1.0)
        inner = valid & hits.valid & (np.abs(p @ unit(scene.camera.eye)) > 0.5)
        analytic = rec.per_pixel(kd * c * np.maximum(p @ l, 0.0)[:, None])
        keep = rec.all_samples(inner)
        assert keep.sum() > 1500
        return np.abs(rec.image - analytic)[keep].max(), keep

    err_sphere, keep = analytic_error(rec, hits)
    assert err_sphere < 2e-3, err_sphere
    coarse = scenes.with_overrides(scene, {"objects.0.detail": 48})
    rec48, renderer48 = render_recorded(coarse)
    err48, _ = analytic_error(rec48, cast(renderer48.stage, rec48.o, rec48.d, rec48.maxt))
    assert err_sphere < 0.4 * err48, (err_sphere, err48)
    # the lit and unlit halves are both there
    assert (rec.image[keep][:, 0] > 0.5).sum() > 100 and (rec.image[keep][:, 0] == 0).sum() > 100
    print(
        f"lambert sphere: max err vs mesh normal {err_mesh:.2e}, vs analytic sphere "
        f"{err_sphere:.2e} (detail 96), {err48:.2e} (detail 48)"
    )


# --- inverse-square falloff of a point light over a plane --------------------------------

POINT_PLANE = """
title = "point light over a plane"
{camera}
[materials.m]
kd = [0.8, 0.6, 0.4]
[[objects]]
shape = "plane"
detail = 4
material = "m"
scale = [2.5, 1.0, 2.5]
[[lights]]
type = "point"
position = [0.4, 1.3, -0.3]
color = [1.0, 1.0, 1.0]
[local]
preset = "{preset}"
{overrides}
"""


KD, LIGHT_C, LIGHT_POS = np.array([0.8, 0.6, 0.4]), 1.0, np.array([0.4, 1.3, -0.3])


def point_plane_expected(rec, attenuate: bool):
    kd, c, x = KD, LIGHT_C, LIGHT_POS
    p, _ = ray_plane_y(rec.o, rec.d)
    inside = (np.abs(p[:, 0]) <= 2.5) & (np.abs(p[:, 2]) <= 2.5)
    d = x - p
    dist = np.linalg.norm(d, axis=1)
    cos = d[:, 1] / dist
    value = kd * c * (cos / (dist**2 if attenuate else 1.0))[:, None]
    return rec.per_pixel(np.where(inside[:, None], value, 0.0)), rec.all_samples(inside), dist


def test_point_light_inverse_square(scene_from):
    scene = scene_from(POINT_PLANE.format(camera=DOWN_CAMERA.format(spp=2), preset="physical", overrides=""))
    rec, _ = render_recorded(scene)
    expected, inside, dist = point_plane_expected(rec, attenuate=True)
    assert inside.sum() > 3000 and dist.min() < 1.31 and dist.max() > 2.5
    err = np.abs(rec.image - expected)[inside] / np.maximum(expected[inside], 1e-3)
    assert err.max() < 1e-5, err.max()
    print(f"point light 1/d^2: max rel err {err.max():.2e}")


def test_point_light_classic_no_falloff(scene_from):
    """Classic: no attenuation. Lit per pixel (shading/interpolate overridden) for exact values,
    then the full classic preset (Gouraud) at its vertices."""
    text = POINT_PLANE.format(
        camera=DOWN_CAMERA.format(spp=2),
        preset="classic",
        overrides='shading = "phong"\ninterpolate = "normal"',
    )
    scene = scene_from(text)
    rec, _ = render_recorded(scene)
    expected, inside, _ = point_plane_expected(rec, attenuate=False)
    err = np.abs(rec.image - expected)[inside].max()
    assert expected[inside].max() < 1.0  # the classic clamp does not act
    assert err < 2e-6, err

    # the physical render of the same scene differs by exactly d^2 per sample
    phys, _ = render_recorded(scene, config=physical())
    p, _ = ray_plane_y(rec.o, rec.d)
    d2 = np.sum((LIGHT_POS - p) ** 2, axis=1)
    hit_plane = np.repeat(inside.ravel(), rec.spp)
    ratio = rec.colors[hit_plane] / phys.colors[hit_plane]
    assert np.abs(ratio / d2[hit_plane, None] - 1).max() < 1e-5

    # full classic preset (Gouraud): every vertex colour is kd*C*cos(theta), no 1/d^2
    gouraud = localmodel.Renderer(scene, config=CLASSIC)
    vertices = gouraud.frame.prepare()
    vc = np.array(vertices.vertex_colors).T
    pw = np.array(vertices.positions).T.astype(np.float64)
    d = LIGHT_POS - pw
    cos = d[:, 1] / np.linalg.norm(d, axis=1)
    assert np.abs(vc - KD * LIGHT_C * cos[:, None]).max() < 2e-6


# --- the spot profile ---------------------------------------------------------------------


@pytest.mark.parametrize("cutoff,beam", [(30.0, 22.5), (45.0, 10.0), (20.0, 0.0), (25.0, 25.0)])
def test_spot_falloff_functions(cutoff, beam):
    """smooth_spot_falloff / hard_spot_falloff at known angles against Mitsuba's formula."""
    angles = [
        0.0,
        0.5 * beam,
        beam - 0.05,
        beam + 0.05,
        0.5 * (beam + cutoff),
        beam + 0.25 * (cutoff - beam),
        cutoff - 0.05,
        cutoff + 0.05,
        cutoff + 5.0,
        89.0,
    ]
    if beam == cutoff:  # a zero-width ramp: the hard cone; exactly on its edge is ambiguous
        angles = [0.0, 0.5 * cutoff, cutoff - 0.05, cutoff + 0.05, cutoff + 5.0, 89.0]
    angles = np.array([a for a in angles if a >= 0])
    theta = np.radians(angles)
    cos_theta = mi.Float(np.cos(theta).astype(np.float32))
    smooth = np.array(smooth_spot_falloff(cos_theta, cutoff, beam))
    hard = np.array(hard_spot_falloff(cos_theta, cutoff))
    expected_smooth = spot_falloff(theta, cutoff, beam, "smooth")
    expected_hard = spot_falloff(theta, cutoff, beam, "hard")
    # float32 cos/acos: ~1e-6 rad near the axis, a ramp slope of <= 1/(5 deg)
    assert np.abs(smooth - expected_smooth).max() < 2e-4, (angles, smooth, expected_smooth)
    assert np.array_equal(hard, expected_hard)
    # spot checks by hand
    if cutoff > beam:
        mid = angles == 0.5 * (beam + cutoff)
        assert abs(smooth[mid][0] - 0.5) < 1e-5
        quarter = angles == beam + 0.25 * (cutoff - beam)
        assert abs(smooth[quarter][0] - 0.75) < 1e-5
    assert smooth[0] == 1.0 and hard[0] == 1.0
    assert smooth[-1] == 0.0 and hard[-1] == 0.0


SPOT_PLANE = """
title = "spot over a plane"
{camera}
[materials.m]
kd = [0.5, 0.5, 0.5]
[[objects]]
shape = "plane"
detail = 2
material = "m"
scale = [2.0, 1.0, 2.0]
[[lights]]
type = "spot"
position = [0.0, 2.0, 0.0]
target = [0.0, 0.0, 0.0]
cutoff = 30.0
beam = 18.0
color = [8.0, 8.0, 8.0]
[local]
preset = "physical"
spot = "{spot}"
"""


@pytest.mark.parametrize("spot", ["smooth", "hard"])
def test_spot_render(scene_from, spot):
    """A spot straight down over a plane: kd*C*cos(theta)/d^2 * falloff(theta), theta = atan(r/2)."""
    scene = scene_from(SPOT_PLANE.format(camera=DOWN_CAMERA.format(spp=1), spot=spot))
    rec, _ = render_recorded(scene)
    p, _ = ray_plane_y(rec.o, rec.d)
    inside = (np.abs(p[:, 0]) <= 2.0) & (np.abs(p[:, 2]) <= 2.0)
    r = np.hypot(p[:, 0], p[:, 2])
    theta = np.arctan2(r, 2.0)
    d2 = r**2 + 4.0
    expected = 0.5 * 8.0 * np.cos(theta) / d2 * spot_falloff(theta, 30.0, 18.0, spot)
    expected = np.where(inside, expected, 0.0)
    got = rec.image.reshape(-1, 3)
    # the hard cone is discontinuous: leave out samples within 1e-4 rad of its edge
    keep = inside & ~((spot == "hard") & (np.abs(theta - np.radians(30.0)) < 1e-4))
    assert (~keep & inside).sum() <= 3
    err = np.abs(got[keep] - expected[keep, None]).max()
    ramp = (theta > np.radians(18.5)) & (theta < np.radians(29.5))
    assert ramp.sum() > 200 and (theta > np.radians(31)).sum() > 200
    assert err < 2e-5, err  # values up to 1, float32 acos in the ramp
    print(f"spot {spot}: max abs err {err:.2e}")


# --- Phong and Blinn-Phong highlights on a plane ---------------------------------------------

HIGHLIGHT = """
title = "highlight on a plane"
[camera]
eye = [0.0, 2.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 40.0
resolution = [72, 72]
spp = 1
[materials.m]
model = "{model}"
kd = [0.0, 0.0, 0.0]
ks = [0.5, 0.4, 0.3]
shininess = {s}
[[objects]]
shape = "plane"
material = "m"
scale = [4.0, 1.0, 4.0]
[[lights]]
type = "directional"
direction = [0.15, -2.0, 2.7]
color = [1.0, 1.0, 1.0]
[local]
preset = "physical"
specular = "{specular}"
"""


@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
@pytest.mark.parametrize("specular", ["normalized", "classic"])
def test_highlight_peak(scene_from, model, specular):
    s = 40.0
    scene = scene_from(HIGHLIGHT.format(model=model, s=s, specular=specular))
    rec, _ = render_recorded(scene)
    ks = np.array([0.5, 0.4, 0.3])
    eye = np.array([0.0, 2.0, 3.0])
    l = -unit([0.15, -2.0, 2.7])
    r = np.array([-l[0], l[1], -l[2]])  # mirror of L about N = +y
    mirror = eye - (eye[1] / r[1]) * r  # the point of the plane that sees R = V
    if model == "phong":
        norm = (s + 2) / 2
    else:
        norm = (s + 8) / 8
    peak = ks * (norm * l[1] if specular == "normalized" else 1.0)

    # every pixel: closed form at its ray
    p, _ = ray_plane_y(rec.o, rec.d)
    v = eye - p
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    if model == "phong":
        x = v @ r
    else:
        h = l + v
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        x = h[:, 1]
    lobe = np.maximum(x, 0.0) ** s
    value = ks * lobe[:, None] * (norm * l[1] if specular == "normalized" else 1.0)
    value[(np.abs(p[:, 0]) > 4.0) | (np.abs(p[:, 2]) > 4.0)] = 0.0  # beyond the plane
    got = rec.image.reshape(-1, 3)
    err = np.abs(got - value).max() / peak.max()
    assert err < 1e-5, err

    # the peak: at the pixel whose ray lands nearest the mirror point, and of the peak value
    h, w = rec.shape
    nearest = np.argmin(np.linalg.norm(p - mirror, axis=1))
    brightest = np.argmax(got[:, 0])
    ny, nx = divmod(nearest, w)
    by, bx = divmod(brightest, w)
    assert max(abs(ny - by), abs(nx - bx)) <= 1, ((ny, nx), (by, bx))
    assert 0 < ny < h - 1 and 0 < nx < w - 1  # the mirror point is in view
    assert np.all(got.max(axis=0) <= peak * (1 + 1e-5))
    assert np.all(got[brightest] >= peak * 0.99), (got[brightest], peak)
    print(
        f"{model}/{specular}: peak {got[brightest]} expected {peak}, "
        f"at {(by, bx)} mirror pixel {(ny, nx)}, max err/peak {err:.1e}"
    )


# --- Gouraud at the vertices, flat per face -------------------------------------------------

LOW_POLY = """
title = "low poly"
[camera]
eye = [0.3, 0.8, 3.5]
target = [0.0, 0.0, 0.0]
fov = 45.0
resolution = [64, 64]
spp = 1
[ambient]
color = [0.05, 0.05, 0.05]
[materials.m]
model = "phong"
kd = [0.6, 0.4, 0.2]
ks = [0.3, 0.3, 0.3]
shininess = 12.0
[[objects]]
shape = "sphere"
detail = 10
material = "m"
translate = [0.1, 0.0, 0.0]
rotate = [1.0, 0.0, 0.5, 25.0]
scale = [1.2, 0.8, 1.0]
[[lights]]
type = "point"
position = [1.5, 2.0, 2.0]
color = [4.0, 4.0, 4.0]
[[lights]]
type = "directional"
direction = [1.0, -0.2, -0.5]
color = [0.4, 0.4, 0.5]
[local]
preset = "physical"
shading = "{shading}"
"""


def test_gouraud_vertex_values(scene_from):
    scene = scene_from(LOW_POLY.format(shading="gouraud"))
    config = physical(shading="gouraud")
    renderer = localmodel.Renderer(scene, config=config)
    got = np.array(renderer.frame.prepare().vertex_colors).T.astype(np.float64)
    ref = NumpyLocal(scene, config)
    expected = ref.vertex_colors(0)
    err = np.abs(got - expected).max()
    assert err < 1e-5, err

    # a camera ray aimed at a visible vertex shades to that vertex's colour. Aimed exactly at
    # it, a ray may slip between the triangles that share it, so it is aimed 1e-5 of the way
    # from the vertex towards the centroid of one of them (the other weights are then ~1e-5).
    eye = np.asarray(scene.camera.eye, np.float64)
    p, n = ref.P[0], ref.N[0]
    faces = ref.meshes[0].faces.astype(np.int64)
    facing = ((eye - p) * n).sum(axis=1) / np.linalg.norm(eye - p, axis=1) > 0.3
    idx = np.flatnonzero(facing)
    assert len(idx) >= 15
    face_of = [np.flatnonzero((faces == i).any(axis=1))[0] for i in idx]
    aim = p[idx] + 1e-5 * (p[faces[face_of]].mean(axis=1) - p[idx])
    o = np.broadcast_to(eye, (len(idx), 3))
    d = aim - eye
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    at_vertex = renderer.shade_rays(o, d)
    assert np.all(cast(renderer.stage, o.astype(np.float32), d.astype(np.float32)).valid)
    err_vertex = np.abs(at_vertex - expected[idx]).max()
    assert err_vertex < 1e-4, err_vertex

    # the render interpolates the vertex colours with the hit's barycentrics
    rec, renderer = render_recorded(scene, config)
    hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
    interp = ref.interpolate(hits, [expected])
    err_pix = np.abs(rec.image.reshape(-1, 3) - interp).max()
    assert err_pix < 1e-5, err_pix
    print(f"gouraud: vertex colours {err:.1e}, rays at vertices {err_vertex:.1e}, pixels {err_pix:.1e}")


def test_flat_constant_per_face(scene_from):
    scene = scene_from(LOW_POLY.format(shading="flat"))
    config = physical(shading="flat")
    rec, renderer = render_recorded(scene, config)
    hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
    got = rec.image.reshape(-1, 3)
    faces = hits.prim[hits.valid]
    colors = got[hits.valid]
    unique_faces = np.unique(faces)
    assert len(unique_faces) >= 25
    multi = 0
    for f in unique_faces:
        c = colors[faces == f]
        if len(c) > 1:
            multi += 1
        assert np.all(c == c[0]), (f, c.min(axis=0), c.max(axis=0))
    assert multi >= 20
    # and each face's colour is the NumPy value at its centroid with its face normal
    expected = NumpyLocal(scene, config).face_colors(0)
    err = np.abs(colors - expected[faces]).max()
    assert err < 1e-5, err
    print(f"flat: {len(unique_faces)} faces seen, colour vs numpy centroid value {err:.1e}")


# --- the classic preset with Phong shading: a point-lit plane with a highlight -------------

CLASSIC_PLANE = """
format = 2
title = "classic: point-lit plane, Phong shading"
[camera]
eye = [0.0, 2.2, 2.6]
target = [0.0, 0.0, 0.0]
fov = 55.0
resolution = [64, 48]
spp = 2
[ambient]
color = [0.1, 0.1, 0.1]
[materials.m]
model = "{model}"
kd = [0.5, 0.4, 0.3]
ks = [0.4, 0.4, 0.4]
ka = [0.3, 0.3, 0.3]
shininess = 24.0
[[objects]]
shape = "plane"
material = "m"
shading = "phong"
scale = [2.0, 1.0, 2.0]
[[lights]]
type = "point"
position = [0.3, 0.8, 0.2]
color = [0.9, 0.9, 0.9]
[local]
preset = "classic"
"""


@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
def test_classic_phong_shading_of_a_point_lit_plane(scene_from, model):
    """``classic`` (the lecture as taught) on a two-triangle plane under a near point light:

        I = clamp(Ka*Ia + C*(Kd*N.L + Ks*lobe)),  L = normalize(x_l - P), V = normalize(eye - P)

    per pixel, exactly: the lecture interpolates x_l - P and eye - P, which are affine in P.
    Normalizing L and V per vertex first (``interpolate = "all"``, a mistake) is far off."""
    scene = scene_from(CLASSIC_PLANE.format(model=model))
    rec, _ = render_recorded(scene)
    p, _ = ray_plane_y(rec.o, rec.d)
    inside = (np.abs(p[:, 0]) <= 2.0) & (np.abs(p[:, 2]) <= 2.0)
    kd, ks, ka, s = np.array([0.5, 0.4, 0.3]), 0.4, 0.3, 24.0
    light, eye = np.array([0.3, 0.8, 0.2]), np.array([0.0, 2.2, 2.6])
    l = light - p
    l /= np.linalg.norm(l, axis=1, keepdims=True)
    v = eye - p
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    if model == "phong":
        r = 2.0 * l[:, 1:2] * np.array([0.0, 1.0, 0.0]) - l
        x = np.einsum("ij,ij->i", r, v)
    else:
        h = l + v
        x = h[:, 1] / np.linalg.norm(h, axis=1)
    lobe = np.maximum(x, 0.0) ** s
    value = np.clip(ka * 0.1 + 0.9 * (kd * l[:, 1:2] + ks * lobe[:, None]), 0.0, 1.0)
    expected = rec.per_pixel(np.where(inside[:, None], value, 0.0))
    keep = rec.all_samples(inside)
    assert keep.sum() > 1500 and expected[keep].max() > 0.5  # the highlight is in view
    err = np.abs(rec.image - expected)[keep].max()
    assert err < 2e-5, err

    wrong = localmodel.Renderer(scene, config=replace(CLASSIC, interpolate="all")).render()
    off = np.abs(wrong - expected)[keep].max()
    assert off > 0.05, off
    print(f"classic {model} Phong shading: max err {err:.1e}; per-vertex L, V: {off:.3f}")
