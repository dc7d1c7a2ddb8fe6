"""The normal matrix (localmodel.normals): normals stay perpendicular to tangents.

A tangent t maps like a point difference, t' = A t; a normal must map so that n'.t' = 0.
Tangents here are the edge vectors of a mesh's triangles (exactly perpendicular to the
triangle's face normal, and to a cube's per-face vertex normals), transformed by A.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from lightcheck import localmodel
from lightcheck.localmodel.normals import normal_matrix, transform_normal
from lightcheck.scenes import geometry, meshes
from local_helpers import physical

ROT = geometry.rotation([0.4, 1.0, -0.3], 37.0)
NONUNIFORM = ROT @ np.diag([3.0, 0.5, 1.0])
#: scaled along axes that are not the object's own (a rotation before the scale): a cube's
#: axis-aligned faces keep their normals under a plain R*S, even with the wrong matrix
SANDWICH = ROT @ np.diag([3.0, 0.5, 1.0]) @ geometry.rotation([1.0, -0.2, 0.5], 50.0)
MATRICES = {"R*S": NONUNIFORM, "R*S*R2": SANDWICH}


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def transformed(a, normals, kind="inverse-transpose", renormalize=True):
    """Dr.Jit: normals (K, 3) through normal_matrix(A, kind) and transform_normal; as float64."""
    am = mi.Matrix3f(np.asarray(a, np.float32))
    n = mi.Vector3f(np.ascontiguousarray(np.asarray(normals, np.float32).T))
    nm = normal_matrix(am, kind, renormalize)
    out = transform_normal(nm, am, n, renormalize)
    dr.eval(out)
    return np.array(out).T.astype(np.float64)


def face_normals_and_edges(mesh):
    p = mesh.positions.astype(np.float64)[mesh.faces.astype(np.int64)]
    edges = [p[:, 1] - p[:, 0], p[:, 2] - p[:, 1], p[:, 0] - p[:, 2]]
    n = unit(np.cross(edges[0], -edges[2]))
    return n, edges


def max_tangent_error(a, normals, edges, kind):
    n = transformed(a, normals, kind)
    err = 0.0
    for e in edges:
        t = unit(e @ np.asarray(a, np.float64).T)
        err = max(err, float(np.abs(np.einsum("ij,ij->i", n, t)).max()))
    return err, n


@pytest.mark.parametrize("matrix", list(MATRICES))
@pytest.mark.parametrize("shape", ["sphere", "torus", "cube"])
def test_inverse_transpose_keeps_normals_perpendicular(shape, matrix):
    a = MATRICES[matrix]
    mesh = meshes.builtin(shape, 12 if shape != "cube" else None)
    normals, edges = face_normals_and_edges(mesh)
    err_it, n = max_tangent_error(a, normals, edges, "inverse-transpose")
    err_model, _ = max_tangent_error(a, normals, edges, "model")
    print(f"{shape} {matrix}: max |n'.t'| inverse-transpose {err_it:.1e}, model {err_model:.2e}")
    assert err_it < 1e-6
    if shape == "cube" and matrix == "R*S":
        assert err_model < 1e-6  # axis-aligned faces under an axis-aligned scale
    else:
        assert err_model > 1e-2
    assert np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-6
    # the direction is (A^T)^-1 n (up to a positive scale), computed by NumPy's inverse
    expected = unit(normals @ np.linalg.inv(a))  # rows: ((A^T)^-1 n)^T = n^T A^-1
    assert np.abs(n - expected).max() < 1e-6


def test_cube_vertex_normals_perpendicular_to_their_faces():
    """The cube's per-face vertex normals (not derived from the winding) after the transform."""
    mesh = meshes.cube()
    f = mesh.faces.astype(np.int64)
    p = mesh.positions.astype(np.float64)
    a = SANDWICH
    n = transformed(a, mesh.normals)
    for k0, k1 in [(0, 1), (1, 2), (2, 0)]:
        t = unit((p[f[:, k1]] - p[f[:, k0]]) @ a.T)
        for k in range(3):
            assert np.abs(np.einsum("ij,ij->i", n[f[:, k]], t)).max() < 1e-6
    wrong = transformed(a, mesh.normals, "model")
    t = unit((p[f[:, 1]] - p[f[:, 0]]) @ a.T)
    assert np.abs(np.einsum("ij,ij->i", wrong[f[:, 0]], t)).max() > 1e-2


def test_unnormalized_inverse_transpose_is_the_true_inverse():
    """renormalize = False: the matrix is (A^T)^-1 itself, not a multiple of it."""
    a = mi.Matrix3f(NONUNIFORM.astype(np.float32))
    nm = np.array(normal_matrix(a, "inverse-transpose", renormalize=False))[..., 0]
    assert np.allclose(nm, np.linalg.inv(NONUNIFORM).T, rtol=1e-5, atol=1e-6)
    scaled = np.array(normal_matrix(a, "inverse-transpose", renormalize=True))[..., 0]
    # cof(A) * sign(det A) = |det A| (A^T)^-1
    assert np.allclose(
        scaled, abs(np.linalg.det(NONUNIFORM)) * np.linalg.inv(NONUNIFORM).T, rtol=1e-5, atol=1e-6
    )


@pytest.mark.parametrize("renormalize", [True, False])
@pytest.mark.parametrize("scale", [[-1.0, 1.0, 1.0], [-1.5, 0.7, 1.2], [2.0, -0.5, 3.0]])
def test_mirror_keeps_normals_outward(scale, renormalize):
    mesh = meshes.sphere(16)
    a = ROT @ np.diag(scale)
    assert np.linalg.det(a) < 0
    n = transformed(a, mesh.normals, renormalize=renormalize)
    p = mesh.positions.astype(np.float64) @ a.T  # centre at the origin
    outward = np.einsum("ij,ij->i", unit(n), unit(p))
    assert outward.min() > 0.05, outward.min()
    # the flat pipeline's face normals (winding cross product, then the normal matrix) too
    fn, _ = face_normals_and_edges(mesh)
    nf = transformed(a, fn, renormalize=renormalize)
    centroids = mesh.positions.astype(np.float64)[mesh.faces.astype(np.int64)].mean(axis=1) @ a.T
    assert np.einsum("ij,ij->i", nf, centroids).min() > 0


@pytest.mark.parametrize(
    "scale",
    [
        [1.0, 1e-7, 1.0],
        [1.0, 0.0, 1.0],
        [1e-7, 1e-7, 1.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 0.0],
        [1e-7, 1e-7, 1e-7],
    ],
)
def test_singular_scales_stay_finite_and_unit(scale):
    mesh = meshes.sphere(16)
    a = ROT @ np.diag(scale)
    for kind in ("inverse-transpose", "model"):
        n = transformed(a, mesh.normals, kind)
        assert np.all(np.isfinite(n)), kind
        assert np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-6, kind
    n = transformed(a, mesh.normals)
    # Where (A^T)^-1 exists (1e-7) its direction, from NumPy in float64
    if all(s != 0 for s in scale):
        expected = unit(mesh.normals.astype(np.float64) @ np.linalg.inv(a))
        assert np.abs(n - expected).max() < 1e-5
    # Flattened along y: every normal with a y component becomes R (0, +-1, 0)
    if scale[0] == scale[2] == 1.0 and scale[1] in (0.0, 1e-7):
        ny = mesh.normals[:, 1]
        sel = np.abs(ny) > 1e-3
        expected = np.sign(ny[sel])[:, None] * ROT[:, 1]
        assert np.abs(n[sel] - expected).max() < 1e-4


def test_frame_vertex_stage_uses_the_inverse_transpose(scene_from):
    """The frame's world normals under a rotated non-uniform scale, vs NumPy, per variant."""
    scene = scene_from("""
title = "scaled"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 40.0
resolution = [32, 32]
spp = 1
[materials.m]
kd = [0.5, 0.5, 0.5]
[[objects]]
shape = "sphere"
detail = 12
material = "m"
translate = [0.2, -0.1, 0.3]
rotate = [0.4, 1.0, -0.3, 37.0]
scale = [3.0, 0.5, 1.0]
""")
    mesh = geometry.object_mesh(scene.objects[0])
    a = geometry.model_matrix(scene.objects[0])[:3, :3]
    assert np.allclose(a, NONUNIFORM)
    for kind, nm in (("inverse-transpose", np.linalg.inv(a).T), ("model", a)):
        r = localmodel.Renderer(scene, config=physical(normal_matrix=kind))
        got = np.array(r.frame.prepare().normals).T
        expected = unit(mesh.normals.astype(np.float64) @ nm.T)
        assert np.abs(got - expected).max() < 1e-6, kind
