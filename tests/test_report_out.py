"""``lightcheck report --out``: never deletes what is not an earlier report (issue: data loss).

The refusal happens before anything renders, so these tests are cheap. The
folder that a real report leaves is accepted again (see test_report.py for a
full build into an earlier report's folder).
"""

from __future__ import annotations

import json

import pytest

from lightcheck.cli import main
from lightcheck.report import atomic

SCENE = """
title = "out sphere"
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
material = "m"
[[lights]]
type = "directional"
direction = [0.0, 0.0, -1.0]
color = [1.0, 1.0, 1.0]
"""


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    return path


def _tree(root):
    return sorted((str(p.relative_to(root)), p.read_bytes() if p.is_file() else None)
                  for p in root.rglob("*"))


def test_folder_with_other_files_is_refused_and_kept(tmp_path, scene, capsys):
    out = tmp_path / "thesis"
    (out / "sub").mkdir(parents=True)
    (out / "notes.txt").write_text("my notes")
    (out / "sub" / "thesis.tex").write_text("\\documentclass{article}")
    before = _tree(out)
    assert main(["report", str(scene), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "refusing to replace" in err[0] and str(out) in err[0]
    assert _tree(out) == before


def test_out_dot_in_a_project_is_refused(tmp_path, scene, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["report", "s.toml", "--out", ".", "--quiet"]) == 2
    assert scene.read_text() == SCENE
    assert "refusing to replace" in capsys.readouterr().err


def test_out_naming_a_file_is_refused_and_the_file_kept(tmp_path, scene, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("keep me")
    assert main(["report", str(scene), "--out", str(notes), "--quiet"]) == 2
    assert notes.is_file() and notes.read_text() == "keep me"
    assert "is not a folder" in capsys.readouterr().err


def test_out_under_a_regular_file_is_refused(tmp_path, scene, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("keep me")
    assert main(["report", str(scene), "--out", str(notes / "rep"), "--quiet"]) == 2
    assert notes.read_text() == "keep me"
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_a_report_folder_that_lost_its_marker_is_refused(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "index.html").write_text("<html></html>")
    (out / "report.json").write_text(json.dumps({"format": "something-else/1"}))
    with pytest.raises(atomic.NotAReport):
        atomic.check_replaceable(out)


@pytest.mark.parametrize("content", ["[]", "5", "{", "\xff\xfe"])
def test_a_damaged_marker_is_not_a_report(tmp_path, content):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.json").write_text(content, encoding="latin-1")
    with pytest.raises(atomic.NotAReport):
        atomic.check_replaceable(out)


def test_new_empty_and_earlier_report_folders_are_accepted(tmp_path):
    atomic.check_replaceable(tmp_path / "new" / "deeper")
    (tmp_path / "empty").mkdir()
    atomic.check_replaceable(tmp_path / "empty")
    old = tmp_path / "old"
    old.mkdir()
    (old / "index.html").write_text("<html></html>")
    (old / "report.json").write_text(json.dumps({"format": "lightcheck-report/1"}))
    atomic.check_replaceable(old)
