"""The reference cache survives every kind of damage: the entry is rendered again, never a traceback.

Each file of an entry (``KEY.exr``, ``KEY.json``) is damaged in each way of
issue 9: JSON holding ``[]`` or ``5``, a folder in the file's place, JSON with
the right hash but keys missing, a link to ``/dev/zero`` (read at most the
recorded size, so this must return at once), garbage and truncation. A cache
folder that cannot be written (read-only, or a file in its place) is one
warning line and the render goes on.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from lightcheck import reference, scenes
from lightcheck.reference import cache
from lightcheck.scenes import diskcache

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

SCENE = """
title = "cache damage"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [16, 12]
spp = 1
[materials.red]
kd = [0.6, 0.1, 0.1]
[[objects]]
shape = "sphere"
detail = 8
material = "red"
[[lights]]
type = "point"
position = [2.0, 2.0, 3.0]
"""


@pytest.fixture
def entry(tmp_path, monkeypatch):
    """A scene whose reference is in a fresh cache: (scene, image, exr path, json path)."""
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path))
    scene = scenes.loads(SCENE, "damage.toml")
    image, meta = reference.render_cached(scene)
    assert not meta["cached"] and reference.render_cached(scene)[1]["cached"]
    directory = tmp_path / "reference"
    return scene, image, directory / f"{meta['key']}.exr", directory / f"{meta['key']}.json"


def _missing_keys(path):
    meta = json.loads(path.read_text())
    del meta["integrator"], meta["spp"]  # the hash still matches the EXR
    path.write_text(json.dumps(meta))


def _wrong_types(path):
    meta = json.loads(path.read_text())
    meta["shape"], meta["bytes"] = "16x12", "many"
    path.write_text(json.dumps(meta))


def _replace(content):
    def damage(path):
        path.unlink()
        path.write_bytes(content)

    return damage


def _folder(path):
    path.unlink()
    (path / "inside").mkdir(parents=True)


def _dev_zero(path):
    path.unlink()
    path.symlink_to("/dev/zero")


def _truncate(path):
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _dangling(path):
    path.unlink()
    path.symlink_to(path.parent / "nowhere")


DAMAGE = {
    "json-array": _replace(b"[]"),
    "json-number": _replace(b"5"),
    "json-garbage": _replace(b"{not json"),
    "not-utf8": _replace(b"\xff\xfe\x00"),
    "empty": _replace(b""),
    "folder": _folder,
    "dev-zero": _dev_zero,
    "truncated": _truncate,
    "dangling-link": _dangling,
}
JSON_ONLY = {"missing-keys": _missing_keys, "wrong-types": _wrong_types}


CASES = [(which, how) for which in ("exr", "json") for how in DAMAGE] + [("json", how) for how in JSON_ONLY]


@pytest.mark.parametrize("which, how", CASES)
def test_a_damaged_entry_is_rendered_again(entry, which, how, capsys):
    scene, image, exr, meta_path = entry
    damage = {**DAMAGE, **JSON_ONLY}[how]
    damage(exr if which == "exr" else meta_path)
    start = time.perf_counter()
    again, meta = reference.render_cached(scene)
    assert time.perf_counter() - start < 30  # /dev/zero is never read to the end
    assert not meta["cached"]
    np.testing.assert_array_equal(again, image)
    # the entry is whole again (a folder in a file's place is replaced too)
    assert exr.is_file() and not exr.is_symlink() and meta_path.is_file()
    assert reference.render_cached(scene)[1]["cached"]
    assert "Traceback" not in capsys.readouterr().err


def test_never_more_than_the_recorded_size_is_read(entry, monkeypatch):
    scene, image, exr, meta_path = entry
    meta = json.loads(meta_path.read_text())
    exr.write_bytes(exr.read_bytes() + b"\0" * 4096)  # longer than recorded
    assert cache.load(meta["key"]) is None
    reads = []
    real = diskcache.read_regular
    monkeypatch.setattr(diskcache, "read_regular", lambda p, limit: reads.append(limit) or real(p, limit))
    _dev_zero(exr)
    assert cache.load(meta["key"]) is None
    assert reads == [cache.MAX_META_BYTES, meta["bytes"]]


def _unwritable(tmp_path, monkeypatch, how):
    if how == "file":
        (tmp_path / "reference").write_text("I am a file where the cache folder should be")
        return
    folder = tmp_path / "reference"
    folder.mkdir()
    folder.chmod(0o555)
    if os.geteuid() == 0:  # root writes into a 0555 folder anyway: refuse as the kernel would
        import errno

        from lightcheck.scenes import tempfiles

        def refuse(directory, suffix=""):
            raise PermissionError(errno.EACCES, "Permission denied", str(directory))

        monkeypatch.setattr(tempfiles, "new_file", refuse)


@pytest.mark.parametrize("how", ["read-only", "file"])
def test_an_unwritable_cache_is_a_warning_and_the_render_goes_on(tmp_path, monkeypatch, capsys, how):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path))
    monkeypatch.setattr(diskcache, "_warned", set())
    _unwritable(tmp_path, monkeypatch, how)
    scene = scenes.loads(SCENE, "damage.toml")
    try:
        image, meta = reference.render_cached(scene)
        again, meta2 = reference.render_cached(scene)
    finally:
        if (tmp_path / "reference").is_dir():
            (tmp_path / "reference").chmod(0o755)
    assert not meta["cached"] and not meta2["cached"] and np.isfinite(image).all()
    np.testing.assert_array_equal(image, again)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lightcheck: warning: cannot write the reference cache")


def test_the_cli_goes_on_with_an_unwritable_cache(tmp_path, monkeypatch, capsys):
    from lightcheck.cli import main

    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path))
    monkeypatch.setattr(diskcache, "_warned", set())
    (tmp_path / "reference").write_text("not a folder")
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    assert main(["compare", str(scene), "--json"]) in (0, 1)
    captured = capsys.readouterr()
    assert json.loads(captured.out)["reference"]["cached"] is False
    assert captured.err.count("warning: cannot write the reference cache") == 1


_UNDER_LIMIT = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (int(sys.argv[1]), int(sys.argv[1])))
from lightcheck.cli import main
sys.exit(main(["compare", sys.argv[2], "--json"]))
"""


@pytest.mark.skipif(not hasattr(os, "fork") or sys.platform != "linux", reason="RLIMIT_AS is Linux's")
@pytest.mark.slow
def test_a_cold_compare_works_under_a_4_gb_address_space(tmp_path):
    """Writing a reference to the cache reads it back by its size: no 16 GiB read buffer."""
    scene = tmp_path / "small.toml"
    scene.write_text(SCENE)
    limit = 4 << 30
    env = dict(os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache"))
    run = subprocess.run(
        [sys.executable, "-c", _UNDER_LIMIT, str(limit), str(scene)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert run.returncode in (0, 1), run.stderr[-2000:]
    assert json.loads(run.stdout)["reference"]["cached"] is False
    assert list((tmp_path / "cache" / "reference").glob("*.exr"))  # the entry was written
    assert "cannot write the reference cache" not in run.stderr
