"""lightcheck.storage: atomic writes honour the umask, leave no half file, and clean up after kills."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from lightcheck.store import storage

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


def test_files_and_folders_get_the_umask_modes(tmp_path, umask_027):
    path = storage.write_text(tmp_path / "a" / "x.json", "{}")
    assert oct(path.stat().st_mode & 0o777) == oct(0o666 & ~0o027)
    image = storage.write_exr(tmp_path / "img.exr", np.ones((4, 5, 3), np.float32))
    assert oct(image.stat().st_mode & 0o777) == oct(0o640)
    with storage.atomic_folder(tmp_path / "report") as tmp:
        assert tmp.name.startswith(storage.TMP_PREFIX)
        (tmp / "f").write_text("x")
    assert oct((tmp_path / "report").stat().st_mode & 0o777) == oct(0o777 & ~0o027)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_failed_write_keeps_the_old_file_and_no_temp(tmp_path):
    path = storage.write_text(tmp_path / "x.txt", "old")
    with pytest.raises(RuntimeError):
        with storage.atomic_file(path) as tmp:
            assert tmp.name.startswith(storage.TMP_PREFIX) and tmp.suffix == ".txt"
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.txt"]


def test_images_round_trip(tmp_path):
    image = np.random.default_rng(0).random((6, 7, 3)).astype(np.float32)
    assert np.array_equal(storage.read_image(storage.write_exr(tmp_path / "a.exr", image)), image)
    half = storage.read_image(storage.write_exr(tmp_path / "h.exr", image, half=True))
    assert np.allclose(half, image, atol=1e-3) and not np.array_equal(half, image)
    with pytest.raises(ValueError, match="use a linear .exr"):
        storage.read_image(storage.write_text(tmp_path / "a.txt", "x"))


def test_clear_stale_temp_removes_only_what_killed_runs_left(tmp_path):
    """A temp name records its host and process: a dead writer's leftovers go, a live one's stay."""
    from lightcheck.scenes import tempfiles

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    prefix = f"{storage.TMP_PREFIX}{tempfiles._HOST}+"
    old_file = tmp_path / f"{prefix}{dead.pid}+a.exr"
    old_dir = tmp_path / f"{prefix}{dead.pid}+latest"
    live = tmp_path / f"{prefix}{os.getpid()}+b.json"
    mine = tmp_path / ".a-user-file"
    for p in (old_file, live, mine):
        p.write_text("x")
    old_dir.mkdir()
    (old_dir / "index.html").write_text("x")
    removed = storage.clear_stale_temp(tmp_path)
    assert sorted(p.name for p in removed) == sorted([old_file.name, old_dir.name])
    assert live.exists() and mine.exists() and not old_file.exists() and not old_dir.exists()
    assert storage.clear_stale_temp(tmp_path / "missing") == []


@pytest.mark.parametrize("pid", ["99999999999999999999", "0", "4194305", "9" * 200])
def test_a_stray_temp_name_with_an_impossible_pid_breaks_no_write(tmp_path, pid):
    """`.lightcheck-tmp-HOST+99999999999999999999+x.png` is not ours: writes go on, it stays (a new file)."""
    from lightcheck.scenes import tempfiles

    stray = tmp_path / f"{storage.TMP_PREFIX}{tempfiles._HOST}+{pid}+x.png"
    stray.write_text("x")
    assert storage.clear_stale_temp(tmp_path) == []
    storage.write_png(tmp_path / "a.png", np.zeros((2, 2, 3), np.float32))
    assert (tmp_path / "a.png").is_file() and stray.exists()
    old = time.time() - tempfiles.STALE_AFTER_S - 60
    os.utime(stray, (old, old))
    assert storage.clear_stale_temp(tmp_path) == [stray]
