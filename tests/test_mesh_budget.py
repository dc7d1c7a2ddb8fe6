"""A large mesh file or asset is checked in a child process with a time and memory budget.

``scenes.meshcheck`` reads files above ``CHILD_BYTES`` (4 MB) in a child (``scenes.budget``):
a hostile file over the budget is one line and exit 2, and a Ctrl-C or SIGTERM during its
check still means "interrupted" at once, the child gone with lightcheck.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lightcheck.scenes import budget, importers, meshcheck
from test_kill import EXE  # the console script, as the kill tests start it

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

SCENE = """
title = "hostile mesh"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [32, 24]
spp = 1
[materials.red]
kd = [0.6, 0.1, 0.1]
[[objects]]
shape = "mesh"
file = "h.ply"
material = "red"
[[lights]]
type = "point"
position = [2.0, 2.0, 3.0]
"""


def _hostile(path: Path, faces: int = 1500) -> Path:
    """An ASCII PLY of 3 vertices whose faces name 2000 of them each: slow to check (4 MB per
    1000 faces), and above CHILD_BYTES."""
    head = (
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        f"property float z\nelement face {faces}\nproperty list int int vertex_indices\nend_header\n"
    )
    line = "2000 " + " ".join(["0 1 2"] * 666 + ["0 1"]) + "\n"
    path.write_text(head + "0 0 0\n1 0 0\n0 1 0\n" + line * faces)
    assert path.stat().st_size > meshcheck.CHILD_BYTES
    return path


def _binary(path: Path, vertices: int, faces: int) -> Path:
    rng = np.random.default_rng(1)
    head = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {faces}\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode()
    rec = np.zeros(faces, dtype=[("n", "u1"), ("i", "<i4", (3,))])
    rec["n"] = 3
    rec["i"] = rng.integers(0, vertices, (faces, 3))
    path.write_bytes(head + rng.random((vertices, 3)).astype("<f4").tobytes() + rec.tobytes())
    return path


def _env(tmp_path, **extra):
    return dict(os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache"), **extra)


def test_a_large_mesh_is_checked_in_a_child_with_the_same_answer(tmp_path, monkeypatch):
    path = _binary(tmp_path / "big.ply", 100_000, 400_000)  # 7.6 MB
    assert path.stat().st_size > meshcheck.CHILD_BYTES
    calls = []
    real = budget.call
    monkeypatch.setattr(budget, "call", lambda *a, **k: calls.append(a[1]) or real(*a, **k))
    meshcheck._memo.clear()
    assert meshcheck.inspect(path) == meshcheck._inspect_here(path, None)
    assert calls == ["_inspect_plain"]
    # its errors come back as the same one line
    data = bytearray(path.read_bytes())
    data[-4:] = (999_999).to_bytes(4, "little")
    bad = tmp_path / "bad.ply"
    bad.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="face 399999: vertex index 999999 is outside 0..99999"):
        meshcheck.inspect(bad)
    with pytest.raises(meshcheck.TooLarge):
        meshcheck.inspect(bad, max_faces=1000)
    small = _binary(tmp_path / "small.ply", 100, 200)  # under CHILD_BYTES: here, no child
    meshcheck.inspect(small)
    assert calls == ["_inspect_plain", "_inspect_plain", "_inspect_plain"]


@pytest.mark.slow
def test_a_mesh_over_its_memory_budget_is_one_error(tmp_path, monkeypatch):
    """600 k one-triangle faces in 4.8 MB: about 110 MB of Python objects to check, over a budget
    of 200 MB of address space (Python and NumPy take about 140 MB of it)."""
    path = tmp_path / "many.ply"
    faces = 600_000
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        f"property float z\nelement face {faces}\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n" + "3 0 1 2\n" * faces
    )
    monkeypatch.setattr(meshcheck, "BUDGET_S", 600.0)  # a loaded machine is slow: memory is tested here
    meshcheck._memo.clear()
    assert meshcheck.inspect(path).triangles == faces  # with the default memory budget
    meshcheck._memo.clear()
    monkeypatch.setattr(meshcheck, "BUDGET_MEMORY", 200 * 2**20 - 8 * path.stat().st_size)
    with pytest.raises(budget.BudgetError, match="checking it needed more than 0.195 GB of memory"):
        meshcheck.inspect(path)


def test_a_hostile_mesh_over_its_time_budget_is_one_line(tmp_path):
    _hostile(tmp_path / "h.ply")
    (tmp_path / "s.toml").write_text(SCENE)
    run = subprocess.run(
        [*EXE, "check", "s.toml", "--allow-large"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=_env(tmp_path, LIGHTCHECK_MESH_BUDGET_S="0.2"),
        timeout=120,
    )
    assert run.returncode == 2, run.stderr
    assert run.stderr.strip().splitlines() == [
        "s.toml:13:1: objects[0].file: cannot read mesh h.ply: checking it took more than 0.2 s "
        "(stopped; docs/limits.md)"
    ]


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _gone(pid: int, timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        if state == "Z":
            return True
        time.sleep(0.01)
    return False


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc for the child")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_a_signal_during_a_hostile_mesh_check_is_interrupted(tmp_path, sig):
    _hostile(tmp_path / "h.ply", faces=6000)  # 24 MB, seconds to check
    (tmp_path / "s.toml").write_text(SCENE)
    proc = subprocess.Popen(
        [*EXE, "check", "s.toml", "--allow-large"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env=_env(tmp_path),
    )
    end = time.monotonic() + 60
    while not _children(proc.pid) and proc.poll() is None and time.monotonic() < end:
        time.sleep(0.005)
    children = _children(proc.pid)
    assert children, f"the mesh was not checked in a child (rc {proc.poll()})"
    time.sleep(0.2)  # into the check
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig], err
    assert err.strip().splitlines()[-1].startswith("lightcheck: interrupted"), err
    assert all(_gone(c) for c in children), "the child outlived lightcheck"


def test_a_large_asset_is_read_in_a_child(tmp_path, monkeypatch):
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=6)  # 82 k triangles
    path = tmp_path / "ball.obj"
    path.write_text(trimesh.exchange.obj.export_obj(mesh, include_normals=True))
    assert path.stat().st_size > importers.CHILD_BYTES
    calls = []
    real = budget.call
    monkeypatch.setattr(budget, "call", lambda *a, **k: calls.append(a[1]) or real(*a, **k))
    imp = importers.import_asset(path)
    assert calls == ["_import_here"]
    here = importers._import_here(path, False)
    assert imp.data == here.data and imp.meshes.keys() == here.meshes.keys()
    for name, (p, n, f) in imp.meshes.items():
        np.testing.assert_array_equal(f, here.meshes[name][2])
        np.testing.assert_array_equal(p, here.meshes[name][0])
    monkeypatch.setattr(importers, "BUDGET_MEMORY", 200 * 2**20 - 16 * path.stat().st_size)
    with pytest.raises(importers.SceneError, match="^ball.obj: .*(memory|MemoryError)"):
        importers.import_asset(path)
