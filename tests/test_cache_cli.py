"""One user cache: the platform's user cache folder by default, ``$LIGHTCHECK_CACHE`` when set,
the same root for every cache, ``lightcheck cache info|clear``, and a suite that never writes
to the user's cache."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import platformdirs
import pytest

from lightcheck.cli import main
from lightcheck.reference import cache as reference_cache
from lightcheck.store import storage

ROOT = Path(__file__).resolve().parent.parent


def info(capsys) -> dict:
    assert main(["cache", "info", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.skipif(sys.platform != "linux", reason="XDG_CACHE_HOME is the Linux rule")
def test_the_default_is_the_users_cache_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("LIGHTCHECK_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.chdir(tmp_path / "..")  # the working directory no longer matters
    expected = tmp_path / "xdg" / "lightcheck"
    assert storage.cache_root() == expected
    assert reference_cache.cache_dir() == expected / "reference"  # one root for every cache
    data = info(capsys)
    assert data["root"] == str(expected) and data["chosen_by"] == "the platform's user cache"
    assert not data["exists"] and data["bytes"] == 0


def test_info_and_clear_touch_only_lightcheck_folders(tmp_path, monkeypatch, capsys):
    root = tmp_path / "cache"
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(root))
    assert reference_cache.cache_dir() == root / "reference"
    (root / "reference").mkdir(parents=True)
    (root / "reference" / "k.exr").write_bytes(b"x" * 1000)
    (root / "reference" / "k.json").write_bytes(b"{}")
    (root / "cards" / "a").mkdir(parents=True)
    (root / "cards" / "a" / "entry.json").write_bytes(b"y" * 500)
    (root / "notes.txt").write_text("the user's own file, in a mistaken LIGHTCHECK_CACHE")
    data = info(capsys)
    assert data["chosen_by"] == "$LIGHTCHECK_CACHE" and data["exists"]
    assert data["folders"]["reference"] == {**data["folders"]["reference"], "bytes": 1002, "files": 2}
    assert data["folders"]["cards"]["bytes"] == 500 and data["bytes"] == 1502
    assert data["files"] == 3  # notes.txt is not lightcheck's
    assert main(["cache", "info"]) == 0
    text = capsys.readouterr().out
    assert str(root) in text and "reference/" in text and "safe to delete" in text
    assert main(["cache", "clear"]) == 0
    assert capsys.readouterr().out.strip() == f"cleared {root} (1.5 kB, 3 files)"
    assert sorted(p.name for p in root.iterdir()) == ["notes.txt"]
    (root / "notes.txt").unlink()
    assert main(["cache", "clear"]) == 0 and not root.exists()  # an empty root goes too
    capsys.readouterr()


def test_the_suite_does_not_write_to_the_users_cache():
    user = Path(platformdirs.user_cache_dir("lightcheck", appauthor=False)).resolve()
    used = storage.cache_root().resolve()
    assert os.environ["LIGHTCHECK_CACHE"]
    assert used != user and user not in used.parents
    if "LIGHTCHECK_TEST_CACHE" not in os.environ:
        assert used == ROOT / ".cache" / "lightcheck"
