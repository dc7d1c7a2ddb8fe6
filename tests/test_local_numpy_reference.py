"""The Dr.Jit per-pixel Phong pipeline against an independent NumPy float64 implementation.

The render records the exact rays ``mi.render`` shades (spp = 1, so pixel = sample); the
same rays are cast through ``stage.ray_intersect_preliminary`` to get (object, triangle,
barycentrics), and ``local_helpers.NumpyLocal`` does everything else in float64: model
matrix, (A^T)^-1 normals (``np.linalg.inv``), barycentric interpolation, renormalization,
L and V, Phong / Blinn-Phong, attenuation, the spot profile, ambient, clamp.

The scene has a directional, a point and a spot light, a Phong and a Blinn-Phong material,
and an object under a rotated non-uniform scale. Tolerance: |drjit - numpy| <= 1e-5 *
max(1, |numpy|) per channel (float32 against float64 on values up to ~5). Samples within
1e-4 of a discontinuity of the model (the front-face test N.V = 0; N.L = 0 for classic
specular; the hard spot's cone edge) are left out and counted: float32 rounding may put them
on either side.

Float32 rounding of R.V or N.H (a few ulp) is amplified s-fold by the lobe x^s: with s = 24
and 60 the measured error reached 1.0e-5 in highlights (diffuse-only: 4e-7), so the
materials use s = 16 and 32 (measured max 6.8e-6) and the bound stays 1e-5.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from local_helpers import CLASSIC, PHYSICAL, NumpyLocal, cast, render_recorded

SCENE = """
title = "numpy reference"
[camera]
eye = [0.6, 2.2, 5.0]
target = [0.0, 0.3, 0.0]
fov = 42.0
resolution = [80, 60]
spp = 1

[ambient]
color = [0.04, 0.05, 0.06]

[materials.shiny]
model = "phong"
kd = [0.6, 0.25, 0.1]
ks = [0.35, 0.35, 0.3]
shininess = 16.0

[materials.satin]
model = "blinn-phong"
kd = [0.15, 0.3, 0.6]
ks = [0.4, 0.4, 0.4]
shininess = 32.0
ka = [0.1, 0.1, 0.2]

[materials.floor]
model = "blinn-phong"
kd = [0.4, 0.4, 0.35]
ks = [0.15, 0.15, 0.15]
shininess = 8.0

[[objects]]
shape = "sphere"
detail = 16
material = "shiny"
translate = [-0.9, 0.7, 0.0]
rotate = [0.3, 1.0, 0.2, 40.0]
scale = [1.1, 0.6, 0.8]

[[objects]]
shape = "sphere"
detail = 24
material = "satin"
translate = [0.9, 0.55, 0.4]
scale = [0.55, 0.55, 0.55]

[[objects]]
shape = "plane"
detail = 4
material = "floor"
scale = [3.0, 1.0, 3.0]

[[lights]]
type = "directional"
direction = [-0.3, -1.0, -0.45]
color = [0.5, 0.5, 0.45]

[[lights]]
type = "point"
position = [1.6, 1.9, 1.7]
color = [3.0, 2.8, 2.5]

[[lights]]
type = "spot"
position = [-1.2, 3.0, 1.2]
target = [-0.6, 0.0, 0.2]
cutoff = 35.0
beam = 20.0
color = [5.0, 4.5, 4.0]

[local]
preset = "physical"
"""

CONFIGS = {
    "physical": PHYSICAL,
    "physical-interpolate-all": replace(PHYSICAL, interpolate="all"),
    # every classic switch, but lit per pixel (Phong shading), L and V per pixel
    "classic-per-pixel": replace(CLASSIC, shading="phong", interpolate="normal"),
    # the classic switches with Phong shading as classic interpolates it (N, L, V per vertex)
    "classic-phong-all": replace(CLASSIC, shading="phong"),
}

MARGIN = 1e-4
RESULTS: dict[str, dict] = {}


def discontinuous(scene, config, diag):
    """Samples within MARGIN of a place where the model jumps."""
    near = np.abs(diag["n_dot_v"]) < MARGIN
    if config.specular == "classic":
        for nl in diag["n_dot_l"]:
            near |= np.abs(nl) < MARGIN
    if config.spot == "hard" and config.interpolate == "normal":
        for light in scene.lights:
            if light.type == "spot":
                axis = np.subtract(light.target, light.position)
                axis = axis / np.linalg.norm(axis)
                d = diag["p"] - np.asarray(light.position)
                cos = (d @ axis) / np.linalg.norm(d, axis=1)
                near |= np.abs(np.arccos(np.clip(cos, -1, 1)) - np.radians(light.cutoff)) < MARGIN
    return near


@pytest.fixture(scope="module")
def scene():
    from lightcheck import scenes

    return scenes.loads(SCENE, name="numpy_reference.toml")


@pytest.mark.parametrize("name", list(CONFIGS))
def test_drjit_matches_numpy(scene, name):
    config = CONFIGS[name]
    rec, renderer = render_recorded(scene, config)
    assert rec.spp == 1
    hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
    expected, diag = NumpyLocal(scene, config).phong_pixels(hits)
    got = rec.image.reshape(-1, 3).astype(np.float64)

    # every object and every light actually shows up in the test
    assert set(np.unique(hits.obj[hits.valid])) == {0, 1, 2}
    for j, light in enumerate(scene.lights):
        _, w = NumpyLocal(scene, config).incidence(light, diag["p"][hits.valid])
        assert ((w > 0) & (diag["n_dot_l"][j][hits.valid] > 0.1)).sum() > 50, light.type
    if config.spot == "smooth":
        l = scene.lights[2]
        axis = np.subtract(l.target, l.position) / np.linalg.norm(np.subtract(l.target, l.position))
        d = diag["p"][hits.valid] - np.asarray(l.position)
        theta = np.degrees(np.arccos((d @ axis) / np.linalg.norm(d, axis=1)))
        assert ((theta > l.beam_width + 1) & (theta < l.cutoff - 1)).sum() > 20  # the ramp is seen
    assert expected.max() > 1.0 or config.clamp  # HDR values present under the physical preset

    skip = discontinuous(scene, config, diag) & hits.valid
    keep = ~skip
    err = np.abs(got - expected)[keep] / np.maximum(1.0, np.abs(expected[keep]))
    RESULTS[name] = {
        "max_rel_err": float(err.max()),
        "skipped": int(skip.sum()),
        "max_abs_err": float(np.abs(got - expected)[keep].max()),
    }
    print(name, RESULTS[name])
    assert skip.sum() <= 5
    assert err.max() <= 1e-5, (name, err.max())
    # misses are black in both
    assert np.all(got[~hits.valid] == 0)


def test_frame_shade_pixels_on_numpy_rays(scene):
    """The integrator-free path: ``Renderer.shade_rays`` on rays of our own."""
    from lightcheck import localmodel

    renderer = localmodel.Renderer(scene, config=PHYSICAL, spp=1)
    rng = np.random.default_rng(3)
    eye = np.asarray(scene.camera.eye)
    targets = np.c_[rng.uniform(-2, 2, 2000), rng.uniform(0, 1.2, 2000), rng.uniform(-2, 2, 2000)]
    d = targets - eye
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.broadcast_to(eye, d.shape)
    got = renderer.shade_rays(o, d).astype(np.float64)
    hits = cast(renderer.stage, o.astype(np.float32), d.astype(np.float32))
    expected, diag = NumpyLocal(scene, PHYSICAL).phong_pixels(hits)
    keep = ~(discontinuous(scene, PHYSICAL, diag) & hits.valid)
    assert hits.valid.sum() > 1500
    err = np.abs(got - expected)[keep] / np.maximum(1.0, np.abs(expected[keep]))
    print("shade_rays max rel err", err.max())
    assert err.max() <= 1e-5


@pytest.mark.parametrize(
    "modes", [("flat", "gouraud", "phong"), ("gouraud", "phong", "flat"), ("phong", "flat", "gouraud")]
)
def test_mixed_shading_modes(scene, modes):
    """Objects with their own ``shading``: one frame runs all three pipelines side by side."""
    from lightcheck import scenes

    mixed = scenes.with_overrides(scene, {f"objects.{i}.shading": m for i, m in enumerate(modes)})
    rec, renderer = render_recorded(mixed, PHYSICAL)
    hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
    ref = NumpyLocal(mixed, PHYSICAL)
    expected = ref.pixels(hits)
    _, diag = ref.phong_pixels(hits)
    keep = ~(discontinuous(mixed, PHYSICAL, diag) & hits.valid)
    got = rec.image.reshape(-1, 3).astype(np.float64)
    err = np.abs(got - expected)[keep] / np.maximum(1.0, np.abs(expected[keep]))
    print(modes, "max rel err", err.max())
    assert err.max() <= 1e-5


@pytest.mark.parametrize(
    "shininess",
    [(16.0, 32.0, 8.0), (16.5, 31.7, 8.25), (20.0, 20.0, 20.0), (13.3, 13.3, 13.3), (2.0, 5.0, 0.0)],
    ids=["few-whole", "fractional", "one-whole", "one-fractional", "low"],
)
def test_shininess_code_paths(scene, shininess):
    """The lobe is traced as constants (one value, or a few whole numbers selected per
    material) or as exp2(s log2 x) per pixel (anything else): all agree with NumPy."""
    from lightcheck import scenes

    changed = scenes.with_overrides(
        scene, {f"materials.{m}.shininess": s for m, s in zip(("shiny", "satin", "floor"), shininess)}
    )
    rec, renderer = render_recorded(changed, PHYSICAL)
    hits = cast(renderer.stage, rec.o, rec.d, rec.maxt)
    expected, diag = NumpyLocal(changed, PHYSICAL).phong_pixels(hits)
    keep = ~(discontinuous(changed, PHYSICAL, diag) & hits.valid)
    got = rec.image.reshape(-1, 3).astype(np.float64)
    err = np.abs(got - expected)[keep] / np.maximum(1.0, np.abs(expected[keep]))
    print(shininess, renderer.frame.traced.shininess_bits, "max rel err", err.max())
    assert err.max() <= 1e-5
