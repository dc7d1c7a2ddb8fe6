"""``lightcheck compare`` of several scenes, ``--out`` with the JSON record, and the paths rule
of ``--set`` (relative to the scene file's folder, like the file's own paths)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lightcheck.cli import main
from lightcheck.scenes import shorten
from lightcheck.store import storage

SCENE = """title = "{title}"
[camera]
eye = [0, 0, 5]
target = [0, 0, 0]
fov = 30
resolution = [24, 18]
spp = 1
[materials.clay]
kd = [0.5, 0.5, 0.5]
[[objects]]
shape = "sphere"
detail = 8
material = "clay"
[[lights]]
type = "point"
position = [2, 2, 4]
color = [20, 20, 20]
[reference]
spp = 4
"""
EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"


@pytest.fixture
def project(tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    for name in ("a", "b"):
        (tmp_path / f"{name}.toml").write_text(SCENE.format(title=name))
    return tmp_path


def test_several_scenes_each_with_its_record(project, capsys):
    rc = main(["compare", "a.toml", "b.toml", "--json", "--out", "out", "--set", "expect.flip=1"])
    lines = capsys.readouterr().out.splitlines()
    assert rc == 0 and len(lines) == 2
    records = [json.loads(line) for line in lines]
    assert [r["scene_file"] for r in records] == ["a.toml", "b.toml"]
    for name, record in zip(("a", "b"), records):
        folder = project / "out" / name
        assert json.loads((folder / storage.RECORD).read_text()) == record  # --out has the JSON
        for artefact in storage.ARTEFACTS + ("local.png", "reference.png"):
            assert (folder / artefact).stat().st_size > 0, artefact
    # one that fails: exit 1, the others still compared; text form names each scene
    rc = main(["compare", "a.toml", "b.toml", "--set", "expect.flip=0"])
    out = capsys.readouterr().out
    assert rc == 1 and "== a.toml" in out and "== b.toml" in out


def test_one_scene_out_holds_the_json(project, capsys):
    assert main(["compare", "a.toml", "--out", "one"]) == 0
    out = capsys.readouterr().out
    record = json.loads((project / "one" / storage.RECORD).read_text())
    assert record["scene_file"] == "a.toml" and "case.json" in out
    assert not (project / "one" / "a").exists()  # one scene: the folder itself


def test_bad_input_refuses_the_run_before_anything_renders(project, capsys):
    (project / "bad.toml").write_text(SCENE.format(title="x").replace("fov = 30", "fov = 0"))
    assert main(["compare", "a.toml", "bad.toml", "--out", "never"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("lightcheck: bad.toml:5:1: camera.fov: "), err
    assert not (project / "never").exists() and not (project / "cache").exists()
    (project / "sub").mkdir()
    (project / "sub" / "a.toml").write_text(SCENE.format(title="a2"))
    assert main(["compare", "a.toml", "sub/a.toml", "--out", "never"]) == 2
    assert "share the folder a/" in capsys.readouterr().err
    assert not (project / "never").exists()


def test_set_paths_are_relative_to_the_scene_file(tmp_path, monkeypatch, capsys):
    scenes = tmp_path / "project" / "scenes"
    scenes.mkdir(parents=True)
    for path in EXAMPLES.iterdir():
        (scenes / path.name).write_bytes(path.read_bytes())
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # not the scene's folder
    scene = str(scenes / "ellipsoid.toml")
    out = elsewhere / "x.png"
    assert (
        main(
            [
                "render",
                scene,
                "--renderer",
                "glsl",
                "--resolution",
                "16x12",
                "--set",
                "glsl.vertex=model_matrix_normals.vert",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert out.stat().st_size > 0
    capsys.readouterr()
    assert main(["render", scene, "--renderer", "glsl", "--set", "glsl.vertex=none.vert"]) == 2
    err = capsys.readouterr().err.strip()
    message = (
        f"{scene} (--set): glsl.vertex: no such file: none.vert (paths are "
        f"relative to the scene file's folder, {shorten(str(scenes), 80)})"
    )
    # an error line stays under 300 characters: a long temp path is cut, saying so
    assert err == f"lightcheck: {shorten(message, 260)}", err


def test_json_headline_is_the_covered_figure(project, capsys):
    """``compare --json``'s ``metrics`` (issue 19, item 4): the top level is the covered figure
    the text's ``covered`` line and the checks show, labelled ``over: covered``; the full frame
    is only under ``full_frame``, which the text labels ``full frame``."""
    from lightcheck.store.result import COMPARISON_FORMAT

    assert main(["compare", "a.toml", "--set", "expect.flip=1"]) == 0
    text = capsys.readouterr().out.splitlines()
    covered_line = next(line for line in text if line.startswith("covered "))
    full_line = next(line for line in text if line.startswith("full frame "))
    assert main(["compare", "a.toml", "--json", "--set", "expect.flip=1"]) == 0
    record = json.loads(capsys.readouterr().out)
    m = record["metrics"]
    assert record["format"] == COMPARISON_FORMAT == "lightcheck-comparison/2"
    assert m["over"] == "covered" and "covered" not in m
    assert 0 < m["coverage"] < 1 and m["full_frame"]["coverage"] == 1.0
    assert f"SSIM {m['ssim']:.4f}  FLIP {m['flip']:.4f}" in covered_line
    assert f"SSIM {m['full_frame']['ssim']:.4f}  FLIP {m['full_frame']['flip']:.4f}" in full_line
    assert m["ssim"] != m["full_frame"]["ssim"]  # the black background lifts the full frame
    by_metric = {c["metric"]: c for c in record["checks"]}
    assert by_metric["flip"]["value"] == m["flip"] and by_metric["flip"]["pixels"] == "covered"
