"""The one helper every on-disk cache reads and writes through (lightcheck.scenes.diskcache)."""

from __future__ import annotations

import os
import types

import pytest

from lightcheck.scenes import diskcache


def test_load_json_is_a_miss_for_anything_damaged(tmp_path):
    path = tmp_path / "entry.json"
    assert diskcache.store_json(path, {"points": [1, 2]}, "the test cache")
    assert diskcache.load_json(path) == {"points": [1, 2]}
    assert diskcache.load_json(path, lambda v: v["points"][1]) == 2
    assert diskcache.load_json(path, lambda v: v["missing"]) is None  # not this cache's shape
    assert diskcache.load_json(path, limit=4) is None  # longer than its limit
    path.write_bytes(b'{"points": [1,')  # truncated
    assert diskcache.load_json(path) is None
    path.unlink()
    path.mkdir()  # a folder in its place
    assert diskcache.load_json(path) is None
    assert diskcache.store_json(path, [1], "the test cache") and diskcache.load_json(path) == [1]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".lightcheck-tmp-")]


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_read_regular_never_reads_a_device_and_allocates_only_the_file(tmp_path, monkeypatch):
    link = tmp_path / "zero"
    link.symlink_to("/dev/zero")
    assert diskcache.read_regular(link, 1 << 40) is None
    small = tmp_path / "small"
    small.write_bytes(b"abc")
    sizes: list[int] = []
    real = os.fdopen
    monkeypatch.setattr(diskcache.os, "fdopen", lambda fd, mode: _Spy(real(fd, mode), sizes))
    assert diskcache.read_regular(small, 1 << 34) == b"abc"
    assert sizes == [4]  # the file's size and one byte, not the 16 GiB limit


class _Spy:
    def __init__(self, fh, sizes):
        self.fh, self.sizes = fh, sizes

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()

    def read(self, n):
        self.sizes.append(n)
        return self.fh.read(n)


def test_an_unwritable_cache_is_one_warning(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(diskcache, "_warned", set())
    (tmp_path / "sweeps").write_text("a file where the folder should be")
    for _ in range(3):
        assert not diskcache.store_json(tmp_path / "sweeps" / "k.json", {}, "the sweep cache")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lightcheck: warning: cannot write the sweep cache")


def test_the_code_fingerprint_changes_with_any_file_of_a_package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("x = 1\n")
    module = types.ModuleType("pkg")
    module.__file__ = str(pkg / "__init__.py")
    before = diskcache.code_fingerprint([module])
    assert diskcache.code_fingerprint([module]) == before  # deterministic
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    diskcache._fingerprint.cache_clear()
    after = diskcache.code_fingerprint([module])
    assert after != before
    extra = tmp_path / "shader.vert"
    extra.write_text("void main() {}")
    assert diskcache.code_fingerprint([module], extra=[("pkg/shader.vert", extra)]) != after


def test_file_sha256_is_the_bytes_hash(tmp_path):
    import hashlib

    path = tmp_path / "big.bin"
    data = os.urandom(3 << 20)
    path.write_bytes(data)
    assert diskcache.file_sha256(path) == hashlib.sha256(data).hexdigest()
