"""The accuracy-vs-time sweep: powers of two, means over seeds, the noise floor, spp to match."""

from __future__ import annotations

import pytest

from lightcheck import accuracy, reference, scenes
from lightcheck.accuracy import Point

from conftest import ROOT


def test_spp_ladder_is_powers_of_two_the_sampler_renders_exactly():
    assert accuracy.spp_ladder("independent", 64) == [1, 2, 4, 8, 16, 32, 64]
    assert accuracy.spp_ladder("independent", 100) == [1, 2, 4, 8, 16, 32, 64]
    mj = accuracy.spp_ladder("multijitter", 256)
    assert 32 not in mj and 128 not in mj          # multijitter renders them as 35 and 132
    assert {1, 4, 16, 64, 256} <= set(mj)
    assert all(reference.effective_spp("multijitter", n) == n for n in mj)
    assert all(n & (n - 1) == 0 for n in mj)


def _mc(spp, error, spread=0.0, family="monte carlo"):
    return Point("direct", family, spp, spp * 10.0, error, error, 3,
                 error - spread, error + spread, error - spread, error + spread)


def test_matching_cost_reads_the_mean_curve_and_the_floor():
    local = Point("local phong", "local", 4, 1.0, 0.01, 0.02)
    curve = [_mc(1, 0.08), _mc(2, 0.04), _mc(4, 0.02), _mc(8, 0.005), _mc(16, 0.002)]
    floor = _mc(16, 0.002, family="noise floor")
    m = accuracy.matching_cost([local, *curve, floor])
    assert m["monte_carlo_spp"] == 8 and m["monte_carlo_ms"] == 80.0
    assert 4 < m["interpolated_spp"] < 8 and 40 < m["interpolated_ms"] < 80
    assert m["interpolated_spp"] == pytest.approx(4 * 2 ** 0.5, rel=1e-6)  # 0.01: halfway in log
    assert m["noise_floor"] == 0.002 and not m["below_noise_floor"]
    exact = Point("local phong", "local", 4, 1.0, 1e-4, 1e-4)
    m = accuracy.matching_cost([exact, *curve, floor])
    assert m["monte_carlo_spp"] is None and m["below_noise_floor"]


def test_monotone_within_spread_flags_a_spike():
    good = [_mc(1, 0.08, 0.01), _mc(2, 0.04, 0.01), _mc(4, 0.045, 0.01), _mc(8, 0.01, 0.001)]
    assert accuracy.monotone_within_spread(good) == []   # 0.045 lies inside 2 spp's bar
    spiked = [_mc(16, 0.0058, 0.0005), _mc(32, 0.0194, 0.001), _mc(64, 0.0017, 0.0002)]
    problems = accuracy.monotone_within_spread(spiked)   # the one-seed curve
    assert len(problems) == 1 and "32 spp" in problems[0]


def test_the_sweep_of_a_small_scene_is_monotone_within_its_spread():
    """An area light (Monte Carlo) at 48x36: means over 3 seeds fall with spp, within the bars."""
    scene = scenes.with_overrides(scenes.load(ROOT / "scenes" / "area_pawn.toml"),
                                  {"camera.resolution": [48, 36]})
    ref = reference.Renderer(scene, spp=256).render(seed=0)
    points = accuracy.monte_carlo_points(scene, ref, max_spp=64, budget_ms=0.0)
    mc = [p for p in points if p.family == "monte carlo"]
    assert [p.spp for p in mc] == accuracy.spp_ladder(reference.Renderer(scene).sampler, 64)
    assert all(p.seeds == accuracy.SEEDS for p in points)
    assert all(p.ssim_error_min <= p.ssim_error <= p.ssim_error_max for p in mc)
    assert any(p.ssim_error_max > p.ssim_error_min for p in mc)      # a spread is drawn
    assert accuracy.monotone_within_spread(points) == []
    assert accuracy.monotone_within_spread(points, "flip") == []
    assert mc[-1].ssim_error < mc[0].ssim_error / 4
    floor = points[-1]
    assert floor.family == "noise floor" and floor.spp == 64
