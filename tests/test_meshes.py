"""Built-in meshes (scenes/meshes.py): layout, winding, closedness, volume; file loading."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lightcheck.scenes import meshes
from lightcheck.scenes.meshes import MeshData

CLOSED = ["sphere", "cube", "cylinder", "torus", "pawn"]
SHAPES = CLOSED + ["plane"]
DETAILS = [3, 8, 32]  # lathes need >= 3 segments around; the plane takes any >= 1


def shape_detail_cases():
    return [(s, d) for s in SHAPES for d in ([None] if s == "cube" else DETAILS)]


def _build(request):
    shape, detail = request.param
    return shape, detail, meshes.builtin(shape, detail)


@pytest.fixture(scope="module", params=shape_detail_cases(), ids=lambda c: f"{c[0]}-{c[1]}")
def case(request):
    return _build(request)


@pytest.fixture(
    scope="module", params=[c for c in shape_detail_cases() if c[0] in CLOSED], ids=lambda c: f"{c[0]}-{c[1]}"
)
def closed_case(request):
    return _build(request)


# --- helpers -----------------------------------------------------------------


def signed_volume(mesh: MeshData) -> float:
    """Divergence theorem: sum over faces of p0 . (p1 x p2) / 6."""
    p = mesh.positions.astype(np.float64)[mesh.faces]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def triangle_areas(mesh: MeshData) -> np.ndarray:
    p = mesh.positions.astype(np.float64)[mesh.faces]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def welded_faces(mesh: MeshData) -> np.ndarray:
    """Faces re-indexed onto vertices welded by position (rounded to 1e-6)."""
    key = np.round(mesh.positions.astype(np.float64) / 1e-6).astype(np.int64)
    _, ids = np.unique(key, axis=0, return_inverse=True)
    return ids.reshape(-1)[mesh.faces.astype(np.int64)]


def edge_counts(faces: np.ndarray, directed: bool) -> np.ndarray:
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    if not directed:
        edges = np.sort(edges, axis=1)
    return np.unique(edges, axis=0, return_counts=True)[1]


def inscribed(n: int) -> float:
    """Area of the regular n-gon inscribed in the unit circle, over pi."""
    return n * math.sin(2 * math.pi / n) / (2 * math.pi)


# --- every built-in shape ---------------------------------------------------------


def test_layout_and_dtypes(case):
    _, _, m = case
    assert m.positions.dtype == np.float32 and m.positions.ndim == 2 and m.positions.shape[1] == 3
    assert m.normals.dtype == np.float32 and m.normals.shape == m.positions.shape
    assert m.faces.dtype == np.uint32 and m.faces.ndim == 2 and m.faces.shape[1] == 3
    assert len(m.faces) > 0 and m.faces.max() < len(m.positions)
    assert len(np.unique(m.faces)) == len(m.positions), "every vertex is used by a face"
    assert np.isfinite(m.positions).all() and np.isfinite(m.normals).all()


def test_unit_normals(case):
    _, _, m = case
    np.testing.assert_allclose(np.linalg.norm(m.normals.astype(np.float64), axis=1), 1.0, atol=1e-6)


def test_winding_is_ccw_seen_from_the_normals(case):
    _, _, m = case
    mean_normal = m.normals.astype(np.float64)[m.faces].mean(axis=1)
    assert (np.einsum("ij,ij->i", meshes.face_normals(m), mean_normal) > 0).all()


def test_no_degenerate_triangles(case):
    _, _, m = case
    assert triangle_areas(m).min() > 1e-8
    w = welded_faces(m)
    assert ((w[:, 0] != w[:, 1]) & (w[:, 1] != w[:, 2]) & (w[:, 2] != w[:, 0])).all()


def test_closed_shapes_are_watertight_and_consistently_oriented(closed_case):
    _, _, m = closed_case
    w = welded_faces(m)
    assert (edge_counts(w, directed=False) == 2).all(), "every edge shared by exactly two faces"
    assert (edge_counts(w, directed=True) == 1).all(), "neighbours traverse a shared edge oppositely"


def test_volume_close_to_analytic(closed_case):
    shape, detail, m = closed_case
    n = detail or 32
    volume = signed_volume(m)
    assert volume > 0
    if shape == "cube":
        assert volume == pytest.approx(8.0, rel=1e-6)
    elif shape == "cylinder":  # an exact prism over the inscribed n-gon
        assert volume == pytest.approx(2 * math.pi * inscribed(n), rel=1e-5)
    elif shape in ("sphere", "torus"):  # inscribed: a little smaller, O(1/n^2)
        exact, k = (
            (4 / 3 * math.pi, min(n, 2 * max(n // 2, 2)))
            if shape == "sphere"
            else (2 * math.pi**2 * 1.0 * 0.25**2, max(n // 2, 3))
        )
        assert exact * (1 - 3 * (1 - inscribed(k))) < volume < exact


def test_pawn_volume_converges():
    coarse, fine = (signed_volume(meshes.pawn(d)) for d in (32, 256))
    assert 0 < coarse < fine
    assert coarse == pytest.approx(fine, rel=0.02)


def test_builtin_default_details():
    for shape, default in [("sphere", 32), ("cylinder", 32), ("torus", 32), ("pawn", 32), ("plane", 1)]:
        a, b = meshes.builtin(shape), getattr(meshes, shape)(default)
        assert np.array_equal(a.positions, b.positions) and np.array_equal(a.faces, b.faces)
    assert np.array_equal(meshes.builtin("cube", 7).positions, meshes.cube().positions)
    with pytest.raises(ValueError):
        meshes.builtin("teapot")


# --- shape by shape --------------------------------------------------------------


@pytest.mark.parametrize("detail", [3, 4, 8, 33])
def test_sphere(detail):
    m = meshes.sphere(detail)
    rings = max(detail // 2, 2)
    assert len(m.positions) == (rings + 1) * detail  # one pole vertex per segment
    assert len(m.faces) == 2 * detail * (rings - 1)  # pole caps are triangles only
    np.testing.assert_allclose(np.linalg.norm(m.positions, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(m.normals, m.positions, atol=1e-6)
    assert m.positions[:, 1].min() == -1.0 and m.positions[:, 1].max() == 1.0


def test_cube():
    m = meshes.cube()
    assert m.positions.shape == (24, 3) and m.faces.shape == (12, 3)
    assert set(np.abs(m.positions).ravel()) == {1.0}
    # each vertex lies on the face its normal names, and normals are the six axes
    assert np.allclose((m.positions * m.normals).sum(axis=1), 1.0)
    assert len(np.unique(m.normals, axis=0)) == 6
    np.testing.assert_allclose(meshes.face_normals(m), m.normals[m.faces[:, 0]], atol=1e-12)


@pytest.mark.parametrize("detail", [1, 2, 5])
def test_plane(detail):
    m = meshes.plane(detail)
    assert len(m.positions) == (detail + 1) ** 2 and len(m.faces) == 2 * detail**2
    assert (m.positions[:, 1] == 0).all()
    assert m.positions[:, [0, 2]].min() == -1 and m.positions[:, [0, 2]].max() == 1
    assert (m.normals == np.float32([0, 1, 0])).all()
    np.testing.assert_allclose(meshes.face_normals(m), [[0, 1, 0]] * len(m.faces), atol=1e-12)
    assert triangle_areas(m).sum() == pytest.approx(4.0)
    counts = edge_counts(welded_faces(m), directed=False)
    assert (counts == 1).sum() == 4 * detail and set(counts) <= {1, 2}  # open only at its rim


@pytest.mark.parametrize("detail", [3, 32])
def test_cylinder(detail):
    m = meshes.cylinder(detail)
    p, n = m.positions.astype(np.float64), m.normals.astype(np.float64)
    assert abs(p[:, 1]).max() == 1.0 and np.hypot(p[:, 0], p[:, 2]).max() == pytest.approx(1.0)
    cap = np.abs(n[:, 1]) > 0.5
    np.testing.assert_allclose(n[cap], np.c_[0 * p[cap, 1], np.sign(p[cap, 1]), 0 * p[cap, 1]])
    side = ~cap  # radial unit normals equal the (x, 0, z) of the vertex on a unit circle
    np.testing.assert_allclose(n[side], np.c_[p[side, 0], 0 * p[side, 1], p[side, 2]], atol=1e-6)
    assert side.sum() == 2 * detail and cap.sum() == 4 * detail  # caps have their own vertices


@pytest.mark.parametrize("detail", [3, 8, 32])
def test_torus(detail):
    m = meshes.torus(detail)
    tube = max(detail // 2, 3)
    assert len(m.faces) == 2 * detail * tube
    p = m.positions.astype(np.float64)
    ring = np.hypot(p[:, 0], p[:, 2])
    centre = np.c_[p[:, 0] / ring, 0 * ring, p[:, 2] / ring]  # nearest point of the major circle
    np.testing.assert_allclose(np.linalg.norm(p - centre, axis=1), 0.25, atol=1e-6)
    np.testing.assert_allclose(m.normals, (p - centre) / 0.25, atol=1e-5)
    assert abs(p[:, 1]).max() <= 0.25 + 1e-6 and 0.75 - 1e-6 <= ring.min() <= ring.max() <= 1.25 + 1e-6
    if tube % 4 == 0:  # the tube's top, bottom and outer equator are then vertex rings
        assert abs(p[:, 1]).max() == pytest.approx(0.25) and ring.max() == pytest.approx(1.25)


@pytest.mark.parametrize("detail", [3, 8, 32, 64])
def test_pawn(detail):
    m = meshes.pawn(detail)
    p, n = m.positions.astype(np.float64), m.normals.astype(np.float64)
    assert p[:, 1].min() == 0.0 and p[:, 1].max() == 2.0
    assert np.hypot(p[:, 0], p[:, 2]).max() <= 0.6 + 1e-6
    # a lathe: normals lie in the vertex's meridian plane (no component around the axis)
    around = np.c_[-p[:, 2], 0 * p[:, 1], p[:, 0]]
    assert np.abs((n * around).sum(axis=1)).max() < 1e-5
    # the bottom disc is flat and faces down; the head's pole faces up
    bottom = (p[m.faces, 1] == 0).all(axis=1)
    assert bottom.sum() == detail
    np.testing.assert_allclose(meshes.face_normals(m)[bottom], [[0, -1, 0]] * detail, atol=1e-9)
    np.testing.assert_allclose(n[p[:, 1] == 2.0], [[0, 1, 0]] * detail, atol=1e-6)
    # the bottom edge is a sharp corner: duplicated vertices with the disc's and the side's normals
    rim = (p[:, 1] == 0) & (np.hypot(p[:, 0], p[:, 2]) > 0.59)
    assert rim.sum() == 2 * detail and sorted(set(np.round(n[rim, 1]))) == [-1.0, 0.0]


def test_smooth_normals_are_area_weighted():
    # tetrahedron at the origin; at (1, 0, 0) the faces -z, -y (area 1/2 each) and
    # the slanted face (area sqrt(3)/2, normal (1,1,1)/sqrt(3)) sum to (1/2, 0, 0).
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    n = meshes.smooth_normals(p, f)
    np.testing.assert_allclose(n[0], -np.ones(3) / math.sqrt(3), atol=1e-12)
    np.testing.assert_allclose(n[1], [1, 0, 0], atol=1e-12)


# --- load_file ------------------------------------------------------------------

OCTAHEDRON = MeshData(
    np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float32),
    np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float32),
    np.array(
        [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], np.uint32
    ),
)


@pytest.fixture(scope="module")
def mitsuba():
    pytest.importorskip("mitsuba")
    from lightcheck.scenes import runtime

    try:
        runtime.init("llvm_ad_rgb")
    except runtime.RuntimeSetupError as error:
        pytest.skip(str(error))
    import mitsuba as mi

    return mi


def write_ply(path, mesh: MeshData, normals: bool, binary: bool):
    props = ["x", "y", "z"] + (["nx", "ny", "nz"] if normals else [])
    header = [
        "ply",
        f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
        f"element vertex {len(mesh.positions)}",
        *[f"property float {p}" for p in props],
        f"element face {len(mesh.faces)}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    vertex = np.hstack([mesh.positions, mesh.normals] if normals else [mesh.positions])
    with open(path, "wb") as f:
        f.write(("\n".join(header) + "\n").encode())
        if binary:
            f.write(vertex.astype("<f4").tobytes())
            faces = np.zeros(len(mesh.faces), [("n", "u1"), ("i", "<i4", 3)])
            faces["n"], faces["i"] = 3, mesh.faces
            f.write(faces.tobytes())
        else:
            f.write("".join(" ".join(f"{v:.9g}" for v in row) + "\n" for row in vertex).encode())
            f.write("".join(f"3 {a} {b} {c}\n" for a, b, c in mesh.faces).encode())


def write_obj(path, mesh: MeshData, normals: bool):
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.positions]
    if normals:
        lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.normals]
        lines += ["f " + " ".join(f"{i + 1}//{i + 1}" for i in face) for face in mesh.faces]
    else:
        lines += ["f " + " ".join(str(i + 1) for i in face) for face in mesh.faces]
    path.write_text("\n".join(lines) + "\n")


def canonical_triangles(mesh: MeshData) -> np.ndarray:
    """Faces as (position, normal) corners, independent of vertex order, keeping the winding."""
    corners = np.round(np.hstack([mesh.positions, mesh.normals]).astype(np.float64), 5)[mesh.faces]
    rows = []
    for tri in corners:
        first = min(range(3), key=lambda k: tuple(tri[k]))
        rows.append(np.roll(tri, -first, axis=0).ravel())
    rows = np.array(rows)
    return rows[np.lexsort(rows.T[::-1])]


@pytest.mark.parametrize("binary", [False, True], ids=["ascii", "binary"])
def test_load_ply_with_normals_is_exact(mitsuba, tmp_path, binary):
    for mesh in (meshes.cube(), meshes.pawn(8)):
        write_ply(tmp_path / "m.ply", mesh, normals=True, binary=binary)
        loaded = meshes.load_file(tmp_path / "m.ply")
        assert loaded.positions.dtype == np.float32 and loaded.faces.dtype == np.uint32
        np.testing.assert_array_equal(loaded.positions, mesh.positions)
        np.testing.assert_array_equal(loaded.faces, mesh.faces)
        np.testing.assert_allclose(loaded.normals, mesh.normals, atol=1e-6)


def test_load_obj_with_normals_matches_ply(mitsuba, tmp_path):
    mesh = meshes.sphere(8)
    write_obj(tmp_path / "m.obj", mesh, normals=True)
    write_ply(tmp_path / "m.ply", mesh, normals=True, binary=True)
    from_obj, from_ply = (meshes.load_file(tmp_path / n) for n in ("m.obj", "m.ply"))
    assert from_obj.positions.shape == mesh.positions.shape  # may be re-ordered, not merged
    np.testing.assert_allclose(canonical_triangles(from_obj), canonical_triangles(mesh), atol=1e-6)
    np.testing.assert_allclose(canonical_triangles(from_obj), canonical_triangles(from_ply), atol=1e-6)


@pytest.mark.parametrize("name", ["m.obj", "m.ply"])
def test_load_without_normals_gets_smooth_normals(mitsuba, tmp_path, name):
    if name.endswith(".obj"):
        write_obj(tmp_path / name, OCTAHEDRON, normals=False)
    else:
        write_ply(tmp_path / name, OCTAHEDRON, normals=False, binary=False)
    loaded = meshes.load_file(tmp_path / name)
    np.testing.assert_allclose(np.linalg.norm(loaded.normals, axis=1), 1.0, atol=1e-6)
    # by symmetry any smooth normal of the octahedron's vertex is the vertex itself
    np.testing.assert_allclose(loaded.normals, loaded.positions, atol=1e-6)
    mean_normal = loaded.normals.astype(np.float64)[loaded.faces].mean(axis=1)
    assert (np.einsum("ij,ij->i", meshes.face_normals(loaded), mean_normal) > 0).all()
    np.testing.assert_allclose(canonical_triangles(loaded), canonical_triangles(OCTAHEDRON), atol=1e-6)


def test_load_missing_file_raises_value_error(mitsuba, tmp_path):
    with pytest.raises(ValueError, match="not found") as info:
        meshes.load_file(tmp_path / "nothing.ply")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("name, text", [("bad.ply", "garbage\n"), ("bad.obj", "f 1 2 3\n")])
def test_load_unreadable_file_raises_one_line_value_error(mitsuba, tmp_path, name, text):
    (tmp_path / name).write_text(text)
    with pytest.raises(ValueError, match=name) as info:
        meshes.load_file(tmp_path / name)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message and ".cpp:" not in message


def test_load_unsupported_extension(tmp_path):
    (tmp_path / "m.stl").write_text("solid x\n")
    with pytest.raises(ValueError, match=r"\.ply or \.obj"):
        meshes.load_file(tmp_path / "m.stl")
