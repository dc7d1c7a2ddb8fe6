"""Every ``[local]`` switch moves the image the way docs/physics.md says it should.

Each comparison is the physical preset against the physical preset with only that switch
changed (``local_helpers.physical(key=value)``), on a small scene built to show it. All
renders use the same seed, so pixel sample positions are identical between the two.
"""

from __future__ import annotations

import numpy as np
import pytest

from lightcheck import localmodel
from local_helpers import PHYSICAL, NumpyLocal, cast, luminance, physical, ray_plane_y, render_recorded


def render(scene, config):
    return localmodel.Renderer(scene, config=config).render().astype(np.float64)


# --- scenes -------------------------------------------------------------------------------

LOW_POLY_SPHERE = """
title = "low poly sphere"
[camera]
eye = [0.0, 0.5, 3.2]
target = [0.0, 0.0, 0.0]
fov = 45.0
resolution = [64, 64]
spp = 1
[ambient]
color = [0.02, 0.02, 0.02]
[materials.m]
kd = [0.6, 0.5, 0.4]
ks = [{ks}, {ks}, {ks}]
shininess = 30.0
[[objects]]
shape = "sphere"
detail = 8
material = "m"
rotate = [0.0, 1.0, 0.0, 10.0]
{scale}
[[lights]]
type = "directional"
direction = [-0.6, -0.5, -1.0]
color = [{c}, {c}, {c}]
[[lights]]
type = "point"
position = [1.5, 1.5, 2.0]
color = [{c}, {c}, {c}]
[local]
preset = "physical"
"""


def sphere(scene_from, ks=0.0, c=1.0, scale=None):
    scale_line = "" if scale is None else f"scale = [{scale[0]}, {scale[1]}, {scale[2]}]"
    return scene_from(LOW_POLY_SPHERE.format(ks=ks, c=c, scale=scale_line))


PLANE = """
title = "plane under a light"
[camera]
eye = [0.0, 3.0, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 60.0
resolution = [64, 64]
spp = 1
[materials.m]
kd = [0.6, 0.6, 0.6]
ks = [{ks}, {ks}, {ks}]
shininess = 20.0
[[objects]]
shape = "plane"
detail = {detail}
material = "m"
scale = [2.0, 1.0, 2.0]
[[lights]]
{light}
[local]
preset = "physical"
"""


def plane(scene_from, light, ks=0.0, detail=3):
    return scene_from(PLANE.format(light=light, ks=ks, detail=detail))


# --- renormalize --------------------------------------------------------------------------


def test_renormalize_off_darkens(scene_from):
    scene = sphere(scene_from)
    on = render(scene, PHYSICAL)
    off = render(scene, physical(renormalize_fragment=False))
    lum_on, lum_off = luminance(on).mean(), luminance(off).mean()
    assert lum_off < lum_on * 0.995, (lum_off, lum_on)
    # pixel by pixel: an interpolated unit-vector average is never longer than 1
    assert np.all(off <= on + 1e-6)


# --- clamp --------------------------------------------------------------------------------


def test_clamp_caps_at_one(scene_from):
    scene = sphere(scene_from, ks=0.5, c=3.0)
    hdr = render(scene, PHYSICAL)
    clamped = render(scene, physical(clamp=True))
    assert hdr.max() > 1.5  # an HDR scene
    assert clamped.max() <= 1.0 and clamped.min() >= 0.0
    assert np.abs(clamped - np.clip(hdr, 0.0, 1.0)).max() < 1e-6


# --- attenuation --------------------------------------------------------------------------


def test_no_attenuation_brightens_distant_light(scene_from):
    scene = plane(scene_from, 'type = "point"\nposition = [0.3, 1.5, -0.2]\ncolor = [2.0, 2.0, 2.0]')
    rec, _ = render_recorded(scene)
    none, _ = render_recorded(scene, physical(attenuation="none"))
    p, _ = ray_plane_y(rec.o, rec.d)
    assert np.linalg.norm(p - [0.3, 1.5, -0.2], axis=1).min() >= 1.5 - 1e-6  # d > 1 everywhere
    lit = rec.image > 0
    assert np.all(none.image >= rec.image)
    assert np.all(none.image[lit] > rec.image[lit] * 2.0)  # 1/d^2 <= 1/2.25
    assert luminance(none.image).mean() > 2.0 * luminance(rec.image).mean()


# --- spot ---------------------------------------------------------------------------------

SPOT = (
    'type = "spot"\nposition = [0.0, 2.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\ncutoff = 30.0\n'
    "beam = 15.0\ncolor = [6.0, 6.0, 6.0]"
)
POINT_AT_SPOT = 'type = "point"\nposition = [0.0, 2.0, 0.0]\ncolor = [6.0, 6.0, 6.0]'


def test_hard_spot_is_brighter_inside_and_sharper(scene_from):
    scene = plane(scene_from, SPOT)
    smooth = render(scene, PHYSICAL)
    hard = render(scene, physical(spot="hard"))
    point = render(plane(scene_from, POINT_AT_SPOT), PHYSICAL)
    lit = point[..., 0] > 0
    f_smooth = np.where(lit, smooth[..., 0] / np.where(lit, point[..., 0], 1), 0)
    f_hard = np.where(lit, hard[..., 0] / np.where(lit, point[..., 0], 1), 0)

    assert np.all(hard >= smooth - 1e-7)
    assert (hard[..., 0] > smooth[..., 0] + 1e-3).sum() > 50  # the ramp, brighter
    # hard: only "in" or "out"; smooth: a ring of partial light
    assert np.all((np.abs(f_hard - 1) < 1e-5) | (f_hard == 0))
    ramp = (f_smooth > 0.02) & (f_smooth < 0.98)
    assert ramp.sum() > 100

    # a sharper edge: the largest jump between neighbouring pixels
    def jump(img):
        return max(
            np.abs(np.diff(img[..., 0], axis=0)).max(),
            np.abs(np.diff(img[..., 0], axis=1)).max(),
        )

    assert jump(hard) > 3.0 * jump(smooth)


# --- specular -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "model,norm", [("phong", lambda s: (s + 2) / 2), ("blinn-phong", lambda s: (s + 8) / 8)]
)
def test_classic_specular_changes_peak_by_the_normalization(scene_from, model, norm):
    text = PLANE.replace("kd = [0.6, 0.6, 0.6]", 'kd = [0.0, 0.0, 0.0]\nmodel = "' + model + '"')
    light = 'type = "directional"\ndirection = [0.4, -2.0, 0.3]'
    scene = scene_from(text.format(light=light, ks=0.5, detail=1))
    normalized = render(scene, PHYSICAL)
    classic = render(scene, physical(specular="classic"))
    s = 20.0
    n_dot_l = 2.0 / np.linalg.norm([0.4, -2.0, 0.3])
    factor = norm(s) * n_dot_l
    peak_n, peak_c = normalized[..., 0].max(), classic[..., 0].max()
    assert np.argmax(normalized[..., 0]) == np.argmax(classic[..., 0])
    assert abs(peak_n / peak_c / factor - 1) < 1e-5, (peak_n / peak_c, factor)
    assert abs(peak_c - 0.5) < 0.01  # classic: Ks * C at the mirror point


# --- normal matrix ------------------------------------------------------------------------


def test_model_normal_matrix_wrong_only_under_nonuniform_scale(scene_from):
    squashed = sphere(scene_from, ks=0.3, scale=(1.6, 0.5, 1.0))
    right = render(squashed, PHYSICAL)
    wrong = render(squashed, physical(normal_matrix="model"))
    assert np.abs(right - wrong).max() > 0.2
    assert np.abs(luminance(right) - luminance(wrong)).mean() > 0.01

    uniform = sphere(scene_from, ks=0.3, scale=(1.3, 1.3, 1.3))
    right = render(uniform, PHYSICAL)
    wrong = render(uniform, physical(normal_matrix="model"))
    assert np.abs(right - wrong).max() < 1e-5 * max(1.0, right.max())


# --- interpolate --------------------------------------------------------------------------

NEAR_POINT = 'type = "point"\nposition = [0.2, 0.3, 0.1]\ncolor = [0.3, 0.3, 0.3]'
DIRECTIONAL = 'type = "directional"\ndirection = [0.3, -1.0, 0.2]'


@pytest.mark.parametrize("renormalize", [True, False])
def test_interpolate_all(scene_from, renormalize):
    """Per-vertex L, V: far off near a point light close to the surface. Under a directional
    light L is the same at every vertex, so a diffuse surface is unchanged (with or without
    renormalization: the barycentric weights sum to 1); with a specular term the interpolated V
    still differs, slightly when renormalized, by ~20% of the mean when not (measured)."""
    base = physical(renormalize_fragment=renormalize)
    alll = physical(renormalize_fragment=renormalize, interpolate="all")
    near = plane(scene_from, NEAR_POINT)
    a, b = render(near, base), render(near, alll)
    rel_point = np.abs(a - b).mean() / a.mean()
    assert rel_point > 0.3

    diffuse = plane(scene_from, DIRECTIONAL)
    a, b = render(diffuse, base), render(diffuse, alll)
    assert np.abs(a - b).max() < 1e-6

    shiny = plane(scene_from, DIRECTIONAL, ks=0.4)
    a, b = render(shiny, base), render(shiny, alll)
    rel_spec = np.abs(a - b).mean() / a.mean()
    assert 1e-3 < rel_spec < rel_point


# --- shading ------------------------------------------------------------------------------


def test_shading_modes_differ_on_low_poly_sphere(scene_from):
    scene = sphere(scene_from, ks=0.4)
    images = {mode: render(scene, physical(shading=mode)) for mode in ("flat", "gouraud", "phong")}
    for a, b in [("flat", "gouraud"), ("flat", "phong"), ("gouraud", "phong")]:
        diff = np.abs(images[a] - images[b])
        assert diff.max() > 0.1 and diff.mean() > 2e-3, (a, b, diff.max(), diff.mean())
    # flat has one colour per face: few distinct values; Phong has (nearly) one per pixel
    distinct = {m: len(np.unique(img.reshape(-1, 3), axis=0)) for m, img in images.items()}
    assert distinct["flat"] <= 8 * 4 + 1  # detail 8: 8 x 4 faces, plus black
    assert distinct["phong"] > 10 * distinct["flat"]
    # Phong shading keeps the highlight that Gouraud smears between vertices
    assert images["phong"].max() > images["gouraud"].max()


# --- shadows ------------------------------------------------------------------------------

SHADOW_SCENE = """
title = "sphere over a plane"
[camera]
eye = [0.0, 4.0, 2.0]
target = [0.0, 0.0, 0.0]
fov = 50.0
resolution = [64, 64]
spp = 1
[ambient]
color = [0.05, 0.05, 0.05]
[materials.m]
kd = [0.6, 0.6, 0.6]
ks = [0.2, 0.2, 0.2]
shininess = 10.0
[[objects]]
shape = "plane"
detail = 2
material = "m"
scale = [3.0, 1.0, 3.0]
[[objects]]
shape = "sphere"
detail = 32
material = "m"
translate = [0.0, 1.0, 0.0]
scale = [0.6, 0.6, 0.6]
[[lights]]
type = "point"
position = [0.5, 3.0, 0.3]
color = [6.0, 6.0, 6.0]
[local]
preset = "physical"
"""


def test_shadows_darken_occluded_only(scene_from):
    scene = scene_from(SHADOW_SCENE)
    rec, renderer = render_recorded(scene)
    shadowed, _ = render_recorded(scene, physical(shadows=True))
    off, on = rec.image.reshape(-1, 3), shadowed.image.reshape(-1, 3)
    assert np.all(on <= off + 1e-7)

    # plane samples: does the segment to the light pass through the sphere (centre c, r 0.6)?
    light, c, r = np.array([0.5, 3.0, 0.3]), np.array([0.0, 1.0, 0.0]), 0.6
    p, t = ray_plane_y(rec.o, rec.d)
    hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
    on_plane = hits.valid & (hits.obj == 0)
    on_sphere = hits.valid & (hits.obj == 1)
    seg = light - p
    s = np.clip(((c - p) * seg).sum(axis=1) / (seg * seg).sum(axis=1), 0, 1)
    miss = np.linalg.norm(p + s[:, None] * seg - c, axis=1)
    umbra = on_plane & (miss < 0.9 * r)
    clear = on_plane & (miss > 1.05 * r)
    assert umbra.sum() > 30 and clear.sum() > 1000
    # only the ambient term is left: Ia * (Kd + Ks * A(s, N.V)), N = +y on the plane
    numpy = NumpyLocal(scene, PHYSICAL)
    mu = -rec.d[umbra][:, 1].astype(np.float64)
    ambient = numpy.ia * (numpy.kd[0] + numpy.ks[0] * numpy.albedo(np.zeros(len(mu), int), mu)[:, None])
    assert np.abs(on[umbra] - ambient).max() < 1e-5
    assert np.all(off[umbra] > 5 * ambient)  # it was lit without shadows
    assert np.abs(on[clear] - off[clear]).max() == 0.0  # unoccluded: unchanged

    # the sphere's own lit side is not shadowed by its facets (terminator offset)
    _, diag = NumpyLocal(scene, PHYSICAL).phong_pixels(hits)
    lit_side = on_sphere & (diag["n_dot_l"][0] > 0.2)
    assert lit_side.sum() > 100
    assert np.abs(on[lit_side] - off[lit_side]).max() == 0.0
