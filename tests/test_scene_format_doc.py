"""A scene written from docs/scene-format.md gets the current format (issue 19, item 2).

The page's example has no ``format`` key, like a file a new user writes from it. It must load
as format 2 (no mistakes) and score exactly as the same text with ``format = 2``; the same text
with ``format = 1`` gets format 1's bundled mistakes, scores worse, and says so in one
stderr line.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lightcheck import api, scenes
from lightcheck.localmodel import PRESETS
from lightcheck.localmodel.config import resolve

DOC = Path(__file__).resolve().parent.parent / "docs" / "scene-format.md"


def doc_example() -> str:
    blocks = re.findall(r"```toml\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    assert blocks, "docs/scene-format.md has no TOML example"
    return blocks[0]


def test_the_docs_example_is_format_2_without_saying_so(capsys):
    text = doc_example()
    assert not re.search(r"^format\s*=", text, re.M)
    scene = scenes.loads(text, name="example.toml")
    assert scene.written_format == 2 and scene.version_label == "format 2, classic preset"
    assert resolve(scene.local) == PRESETS["classic"].__class__(
        **{**PRESETS["classic"].__dict__, "shading": "phong"}
    )
    assert capsys.readouterr().err == ""


@pytest.fixture
def small(tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))

    def write(name, text):
        path = tmp_path / name
        path.write_text(
            text.replace("resolution = [320, 240]", "resolution = [64, 48]").replace("spp = 16", "spp = 4")
        )
        return path

    return write


def test_the_docs_example_scores_like_format_2(small, capsys):
    text = doc_example()
    plain = api.compare(small("plain.toml", text), repeats=1)
    v2 = api.compare(small("v2.toml", "format = 2\n" + text), repeats=1)
    v1_path = small("v1.toml", "format = 1\n" + text)
    v1 = api.compare(v1_path, repeats=1)
    err = capsys.readouterr().err
    assert plain.metrics.as_dict() == v2.metrics.as_dict()
    assert plain.passed, plain.lines()  # its [expect] holds without the mistakes
    ssim_plain, ssim_v1 = (next(t.value for t in c.thresholds if t.metric == "ssim") for c in (plain, v1))
    print(f"SSIM without format {ssim_plain:.4f}, format = 1 {ssim_v1:.4f}")
    assert ssim_plain > ssim_v1 + 0.05
    assert not v1.passed
    notices = [line for line in err.splitlines() if "format = 1" in line]
    # one line, naming the file as it was given (its path)
    assert len(notices) == 1 and notices[0].startswith(f"{v1_path}: format = 1: read with format 1's")
    assert plain.as_dict()["scene_format"] == 2 and v1.as_dict()["scene_format"] == 1
    assert v1.message().startswith("lightcheck ") and "(format 1, classic preset)" in v1.message()


def test_compare_names_the_format_and_preset_first(small, capsys):
    from lightcheck.cli import main

    text = doc_example()
    path = small("cli.toml", text)
    old = small("old.toml", "format = 1\n" + text)
    assert main(["compare", str(path)]) == 0
    out = capsys.readouterr()
    assert out.out.splitlines()[0] == (
        "scene      An ellipsoid under a directional light (format 2, classic preset)"
    )
    assert "format = 1" not in out.err
    assert main(["compare", str(old), "--preset", "physical"]) == 0  # --preset: format 2's
    assert "(format 2, physical preset)" in capsys.readouterr().out.splitlines()[0]
    assert main(["compare", str(old)]) == 1
    out = capsys.readouterr()
    assert out.out.splitlines()[0].endswith("(format 1, classic preset)")
