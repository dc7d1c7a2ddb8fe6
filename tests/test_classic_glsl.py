"""The ``classic`` preset against the lecture's GLSL shaders on a real OpenGL rasterizer.

``glsl_lecture`` renders the lecture's flat, Gouraud and Phong pipelines with moderngl on
a headless EGL context (Mesa llvmpipe in CI); the Dr.Jit local model renders the same
scene with ``classic`` and that shading. Away from silhouettes (pixels whose samples all
see one object, and whose neighbours do too) they must agree to a median |diff| < 1e-3
(docs/physics.md, "The classic preset"), on a scene with a non-uniformly scaled and rotated
mesh, where the mistakes (normals through M, per-vertex L and V, ...) cost far more.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("moderngl")

import glsl_lecture  # noqa: E402
from lightcheck import localmodel  # noqa: E402
from lightcheck.localmodel import PRESETS  # noqa: E402

SCENE = """
format = 2
title = "classic against GLSL"
[camera]
eye = [0.4, 2.0, 5.0]
target = [0.0, 0.5, 0.0]
fov = 40.0
resolution = [96, 72]
spp = 64
[ambient]
color = [0.08, 0.08, 0.1]
[materials.shiny]
model = "phong"
kd = [0.55, 0.25, 0.12]
ks = [0.35, 0.35, 0.35]
shininess = 20.0
[materials.satin]
model = "blinn-phong"
kd = [0.15, 0.3, 0.55]
ks = [0.3, 0.3, 0.3]
shininess = 40.0
ka = [0.1, 0.15, 0.3]
[materials.floor]
kd = [0.45, 0.45, 0.4]
ks = [0.1, 0.1, 0.1]
shininess = 8.0
[[objects]]
shape = "sphere"
detail = 20
material = "shiny"
translate = [-0.9, 0.8, 0.0]
rotate = [0.3, 1.0, 0.2, 35.0]
scale = [1.2, 0.55, 0.8]
[[objects]]
shape = "pawn"
detail = 20
material = "satin"
translate = [1.0, 0.0, 0.3]
scale = [0.5, 0.75, 0.5]
[[objects]]
shape = "plane"
detail = 6
material = "floor"
scale = [3.0, 1.0, 3.0]
[[lights]]
type = "directional"
direction = [-0.4, -1.0, -0.5]
color = [0.5, 0.5, 0.45]
[[lights]]
type = "point"
position = [1.5, 1.8, 1.6]
color = [0.6, 0.55, 0.5]
[[lights]]
type = "spot"
position = [-1.2, 3.0, 1.5]
target = [-0.6, 0.0, 0.2]
cutoff = 30.0
color = [0.5, 0.5, 0.5]
[local]
preset = "classic"
"""

RESULTS: dict[str, dict] = {}


def interior(obj_id: np.ndarray) -> np.ndarray:
    """Pixels entirely covered by one object, as are their 8 neighbours."""
    ok = obj_id >= 0
    pad = np.pad(obj_id, 1, constant_values=-1)
    h, w = obj_id.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            ok &= pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] == obj_id
    return ok


@pytest.fixture(scope="module")
def scene():
    from lightcheck import scenes

    return scenes.loads(SCENE, name="classic_glsl.toml")


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_classic_matches_the_lecture_shaders(scene, shading):
    gl, obj_id = glsl_lecture.render(scene, shading, k=8)
    mask = interior(obj_id)
    assert mask.mean() > 0.5 and set(np.unique(obj_id[mask])) == {0, 1, 2}
    classic = replace(PRESETS["classic"], shading=shading)
    local = localmodel.Renderer(scene, config=classic).render().astype(np.float64)
    diff = np.abs(local - gl).max(axis=-1)[mask]
    assert gl[mask].mean() > 0.1  # something is lit
    naive = localmodel.Renderer(scene, config=replace(PRESETS["naive"], shading=shading)).render()
    # the mistakes show on the squashed, rotated sphere (the floor's normals survive them)
    naive_diff = np.abs(naive - gl).max(axis=-1)[mask & (obj_id == 0)]
    RESULTS[shading] = {
        "median": float(np.median(diff)),
        "p95": float(np.percentile(diff, 95)),
        "naive_median": float(np.median(naive_diff)),
    }
    print(shading, RESULTS[shading])
    assert np.median(diff) < 1e-3, RESULTS[shading]
    assert np.median(naive_diff) > 10 * max(np.median(diff), 1e-3), RESULTS[shading]
