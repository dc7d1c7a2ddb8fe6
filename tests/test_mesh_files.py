"""Issue 25, items 1 and 9: malformed mesh files end in one line and exit 2 before Mitsuba sees them.

Before, a PLY face naming vertex 999999 of 3 passed ``check`` and died with
SIGSEGV (rc 139) inside ``mi.load_dict``; a 227-byte PLY claiming 2e9
vertices reached Mitsuba's allocator; three objects sharing one large mesh
were not counted against the per-scene triangle limit.
"""

from __future__ import annotations

import re
import struct
import subprocess
import sys

import pytest

from lightcheck import scenes
from lightcheck.scenes import limits, meshcheck
from test_absurd_inputs import BASE, refused, scene_file

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

HEADER = (
    "ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
    "property float z\nelement face {nf}\nproperty list uchar {it} vertex_indices\nend_header\n"
)
TRI = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]


def ascii_ply(faces, vertices=TRI, nv=None, nf=None, it="int"):
    head = HEADER.format(
        fmt="ascii", nv=len(vertices) if nv is None else nv, nf=len(faces) if nf is None else nf, it=it
    )
    body = "".join(" ".join(map(str, v)) + "\n" for v in vertices)
    body += "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in faces)
    return (head + body).encode()


def binary_ply(faces, vertices=TRI, it="int", code="i"):
    head = HEADER.format(fmt="binary_little_endian", nv=len(vertices), nf=len(faces), it=it).encode()
    body = b"".join(struct.pack("<3f", *v) for v in vertices)
    body += b"".join(struct.pack(f"<B{len(f)}{code}", len(f), *f) for f in faces)
    return head + body


def mesh_scene(tmp_path, name, data, objects=1):
    (tmp_path / name).write_bytes(data)
    obj = f'[[objects]]\nshape = "mesh"\nfile = "{name}"\nmaterial = "red"\n'
    text = BASE.replace('[[objects]]\nshape = "sphere"\ndetail = 8\nmaterial = "red"\n', obj * objects)
    return text


BAD = [
    ("ascii index 999999", "m.ply", ascii_ply([(0, 1, 999999)]), "vertex index 999999"),
    ("binary index 999999", "m.ply", binary_ply([(0, 1, 999999)]), "vertex index 999999"),
    ("binary negative", "m.ply", binary_ply([(0, 1, -1)]), "vertex index -1"),
    ("binary uint huge", "m.ply", binary_ply([(0, 1, 4294967295)], it="uint", code="I"), "4294967295"),
    ("float indices", "m.ply", binary_ply([(0.0, 1.0, 2.0)], it="float", code="f"), "not integers"),
    ("two per face", "m.ply", binary_ply([(0, 1)]), "at least 3"),
    ("mixed lengths", "m.ply", binary_ply([(0, 1, 2), (0, 1, 2, 7)]), "vertex index 7"),
    ("truncated", "m.ply", binary_ply([(0, 1, 2)])[:-3], "ends"),
    ("ascii non-integer", "m.ply", ascii_ply([("0", "1", "x")]), "cannot read"),
    ("2e9 vertices in 227 bytes", "m.ply", ascii_ply([(0, 1, 2)], nv=2_000_000_000), "2000000000"),
    ("count of 40 digits", "m.ply", ascii_ply([(0, 1, 2)], nf=10**40), "whole number"),
    ("not a ply", "m.ply", b"plywood\n", "not a PLY"),
    ("obj index 999999", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 999999\n", "v 999999"),
    ("obj index 0", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "v 0"),
    ("obj negative", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", "v -4"),
    ("obj 20 digits", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n", "not an integer"),
    (
        "obj 4301 digits",
        "m.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 " + b"9" * 4301 + b"\n",
        "not an integer",
    ),
    ("obj 1.5", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1.5 2 3\n", "not an integer"),
    ("obj two", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "at least 3"),
    ("obj nan", "m.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "finite"),
    ("obj normal 99", "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//99 2//99 3//99\n", "vn 99"),
]


@pytest.mark.parametrize("case, name, data, reason", BAD, ids=[b[0] for b in BAD])
def test_a_malformed_mesh_file_is_one_line_at_check(tmp_path, capsys, case, name, data, reason):
    line = refused(tmp_path, capsys, mesh_scene(tmp_path, name, data), "objects[0].file", name, reason)
    assert re.match(r".*s\.toml:\d+:\d+: objects\[0\]\.file: ", line), line
    # --allow-large lifts size limits, not the file's consistency
    refused(
        tmp_path,
        capsys,
        mesh_scene(tmp_path, name, data),
        "objects[0].file",
        reason,
        extra=("--allow-large",),
    )


@pytest.mark.parametrize("data", [ascii_ply([(0, 1, 2)]), binary_ply([(0, 1, 2), (0, 2, 1, 1)])])
def test_a_good_ply_is_counted(data, tmp_path):
    (tmp_path / "m.ply").write_bytes(data)
    info = meshcheck.inspect(tmp_path / "m.ply")
    assert info.vertices == 3 and info.triangles == (1 if len(data) < 200 else 3)


def test_a_ply_index_out_of_range_never_reaches_mitsuba(tmp_path):
    """The crash of the issue: ``render`` ended in SIGSEGV (rc 139); now exit 2 and one line."""
    path = scene_file(tmp_path, mesh_scene(tmp_path, "m.ply", binary_ply([(0, 1, 999999)])))
    proc = subprocess.run(
        [sys.executable, "-m", "lightcheck", "render", str(path), "--out", str(tmp_path / "o.exr")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and "vertex index 999999" in proc.stderr
    assert not (tmp_path / "o.exr").exists()


def test_a_ply_header_over_the_triangle_limit_is_refused_before_reading(tmp_path, capsys):
    data = ascii_ply([(0, 1, 2)], nf=5_000_000)  # the faces are not there: only the header is read
    refused(
        tmp_path,
        capsys,
        mesh_scene(tmp_path, "m.ply", data),
        "objects[0].file",
        "5000000 faces",
        "4000000",
        "--allow-large",
    )


def test_the_triangle_limit_counts_a_shared_mesh_file_once_per_object(tmp_path, capsys, monkeypatch):
    """Three objects using one mesh of 40 triangles make 120: over a limit of 100, two are not."""
    monkeypatch.setattr(limits, "DEFAULT", limits.Limits(triangles=100))
    grid = [(x, y, 0) for y in range(3) for x in range(6)]
    faces = [(y * 6 + x, y * 6 + x + 1, (y + 1) * 6 + x) for y in range(2) for x in range(5)] * 4
    data = binary_ply(faces, vertices=grid)
    assert len(faces) == 40
    refused(tmp_path, capsys, mesh_scene(tmp_path, "m.ply", data, objects=3), "objects", "120")
    path = scene_file(tmp_path, mesh_scene(tmp_path, "m.ply", data, objects=2))
    assert scenes.load(path).objects[1].file.endswith("m.ply")
    # a mesh of 120 alone is refused naming its object
    refused(
        tmp_path,
        capsys,
        mesh_scene(tmp_path, "m.ply", binary_ply(faces * 3, vertices=grid)),
        "objects[0].file",
        "120",
    )
