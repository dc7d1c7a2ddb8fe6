"""A user's own PBR shader under test (docs/examples/glsl/pbr.frag, docs/glsl.md): the glTF BRDF
written in GLSL against the same reference as the local model, and the alpha/roughness mix-up
of real loaders (a = r instead of r^2) caught by the scene's thresholds."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from lightcheck.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"


def _copy(tmp_path) -> Path:
    for path in EXAMPLES.iterdir():
        shutil.copy(path, tmp_path / path.name)
    return tmp_path / "copper_pbr.toml"


def _glsl(capsys, scene) -> tuple[int, dict]:
    rc = main(["compare", str(scene), "--renderer", "glsl", "--json"])
    return rc, json.loads(capsys.readouterr().out.splitlines()[-1])


def test_a_users_pbr_shader_matches_the_reference(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    rc, out = _glsl(capsys, _copy(tmp_path))
    assert rc == 0 and out["renderer"] == "glsl"
    covered = out["metrics"]["covered"]
    assert covered["ssim"] > 0.98 and covered["flip"] < 0.05
    assert abs(covered["energy_ratio"] - 1.0) < 0.02


def test_the_roughness_for_alpha_mixup_fails_naming_glsl(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    scene = _copy(tmp_path)
    frag = tmp_path / "pbr.frag"
    text = frag.read_text()
    assert "float a2 = material_alpha * material_alpha;" in text
    frag.write_text(text.replace("float a2 = material_alpha * material_alpha;", "float a2 = material_alpha;"))
    rc, out = _glsl(capsys, scene)
    assert rc == 1 and out["renderer"] == "glsl" and not out["passed"]
    assert out["metrics"]["covered"]["ssim"] < 0.95
