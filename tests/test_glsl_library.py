"""Every library scene: the built-in GLSL shaders against the local model's lecture-correct
classic, away from silhouettes (figures at 64x48: benchmarks/glsl_agreement.py)."""

from __future__ import annotations

import pytest

from lightcheck import glsl, scenes
from testkit.glsl_agreement import CLASSIC_AS_TAUGHT, agreement

LIBRARY = scenes.library() + scenes.library("calibration/*.toml")


@pytest.mark.parametrize("path", LIBRARY, ids=lambda p: p.stem)
def test_library_scene_agrees(path):
    scene = scenes.with_overrides(scenes.load(path), {**CLASSIC_AS_TAUGHT, "camera.resolution": [64, 48]})
    assert glsl.unsupported(scene) == []
    a = agreement(scene)
    assert a["interior"] * 64 * 48 >= 40, "too few interior pixels to measure"
    assert a["median"] < 1e-3 and a["p99"] < 1e-4, a
