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

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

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
    return sorted(
        (str(p.relative_to(root)), p.read_bytes() if p.is_file() else None) for p in root.rglob("*")
    )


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


# -- issue 25, item 4: a report replaces only what an earlier report wrote ---------------


def _fake_report(folder, files):
    """Fill a report's temp folder with ``files`` (relative path -> text)."""
    for rel, text in files.items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder / rel).write_text(text)
    (folder / "report.json").write_text(json.dumps({"format": "lightcheck-report/1"}))


def _publish(out, files, during=None):
    with atomic.report_folder(out) as tmp:
        _fake_report(tmp, files)
        if during:
            during()


def test_a_report_records_a_manifest_and_replaces_only_its_files(tmp_path):
    out = tmp_path / "rep"
    _publish(out, {"index.html": "one", "scenes/a/x.png": "a", "scenes/b/y.png": "b"})
    manifest = json.loads((out / atomic.MANIFEST).read_text())
    assert sorted(manifest["files"]) == ["index.html", "report.json", "scenes/a/x.png", "scenes/b/y.png"]
    (out / "MY_NOTES.txt").write_text("mine")  # added to the earlier report
    (out / "scenes" / "a" / "notes.md").write_text("mine too")
    _publish(out, {"index.html": "two", "scenes/c/z.png": "c"})
    assert (out / "index.html").read_text() == "two" and (out / "scenes/c/z.png").is_file()
    assert not (out / "scenes" / "b").exists()  # the earlier report's, gone with its folder
    assert not (out / "scenes/a/x.png").exists()
    assert (out / "MY_NOTES.txt").read_text() == "mine"
    assert (out / "scenes/a/notes.md").read_text() == "mine too"
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]  # no temp folder left


def test_a_file_saved_into_the_folder_during_the_run_is_kept(tmp_path):
    out = tmp_path / "rep"
    _publish(out, {"index.html": "one"})
    saved = lambda: (out / "draft.txt").write_bytes(b"\x00saved while it ran")  # noqa: E731
    _publish(out, {"index.html": "two"}, during=saved)
    assert (out / "draft.txt").read_bytes() == b"\x00saved while it ran"
    # into a new folder that someone else fills while the report runs (8 processes, one --out)
    shared = tmp_path / "shared"

    def compare_outputs():
        return [
            (shared / n).parent.mkdir(parents=True, exist_ok=True)  # noqa: E731
            or (shared / n).write_text(n)
            for n in ("local.exr", "diff.png")
        ]

    _publish(shared, {"index.html": "r"}, during=compare_outputs)
    assert (shared / "local.exr").read_text() == "local.exr" and (shared / "index.html").read_text() == "r"


def test_a_foreign_file_in_the_way_is_refused_naming_it_and_nothing_changes(tmp_path):
    out = tmp_path / "rep"
    _publish(out, {"index.html": "one"})
    before = _tree(out)
    grab = lambda: (out / "scenes").mkdir() or (out / "scenes" / "a.png").write_text("user's")  # noqa: E731
    with pytest.raises(atomic.NotAReport, match="scenes/a.png"):
        _publish(out, {"index.html": "two", "scenes/a.png": "report's"}, during=grab)
    assert _tree(out) == sorted(before + [("scenes", None), ("scenes/a.png", b"user's")])
    # an earlier report's file that the user changed counts as theirs
    (out / "index.html").write_text("edited by hand")
    with pytest.raises(atomic.NotAReport, match="index.html"):
        _publish(out, {"index.html": "three"})
    assert (out / "index.html").read_text() == "edited by hand"
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


def test_a_report_folder_with_the_users_thesis_beside_it_keeps_the_thesis(tmp_path):
    """A lightcheck report.json (no manifest: an older report) beside thesis.tex and photos/."""
    out = tmp_path / "thesis"
    (out / "photos").mkdir(parents=True)
    (out / "photos" / "p1.jpg").write_bytes(b"\xff\xd8 jpeg")
    (out / "thesis.tex").write_text("\\documentclass{article}")
    (out / "report.json").write_text(json.dumps({"format": "lightcheck-report/1"}))
    atomic.check_replaceable(out)
    _publish(out, {"index.html": "new"})
    assert (out / "photos" / "p1.jpg").read_bytes() == b"\xff\xd8 jpeg"
    assert (out / "thesis.tex").read_text() == "\\documentclass{article}"
    assert (out / "index.html").read_text() == "new"


@pytest.mark.slow
def test_my_notes_survive_a_second_real_report(tmp_path, scene, monkeypatch, capsys):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "rep"
    args = ["report", str(scene), "--out", str(out), "--quiet", "--resolution", "16x12", "--repeats", "1"]
    assert main(args) == 0
    (out / "MY_NOTES.txt").write_text("my notes")
    assert main(args) == 0, capsys.readouterr().err
    assert (out / "MY_NOTES.txt").read_text() == "my notes"
    assert json.loads((out / "report.json").read_text())["format"].startswith("lightcheck-report/")
