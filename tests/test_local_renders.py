"""A scene's local renders are made once per (scene, config), their figures once per image content."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lightcheck import localmodel, scenes
from lightcheck.localmodel import PRESETS
from lightcheck.runs.local_renders import LocalRenders

MATTE = """
title = "a matte sphere"
[camera]
eye = [0.0, 1.0, 4.0]
target = [0.0, 0.5, 0.0]
fov = 40.0
resolution = [32, 24]
spp = 2
[materials.m]
kd = [0.6, 0.4, 0.3]
[[objects]]
shape = "sphere"
detail = 12
material = "m"
translate = [0.0, 0.5, 0.0]
[[lights]]
type = "point"
position = [1.0, 2.0, 2.0]
color = [4.0, 4.0, 4.0]
"""


def test_equal_renders_and_equal_images_are_measured_once():
    scene = scenes.loads(MATTE, "matte.toml")
    renders = LocalRenders(repeats=1)
    physical = PRESETS["physical"]
    ref = localmodel.Renderer(scene, config=replace(physical, shading="flat")).render()
    a = renders.measure(scene, physical, ref, hdr_flip=True)
    again = renders.measure(scene, physical, ref, hdr_flip=False)  # the HDR figures hold these
    assert renders.rendered == 1 and renders.reused == 1 and again[2] is a[2]
    # no specular material: the specular switch changes the config, not the image
    classic_specular = replace(physical, specular="classic")
    b = renders.measure(scene, classic_specular, ref, hdr_flip=True)
    assert renders.rendered == 2 and np.array_equal(a[0], b[0])
    assert b[2] is a[2] and renders.figures_reused == 2
    # a switch that changes the image gets its own figures
    c = renders.measure(scene, replace(physical, shading="gouraud"), ref, hdr_flip=True)
    assert c[2] is not a[2] and c[2].headline.ssim != a[2].headline.ssim
    assert renders.figures_reused == 2


def test_the_comparison_and_the_rung_of_its_config_share_one_figure_computation(tmp_path, monkeypatch):
    """compare() with the scene's LocalRenders: the ladder's rung of the scene's own config
    takes the comparison's figures (the same Metrics object), and they equal a fresh
    metrics.compare of the same pair (HDR-FLIP, the costliest figure, computed once)."""
    from lightcheck.figures import metrics
    from lightcheck.runs.compare import compare
    from lightcheck.scenes import stage

    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path))
    scene = scenes.loads(MATTE, "matte.toml")
    renders = LocalRenders(repeats=1)
    c = compare(scene, repeats=1, renders=renders)
    calls = []
    real = metrics.compare
    monkeypatch.setattr(metrics, "compare", lambda *a, **k: calls.append(k) or real(*a, **k))
    config = localmodel.resolve(scene.local)
    _, _, m = renders.measure(scene, config, c.reference, hdr_flip=True)
    assert calls == [] and m is c.metrics
    fresh = real(c.local, c.reference, hdr_flip=True, mask=stage.covered_mask(scene))
    assert fresh.headline.as_dict() == m.headline.as_dict() and fresh.full.as_dict() == m.full.as_dict()
    # another reference is another figure
    _, _, other = renders.measure(scene, config, c.reference * 1.01, hdr_flip=True)
    assert len(calls) == 1 and other.headline.hdr_flip != m.headline.hdr_flip


def _matte_comparison():
    """MATTE, a LocalRenders, the physical config, a flat-shaded reference, the physical image
    and the covered pixels: a comparison whose figures a rung may share."""
    scene = scenes.loads(MATTE, "matte.toml")
    renders = LocalRenders(repeats=1)
    physical = PRESETS["physical"]
    ref = localmodel.Renderer(scene, config=replace(physical, shading="flat")).render()
    image, _ = renders.render(scene, physical)
    return scene, renders, physical, ref, image, renders.covered(scene)


def test_figures_lent_false_are_not_taken_without_hdr_flip_until_a_rung_asks_for_them():
    """The comparison's figures (lend=False) serve a rung asking with HDR-FLIP, but a request
    without it computes its own (a mistakes' rung shows no HDR-FLIP, as before the sharing),
    until a rung has asked for them with HDR-FLIP."""
    scene, renders, physical, ref, image, mask = _matte_comparison()
    shared = renders.figures(image, ref, mask, hdr_flip=True, lend=False)
    plain = renders.figures(image, ref, mask, hdr_flip=False)
    assert (
        plain is not shared and np.isnan(plain.headline.hdr_flip) and not np.isnan(shared.headline.hdr_flip)
    )
    assert renders.measure(scene, physical, ref, hdr_flip=True)[2] is shared  # a rung asks: lent now
    assert renders.figures(image, ref, mask, hdr_flip=False) is shared


def _same_metrics(a, b) -> None:
    """Every figure and every map of two Metrics the same (NaN where both are NaN)."""
    assert a.as_dict() == b.as_dict()
    for name in ("ssim_map", "flip_map", "hdr_flip_map", "abs_diff"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name


def test_a_request_without_hdr_flip_takes_the_comparisons_figures_without_it(monkeypatch):
    """A mistakes' rung whose image is the comparison's (lend=False) gets the comparison's
    figures with HDR-FLIP left out: no metrics.compare call, and exactly what
    compare(hdr_flip=False) of the pair gives (the figures and the maps)."""
    from lightcheck.figures import metrics

    scene, renders, physical, ref, image, mask = _matte_comparison()
    shared = renders.figures(image, ref, mask, hdr_flip=True, lend=False)
    calls = []
    real = metrics.compare
    monkeypatch.setattr(metrics, "compare", lambda *a, **k: calls.append(k) or real(*a, **k))
    plain = renders.figures(image, ref, mask, hdr_flip=False)
    assert calls == [] and plain is not shared
    _same_metrics(plain, real(image, ref, hdr_flip=False, mask=mask))
    assert np.isnan(plain.headline.hdr_flip) and plain.exposures is None
    assert not np.isnan(shared.headline.hdr_flip) and shared.exposures is not None  # left as it was


def test_without_hdr_flip_is_compare_without_it():
    """metrics.without_hdr_flip on figures with HDR-FLIP equals compare(hdr_flip=False), with and
    without a mask, for a black pair too (HDR-FLIP 0 and no exposure range there)."""
    from lightcheck.figures import metrics

    rng = np.random.default_rng(2)
    a = rng.random((24, 32, 3), dtype=np.float32) * 3
    b = (a * 0.8 + 0.05).astype(np.float32)
    mask = np.zeros((24, 32), dtype=bool)
    mask[4:20, 6:28] = True
    black = np.zeros_like(a)
    for x, y, m in ((a, b, None), (a, b, mask), (black, black, mask)):
        _same_metrics(
            metrics.without_hdr_flip(metrics.compare(x, y, hdr_flip=True, mask=m)),
            metrics.compare(x, y, hdr_flip=False, mask=m),
        )
