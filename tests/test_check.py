"""``lightcheck check`` for editors and CI: the path as given with the key's line and column,
folders, the scene's [glsl] shaders compiled, ``--json`` records, and errors in plain words
(all through ``lightcheck.cli.main``); ``scenes.locate`` on the TOML layouts it must handle."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from lightcheck.cli import main
from lightcheck.scenes import locate

SCENE = """title = "a"

[camera]
eye = [0, 0, 5]
target = [0, 0, 0]
fov = 40
resolution = [32, 24]

[materials.clay]
kd = [0.5, 0.5, 0.5]

[[objects]]
shape = "sphere"
material = "clay"

[[lights]]
type = "spot"
position = [0, 3, 0]
target = [0, 0, 0]
cutoff = 30
"""
EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"


def check(argv, capsys) -> tuple[int, list[str], str]:
    rc = main(["check", *argv])
    captured = capsys.readouterr()
    return rc, captured.err.strip().splitlines(), captured.out


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


@pytest.fixture
def project(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scenes").mkdir()
    return tmp_path


def test_the_path_as_given_and_the_line_and_column_of_the_key(project, capsys):
    text = SCENE.replace("cutoff = 30", "cutoff = 120")
    (project / "scenes" / "a.toml").write_text(text)
    rc, lines, _ = check(["scenes/a.toml"], capsys)
    assert rc == 2
    assert lines == [
        f"scenes/a.toml:{line_of(text, 'cutoff')}:1: lights[0].cutoff: must be in "
        "(0, 90] (at least 0.001 degrees)"
    ]
    # a missing key: its table's header (the column of its name)
    (project / "scenes" / "b.toml").write_text(SCENE.replace("fov = 40\n", ""))
    rc, lines, _ = check(["scenes/b.toml"], capsys)
    assert lines == [f"scenes/b.toml:{line_of(SCENE, '[camera]')}:2: camera.fov: required key is missing"]
    # invalid TOML: tomllib's own line and column
    (project / "scenes" / "c.toml").write_text(SCENE.replace("[camera]", "[camera"))
    rc, lines, _ = check(["scenes/c.toml"], capsys)
    assert rc == 2 and lines[0].startswith("scenes/c.toml:3:8: invalid TOML: "), lines


@pytest.mark.parametrize(
    "text, key, where",
    [
        # a multi-line array: the line of its key, not of its closing bracket
        ('title = "t"\n[camera]\neye = [\n  0,\n  0,\n  5]\nfov = 1\n', "camera.eye", (3, 1)),
        ('title = "t"\n[camera]\neye = [\n  0,\n  0,\n  5]\nfov = 1\n', "camera.fov", (7, 1)),
        # an inline table, a dotted key, a quoted key, an indented key, a later array item
        ("camera = { eye = [0, 0, 5], fov = 3 }\n", "camera.fov", (1, 29)),
        ("camera.fov = 3\n", "camera.fov", (1, 8)),
        ('[materials."red"]\n  kd = 1\n', "materials.red.kd", (2, 3)),
        ('[[lights]]\ntype = "a"\n[[lights]]\ntype = "b"\ncutoff = 3\n', "lights[1].cutoff", (5, 1)),
        ('[[lights]]\ntype = "a"\n[[lights]]\ntype = "b"\n', "lights[1].cutoff", (3, 3)),
        # nothing of the path in the file: no position
        ('title = "t"\n', "camera.fov", None),
    ],
)
def test_locate_finds_keys_in_the_layouts_of_toml(text, key, where):
    assert locate.position(text, key) == where


def test_check_a_folder_takes_the_scenes_under_it(project, capsys):
    (project / "scenes" / "good.toml").write_text(SCENE)
    (project / "scenes" / "deeper").mkdir()
    bad = SCENE.replace('type = "spot"', 'type = "spotlight"')
    (project / "scenes" / "deeper" / "bad.toml").write_text(bad)
    (project / "scenes" / "pyproject.toml").write_text('[project]\nname = "x"\n')
    (project / "scenes" / "notes.toml").write_text('title = "no scene tables"\n')
    rc, lines, out = check(["scenes"], capsys)
    assert rc == 2
    assert lines == [
        f"scenes/deeper/bad.toml:{line_of(bad, 'spotlight')}:1: lights[0].type: "
        "'spotlight' is not a light type (directional, point, spot, area); "
        "did you mean 'spot'?"
    ]
    (project / "scenes" / "deeper" / "bad.toml").unlink()
    rc, lines, out = check(["scenes/"], capsys)
    assert rc == 0 and out.strip() == "1 scene file(s) OK" and lines == []
    (project / "empty").mkdir()
    rc, lines, _ = check(["empty"], capsys)
    assert rc == 2 and lines == [
        "empty: no scene files (*.toml) or assets (.gltf, .glb, .obj) in this folder"
    ]


def test_report_of_a_folder_loads_the_scenes_under_it(project, capsys):
    """Every file is validated before anything renders: the folder's bad scene refuses the run."""
    (project / "scenes" / "good.toml").write_text(SCENE)
    (project / "scenes" / "bad.toml").write_text(SCENE.replace("fov = 40", "fov = 400"))
    rc = main(["report", "scenes", "--out", str(project / "out"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith(
        f"lightcheck: scenes/bad.toml:{line_of(SCENE, 'fov')}:1: camera.fov: "
    ), err
    assert not (project / "out").exists()


def glsl_scene(folder: Path, fragment_text: str | None = None) -> Path:
    for name in ("blinn_phong.vert", "blinn_phong.frag"):
        (folder / name).write_text((EXAMPLES / name).read_text())
    if fragment_text is not None:
        (folder / "blinn_phong.frag").write_text(fragment_text)
    path = folder / "ellipsoid.toml"
    path.write_text((EXAMPLES / "ellipsoid.toml").read_text())
    return path


def test_check_compiles_the_scenes_shaders(project, capsys):
    glsl_scene(project / "scenes")
    rc, lines, out = check(["--json", "scenes/ellipsoid.toml"], capsys)
    record = json.loads(out)
    assert rc == 0 and record["ok"] and record["glsl"] == "compiled", record
    source = (EXAMPLES / "blinn_phong.frag").read_text().splitlines()
    number = next(i for i, line in enumerate(source, 1) if line.strip().endswith(";"))
    source[number - 1] += " this is not glsl"
    glsl_scene(project / "scenes", "\n".join(source) + "\n")
    rc, lines, out = check(["scenes/ellipsoid.toml"], capsys)
    assert rc == 2 and len(lines) == 1, lines
    assert re.match(rf".*blinn_phong\.frag:{number}: fragment shader: ", lines[0]), lines
    assert "OK" not in out


def test_json_gives_one_record_per_file(project, capsys):
    (project / "scenes" / "good.toml").write_text(SCENE)
    (project / "scenes" / "bad.toml").write_text(SCENE.replace("fov = 40", "fvo = 40"))
    bright = SCENE.replace("kd = [0.5, 0.5, 0.5]", "kd = [0.8, 0.5, 0.5]\nks = [0.5, 0, 0]")
    (project / "scenes" / "bright.toml").write_text(bright)
    rc, lines, out = check(["--json", "scenes"], capsys)
    records = [json.loads(line) for line in out.splitlines()]
    assert rc == 2 and lines == []
    assert [r["file"] for r in records] == ["scenes/bad.toml", "scenes/bright.toml", "scenes/good.toml"]
    assert [r["ok"] for r in records] == [False, True, True]
    error = records[0]["errors"][0]
    assert (error["line"], error["column"], error["key"]) == (line_of(SCENE, "fov"), 1, "camera.fvo")
    assert error["message"].startswith("unknown key (did you mean 'fov'?)")
    warning = records[1]["warnings"][0]
    assert warning["key"] == "materials.clay" and warning["line"] == line_of(bright, "[materials")
    assert records[2] == {
        "file": "scenes/good.toml",
        "ok": True,
        "errors": [],
        "warnings": [],
        "glsl": "none",
    }


@pytest.mark.parametrize(
    "old, new, expect",
    [
        (
            'type = "spot"',
            'type = "spotlight"',
            "lights[0].type: 'spotlight' is not a light type "
            "(directional, point, spot, area); did you mean 'spot'?",
        ),
        (
            'type = "spot"\n',
            "",
            "lights[0].type: required key is missing (one of directional, point, spot, area)",
        ),
        (
            "resolution = [32, 24]",
            "resolution = [32, 24, 3]",
            "camera.resolution: wants an array [width, height], two integers; got 3 item(s)",
        ),
        (
            'material = "clay"',
            'material = "clay"\nscale = 1.0',
            "objects[0].scale: wants an array [x, y, z]; got a number: write [1.0, 1.0, 1.0]",
        ),
        (
            'material = "clay"',
            'material = "clay"\nrotate = [0, 1, 0]',
            "objects[0].rotate: wants an array [x, y, z, degrees], an axis and an angle; got 3 item(s)",
        ),
        ("fov = 40", "fvo = 40", "camera.fvo: unknown key (did you mean 'fov'?)"),
        (
            'shape = "sphere"',
            'shape = "sphear"',
            "objects[0].shape: 'sphear' is not an allowed value "
            "(sphere, cube, plane, cylinder, torus, pawn, mesh); did you mean 'sphere'?",
        ),
    ],
)
def test_errors_in_plain_words(project, capsys, old, new, expect):
    assert old in SCENE
    (project / "s.toml").write_text(SCENE.replace(old, new, 1))
    rc, lines, _ = check(["s.toml"], capsys)
    assert rc == 2 and len(lines) == 1
    assert re.match(r"s\.toml:\d+:\d+: ", lines[0]), lines
    assert lines[0].split(": ", 1)[1].startswith(expect), lines
    assert "Input" not in lines[0] and "Tuple" not in lines[0]


def test_locate_bisects_a_long_file(monkeypatch):
    """A scene of 4000 lines is located in a few dozen parses, not one per line."""
    import tomllib

    text = SCENE + "".join(
        f'[[objects]]\nshape = "sphere"\nmaterial = "clay"\ntranslate = [\n  {i},\n  0,\n  0]\n'
        for i in range(570)
    )
    text += '[[objects]]\nshape = "sphere"\nmaterial = "nope"\n'
    calls = []
    real = tomllib.loads
    monkeypatch.setattr(locate.tomllib, "loads", lambda s: calls.append(1) or real(s))
    where = locate.position(text, "objects[571].material")
    assert len(text.splitlines()) > 4000
    assert where == (len(text.splitlines()), 1) and len(calls) < 60, len(calls)
    calls.clear()
    assert (
        locate.position(text, "objects[300].translate") == (text.splitlines().index("  299,"), 1)
        and len(calls) < 60
    )  # SCENE has objects[0]
