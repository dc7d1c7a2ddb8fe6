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
    covered = out["metrics"]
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
    assert out["metrics"]["ssim"] < 0.95


def test_a_thread_of_its_own_gets_a_context_of_its_own(tmp_path):
    """The lab renders GLSL on a thread of its own, after the main thread has made its context:
    an EGL context is current in one thread only, so each thread gets its own (the old shared
    one hung the lab's first GLSL frame whenever another GLSL render had come first)."""
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    from lightcheck import glsl, scenes
    from lightcheck.runs import session

    session.ensure()
    scene = scenes.with_overrides(scenes.load(_copy(tmp_path)), {"camera.resolution": [32, 16]})
    here = glsl.Renderer(scene).render()
    with ThreadPoolExecutor(1) as pool:
        there = pool.submit(lambda: glsl.Renderer(scene).render()).result(timeout=60)
    np.testing.assert_array_equal(here, there)
