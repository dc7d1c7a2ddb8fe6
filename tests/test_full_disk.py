"""Issue 25, item 5: a full disk is one line naming the path, exit 2, and no partial set of outputs.

Before, ``render --out big.exr``, ``compare --out`` and ``ablate --out`` on a
full disk ended in a ``RuntimeError: [FileStream] ... No space left on
device`` traceback (rc 1); ``compare`` left ``local.exr`` and ``ablate``
``00-physical.*`` behind. Runs on a small tmpfs; where mounting is not allowed
(not root, a container without CAP_SYS_ADMIN) the tests skip and say so.
"""

from __future__ import annotations

import os
import subprocess

import pytest

from lightcheck.cli import main
from lightcheck.store.storage import TMP_PREFIX

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

SCENE = """
title = "disk"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [{w}, {h}]
spp = 1
[materials.m]
kd = [0.5, 0.5, 0.5]
[[objects]]
shape = "sphere"
detail = 8
material = "m"
[[lights]]
type = "directional"
direction = [0.0, 0.0, -1.0]
"""


@pytest.fixture
def small_disk(tmp_path):
    """A 256 KB tmpfs, unmounted after the test."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    proc = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)], capture_output=True, text=True
    )
    if proc.returncode != 0:
        pytest.skip(
            f"cannot mount a tmpfs here ({proc.stderr.strip() or proc.returncode}); "
            "a loop mount needs the same privilege"
        )
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def fill(disk, leave: int) -> None:
    """Fill ``disk`` up to ``leave`` free bytes."""
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    with open(disk / "filler", "wb") as fh:
        fh.write(b"\0" * max(free - leave, 0))


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def scene(tmp_path, w=32, h=24):
    path = tmp_path / "s.toml"
    path.write_text(SCENE.format(w=w, h=h))
    return path


def test_render_to_a_full_disk_is_one_line_naming_the_file(tmp_path, small_disk, capsys, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    fill(small_disk, 8192)
    out = small_disk / "big.exr"
    assert main(["render", str(scene(tmp_path, 256, 192)), "--out", str(out)]) == 2
    line = one_line(capsys)
    assert str(out) in line and "No space left on device" in line and TMP_PREFIX not in line
    assert sorted(os.listdir(small_disk)) == ["filler"]


@pytest.mark.parametrize("command", ["compare", "ablate"])
def test_compare_and_ablate_to_a_full_disk_leave_no_partial_set(
    tmp_path, small_disk, capsys, monkeypatch, command
):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    path = scene(tmp_path)
    assert main(
        [command, str(path), "--spp", "4", "--json"] + (["--repeats", "1"] if command == "ablate" else [])
    ) in (0, 1)  # warms the cache
    capsys.readouterr()
    fill(small_disk, 12 * 1024)  # room for the first file or two, not for the set
    out = small_disk / "out"
    args = [command, str(path), "--spp", "4", "--out", str(out), "--json"]
    assert main(args + (["--repeats", "1"] if command == "ablate" else [])) == 2
    line = one_line(capsys)
    assert str(out) in line and "No space left on device" in line and TMP_PREFIX not in line
    assert sorted(os.listdir(small_disk)) == ["filler"]  # no out/, no half of it, no temp folder
    # into an existing folder: its own files stay, none of the set appears
    os.remove(small_disk / "filler")
    out.mkdir()
    (out / "mine.txt").write_text("mine")
    fill(small_disk, 12 * 1024)
    assert main(args + (["--repeats", "1"] if command == "ablate" else [])) == 2
    one_line(capsys)
    assert os.listdir(out) == ["mine.txt"]


def test_report_to_a_full_disk_names_the_file_under_out(tmp_path, small_disk, capsys, monkeypatch):
    """Before: ``lightcheck: No space left on device`` (or the temp folder's path)."""
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    path = scene(tmp_path, 16, 12)
    fill(small_disk, 24 * 1024)
    out = small_disk / "rep"
    rc = main(["report", str(path), "--out", str(out), "--quiet", "--resolution", "16x12", "--repeats", "1"])
    assert rc == 2
    line = one_line(capsys)
    assert f"{out}/" in line and "No space left on device" in line and TMP_PREFIX not in line, line
    assert sorted(os.listdir(small_disk)) == ["filler"]
