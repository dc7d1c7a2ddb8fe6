"""``lightcheck schema``: the scene format's JSON Schema, generated from the pydantic models and
shipped in the package; it accepts every library scene (as JSON) and rejects broken ones."""

from __future__ import annotations

import copy
import json
import tomllib
from pathlib import Path

import jsonschema
import pytest

from lightcheck import scenes
from lightcheck.cli import main
from lightcheck.scenes import json_schema

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples"
ALL_SCENES = scenes.library("**/*.toml") + sorted(EXAMPLES.rglob("*.toml"))


@pytest.fixture(scope="module")
def validator():
    schema = json_schema.scene_schema()
    jsonschema.Draft7Validator.check_schema(schema)  # the draft the TOML extensions know
    return jsonschema.Draft7Validator(schema)


def test_the_command_prints_the_shipped_schema(capsys):
    assert main(["schema"]) == 0
    printed = capsys.readouterr().out
    assert json.loads(printed) == json_schema.scene_schema()
    # the shipped copy is the generated one: regenerate with `lightcheck schema > scenes/scene.schema.json`
    assert json_schema.SHIPPED.read_text() == printed
    assert main(["schema", "--path"]) == 0
    assert Path(capsys.readouterr().out.strip()) == json_schema.SHIPPED


def test_every_key_has_a_description_and_defaults_are_given():
    schema = json_schema.scene_schema()
    for name, model in [("Scene", schema), *schema["definitions"].items()]:
        for key, prop in model["properties"].items():
            assert prop.get("description"), f"{name}.{key}"
    camera = schema["definitions"]["Camera"]["properties"]
    assert camera["spp"]["default"] == 16 and camera["up"]["default"] == [0.0, 1.0, 0.0]
    assert set(schema["required"]) >= {"title", "camera", "materials", "objects"}


@pytest.mark.parametrize("path", ALL_SCENES, ids=lambda p: p.name)
def test_every_library_scene_is_valid(validator, path):
    data = json.loads(json.dumps(tomllib.loads(path.read_text())))  # as JSON, as an editor sees it
    errors = [e.message for e in validator.iter_errors(data)]
    assert errors == [], path


@pytest.mark.parametrize(
    "change, where",
    [
        (lambda d: d["camera"].update(fvo=30), "fvo"),
        (lambda d: d["lights"][0].update(type="spotlight"), "spotlight"),
        (lambda d: d["camera"].update(resolution=[32, 24, 3]), "resolution"),
        (lambda d: d["camera"].update(fov=400), "400"),
        (lambda d: d["camera"].update(resolution=[32.5, 24]), "32.5"),  # each item's type
        (lambda d: d["objects"][0].update(scale=1.0), "scale"),
        (lambda d: d.pop("camera"), "camera"),
        (lambda d: d["materials"]["red"].update(kd="red"), "kd"),
    ],
)
def test_a_broken_scene_is_rejected(validator, change, where):
    good = json.loads(json.dumps(tomllib.loads((scenes.LIBRARY_DIR / "spot_pawns.toml").read_text())))
    assert not list(validator.iter_errors(good))
    data = copy.deepcopy(good)
    data["materials"].setdefault("red", {"kd": [0.5, 0.1, 0.1]})
    if "lights" not in data or data["lights"][0]["type"] != "spot":
        pytest.fail("spot_pawns.toml should lead with a spot light")
    change(data)
    errors = list(validator.iter_errors(data))
    assert errors, where
    assert any(where in (e.message + " " + "/".join(map(str, e.absolute_path))) for e in errors), [
        e.message for e in errors
    ]


def test_a_schema_comment_leaves_the_scene_valid(tmp_path, capsys):
    text = (scenes.LIBRARY_DIR / "spot_pawns.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(f"#:schema {json_schema.SHIPPED}\n" + text)
    assert main(["check", str(path)]) == 0, capsys.readouterr().err
