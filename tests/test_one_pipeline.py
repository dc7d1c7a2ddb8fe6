"""One metric pipeline and one mask: the reference's noise figure and a comparison's covered
figure are the same number for the same pair of images (lightcheck.scenes.imaging)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from lightcheck import reference, scenes
from lightcheck.figures import metrics
from lightcheck.reference import converge
from lightcheck.scenes import imaging
from lightcheck.scenes import stage as stage_module

ROOT = Path(__file__).resolve().parent.parent

SCENE = """
title = "a sphere in ambient light"
format = 2
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 40.0
resolution = [40, 32]
spp = 4
[materials.m]
kd = [0.6, 0.5, 0.4]
[[objects]]
shape = "sphere"
detail = 16
material = "m"
[ambient]
color = [0.5, 0.5, 0.5]
"""

#: what lives once, in lightcheck.scenes.imaging (covered_mask: lightcheck.scenes.stage)
ONCE = {"to_srgb", "covered_mask", "covered_ssim", "covered_flip", "ssim_map", "ldr_flip_map"}


def test_each_piece_of_the_pipeline_is_defined_once():
    where: dict[str, list[str]] = {}
    for folder in ("lightcheck", "reference", "scenes", "localmodel", "glsl"):
        for path in (ROOT / folder).rglob("*.py"):
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef) and node.name in ONCE:
                    where.setdefault(node.name, []).append(str(path.relative_to(ROOT)))
                if isinstance(node, ast.Assign) and any(
                    isinstance(t, ast.Name) and t.id == "SSIM_SETTINGS" for t in node.targets
                ):
                    where.setdefault("SSIM_SETTINGS", []).append(str(path.relative_to(ROOT)))
    assert {k: len(v) for k, v in where.items()} == {k: 1 for k in where}, where
    assert metrics.to_srgb is imaging.to_srgb and metrics.SSIM_SETTINGS is imaging.SSIM_SETTINGS


def _scene():
    return scenes.loads(SCENE, "pipeline.toml")


def test_noise_figure_equals_the_comparison_covered_figure():
    """converge.fixed's halves, measured again with metrics.compare over the comparison's mask."""
    from lightcheck.runs import session

    session.ensure()
    scene = _scene()
    renderer = reference.Renderer(scene)
    assert renderer.plan.monte_carlo
    _, noise = converge.fixed(renderer, 32)
    half = noise.spp // 2
    a = renderer.render(seed=0, spp=half).astype(np.float64)
    b = renderer.render(seed=1, spp=half).astype(np.float64)
    mask = stage_module.covered_mask(scene)
    m = metrics.compare(a.astype(np.float32), b.astype(np.float32), hdr_flip=False, mask=mask)
    assert noise.covered_pixels == m.covered.pixels == int(mask.sum())
    assert noise.ssim_error == pytest.approx(1.0 - m.covered.ssim, abs=1e-6)
    assert noise.flip == pytest.approx(m.covered.flip, abs=1e-6)
    assert m.covered.ssim != pytest.approx(m.full.ssim, abs=1e-4)  # the mask matters here


def test_a_mask_only_in_the_border_falls_back_to_its_pixels_on_both_floors():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.0, 1.0, (32, 40, 3)).astype(np.float32)
    b = np.clip(a + rng.normal(0.0, 0.1, a.shape), 0, None).astype(np.float32)
    mask = np.zeros((32, 40), bool)
    mask[:3, :8] = True  # every pixel inside the 5-pixel border
    _, smap = metrics.ssim(a, b)
    expected = float(smap[mask].mean(dtype=np.float64))
    assert imaging.covered_ssim(a, b, mask) == pytest.approx(expected, abs=1e-6)
    assert metrics.compare(a, b, hdr_flip=False, mask=mask).covered.ssim == pytest.approx(expected, abs=1e-6)
    assert expected < 0.99  # not the old "nothing to disagree on" 1.0
    with pytest.raises(ValueError, match="selects no pixel"):
        imaging.covered_ssim(a, b, np.zeros((32, 40), bool))
