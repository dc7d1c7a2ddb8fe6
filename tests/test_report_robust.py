"""Issue 25, items 7 and 8: ``report`` with an odd cache, and with hostile text in every text field.

Before, ``report`` with its cache path under a regular file stopped with exit 2
(``.../sweeps: Not a directory``) where ``compare`` warned and went on; a title
``Cost: $\\frac{1}{$`` passed ``check`` and then broke the report's charts
(matplotlib's mathtext).
"""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from lightcheck.cli import main
from lightcheck.scenes import diskcache

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

SCENE = """
title = "robust"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [16, 12]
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
ARGS = ["--quiet", "--resolution", "16x12", "--repeats", "1"]


def _report(tmp_path, text, capsys, cache_dir):
    scene = tmp_path / "s.toml"
    scene.write_text(text, encoding="utf-8")
    out = tmp_path / "rep"
    os.environ["LIGHTCHECK_CACHE"] = str(cache_dir)
    rc = main(["report", str(scene), "--out", str(out), *ARGS])
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err, out


@pytest.fixture
def read_only_cache(tmp_path):
    """A cache folder nobody can write in: a read-only tmpfs as root, a 0555 folder otherwise."""
    folder = tmp_path / "ro-cache"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    proc = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)], capture_output=True, text=True
    )
    if proc.returncode != 0:
        pytest.skip(
            f"root, and cannot mount a read-only tmpfs ({proc.stderr.strip()}): root writes into any folder"
        )
    yield folder
    subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["under a file", "read-only"])
def test_report_with_an_unwritable_cache_warns_and_goes_on(tmp_path, capsys, monkeypatch, how, request):
    monkeypatch.setenv("LIGHTCHECK_CACHE", "")
    monkeypatch.setattr(diskcache, "_warned", set())
    if how == "under a file":
        (tmp_path / "afile").write_text("a file")
        where = tmp_path / "afile" / "cache"
    else:
        where = request.getfixturevalue("read_only_cache")
    rc, err, out = _report(tmp_path, SCENE, capsys, where)
    assert rc == 0, err
    assert err and all(line.startswith("lightcheck: warning: cannot write the ") for line in err), err
    assert len(err) == len(set(err)) <= 3  # once per part of the cache: reference, sweeps, cards
    assert json.loads((out / "report.json").read_text())["scenes"][0]["title"] == "robust"


#: The fuzzer's hostile strings (tests/fuzz_helpers.py draws from the same kinds).
HOSTILE = [
    r"Cost: $\frac{1}{$",
    r"$x^2$ and \alpha {unclosed",
    "ctl \x01\x07\x1b[31m red \x7f",
    "rtl \u202eevil\u202c and \u200f",
    "big " + "{$\\" * 3400,  # ~10 KB
]


def _toml_str(text: str) -> str:
    return json.dumps(text, ensure_ascii=True)  # a JSON string with \\uXXXX escapes is a TOML basic string


@pytest.mark.slow
@pytest.mark.parametrize("field", ["title", "description", "material"])
def test_every_text_field_goes_through_the_whole_report(tmp_path, capsys, monkeypatch, field):
    """Each hostile string in one text field: check says OK, the report is written and holds it."""
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    text = "\n".join(HOSTILE)
    value = _toml_str(text)
    if field == "title":
        scene = SCENE.replace('title = "robust"', f"title = {value}")
    elif field == "description":
        scene = SCENE.replace('title = "robust"', f'title = "robust"\ndescription = {value}')
    else:
        scene = SCENE.replace("[materials.m]", f"[materials.{value}]").replace(
            'material = "m"', f"material = {value}"
        )
    path = tmp_path / "s.toml"
    path.write_text(scene, encoding="utf-8")
    assert main(["check", str(path)]) == 0, capsys.readouterr().err
    rc, err, out = _report(tmp_path, scene, capsys, tmp_path / "cache")
    assert rc == 0, err
    assert not [line for line in err if "warning: cannot write" not in line], err
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert (text in _strings(report)) == (field != "material")  # a material's name is not shown
    assert (out / "index.html").stat().st_size > 0


def _strings(value):
    """Every string inside a JSON value."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for v in value.values() for s in _strings(v)]
    if isinstance(value, list):
        return [s for v in value for s in _strings(v)]
    return []
