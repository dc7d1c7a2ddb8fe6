"""``lightcheck fit`` on library scenes that once failed with a traceback (docs/fitting.md,
"The library sweep"): a glTF scene fits, a scene with nothing to fit is one line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path

from lightcheck.cli import main

SCENES = Path(__file__).resolve().parent.parent / "scenes"


def test_a_gltf_scene_fits_its_lights_and_holds_its_gltf_materials(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    assert (
        main(
            [
                "fit",
                str(SCENES / "copper_plastic.toml"),
                "--resolution",
                "32x24",
                "--rungs",
                "physical",
                "--iterations",
                "3",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    keys = set(out["rungs"][0]["parameters"])
    assert any(k.startswith("light.") for k in keys), keys
    assert not any(k.startswith("material.") for k in keys), keys  # both glTF: held


def test_a_scene_with_nothing_to_fit_is_one_line_exit_2(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    assert (
        main(["fit", str(SCENES / "ambient_sphere.toml"), "--resolution", "32x24", "--iterations", "3"]) == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nothing to fit" in err[0], err
