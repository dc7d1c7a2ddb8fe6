"""The accuracy-vs-time sweep: powers of two, means over seeds, the noise floor, spp to match."""

from __future__ import annotations

import pytest

from conftest import ROOT
from lightcheck import reference, scenes
from lightcheck.runs import accuracy
from lightcheck.runs.accuracy import Point
from lightcheck.scenes import stage


def test_spp_ladder_is_powers_of_two_the_sampler_renders_exactly():
    assert accuracy.spp_ladder("independent", 64) == [1, 2, 4, 8, 16, 32, 64]
    assert accuracy.spp_ladder("independent", 100) == [1, 2, 4, 8, 16, 32, 64]
    mj = accuracy.spp_ladder("multijitter", 256)
    assert 32 not in mj and 128 not in mj  # multijitter renders them as 35 and 132
    assert {1, 4, 16, 64, 256} <= set(mj)
    assert all(reference.effective_spp("multijitter", n) == n for n in mj)
    assert all(n & (n - 1) == 0 for n in mj)


def _mc(spp, error, spread=0.0, family="monte carlo"):
    return Point(
        "direct",
        family,
        spp,
        spp * 10.0,
        error,
        error,
        3,
        error - spread,
        error + spread,
        error - spread,
        error + spread,
    )


def test_matching_cost_reads_the_mean_curve_and_the_floor():
    local = Point("local phong", "local", 4, 1.0, 0.01, 0.02)
    curve = [_mc(1, 0.08), _mc(2, 0.04), _mc(4, 0.02), _mc(8, 0.005), _mc(16, 0.002)]
    floor = _mc(16, 0.002, family="noise floor")
    m = accuracy.matching_cost([local, *curve, floor])
    assert m["monte_carlo_spp"] == 8 and m["monte_carlo_ms"] == 80.0
    assert 4 < m["interpolated_spp"] < 8 and 40 < m["interpolated_ms"] < 80
    assert m["interpolated_spp"] == pytest.approx(4 * 2**0.5, rel=1e-6)  # 0.01: halfway in log
    assert m["noise_floor"] == 0.002 and not m["below_noise_floor"]
    exact = Point("local phong", "local", 4, 1.0, 1e-4, 1e-4)
    m = accuracy.matching_cost([exact, *curve, floor])
    assert m["monte_carlo_spp"] is None and m["below_noise_floor"]


def test_monotone_within_spread_flags_a_spike():
    good = [_mc(1, 0.08, 0.01), _mc(2, 0.04, 0.01), _mc(4, 0.045, 0.01), _mc(8, 0.01, 0.001)]
    assert accuracy.monotone_within_spread(good) == []  # 0.045 lies inside 2 spp's bar
    spiked = [_mc(16, 0.0058, 0.0005), _mc(32, 0.0194, 0.001), _mc(64, 0.0017, 0.0002)]
    problems = accuracy.monotone_within_spread(spiked)  # the one-seed curve
    assert len(problems) == 1 and "32 spp" in problems[0]


@pytest.mark.slow
def test_the_sweep_of_a_small_scene_is_monotone_within_its_spread():
    """An area light (Monte Carlo) at 48x36: means over 3 seeds fall with spp, within the bars."""
    scene = scenes.with_overrides(
        scenes.load(ROOT / "scenes" / "area_pawn.toml"), {"camera.resolution": [48, 36]}
    )
    ref = reference.Renderer(scene, spp=256).render(seed=0)
    points = accuracy.monte_carlo_points(scene, ref, max_spp=64, budget_ms=0.0)
    mc = [p for p in points if p.family == "monte carlo"]
    assert [p.spp for p in mc] == accuracy.spp_ladder(reference.Renderer(scene).sampler, 64)
    assert all(p.seeds == accuracy.SEEDS for p in points)
    assert all(p.ssim_error_min <= p.ssim_error <= p.ssim_error_max for p in mc)
    assert any(p.ssim_error_max > p.ssim_error_min for p in mc)  # a spread is drawn
    assert accuracy.monotone_within_spread(points) == []
    assert accuracy.monotone_within_spread(points, "flip") == []
    assert mc[-1].ssim_error < mc[0].ssim_error / 4
    floor = points[-1]
    assert floor.family == "noise floor" and floor.spp == 64


def test_ladder_done_at_the_match_or_where_the_curve_is_flat():
    curve = [_mc(1, 0.08), _mc(2, 0.04), _mc(4, 0.02)]
    floor = _mc(64, 0.004, family="noise floor")
    assert not accuracy.ladder_done([], 0.5, floor)
    assert accuracy.ladder_done(curve, 0.03, floor)  # 0.02 <= the local error
    assert not accuracy.ladder_done(curve, 0.01, floor)  # not yet as accurate
    assert accuracy.ladder_done(curve + [_mc(8, 0.0055)], 0.001, floor)  # within FLAT x floor
    assert not accuracy.ladder_done(curve, None, None)


@pytest.mark.slow
def test_a_ladder_with_the_references_halves_stops_at_the_match_and_renders_no_floor(monkeypatch):
    """With the halves as the floor the ladder climbs only to the match; nothing at the top."""
    scene = scenes.with_overrides(
        scenes.load(ROOT / "scenes" / "area_pawn.toml"), {"camera.resolution": [48, 36]}
    )
    ref = reference.Renderer(scene, spp=256).render(seed=0)
    noise = {"spp": 512, "ssim_error": 0.001, "flip": 0.01, "half_ms": 12.5}
    counts = []
    real = reference.Renderer.render
    monkeypatch.setattr(
        reference.Renderer,
        "render",
        lambda self, seed=0, spp=None: counts.append(spp) or real(self, seed, spp),
    )
    full = accuracy.monte_carlo_points(scene, ref, 256, budget_ms=0.0, noise=noise)
    ladder = [p for p in full if p.family == "monte carlo"]
    assert ladder[-1].spp == 256  # no local error: to the halves' count
    stop = ladder[2].ssim_error  # the third count's mean
    expected = [p.spp for p in ladder[: next(i for i, p in enumerate(ladder) if p.ssim_error <= stop) + 1]]
    counts.clear()
    points = accuracy.monte_carlo_points(scene, ref, 256, budget_ms=0.0, noise=noise, local_error=stop)
    mc = [p for p in points if p.family == "monte carlo"]
    assert [p.spp for p in mc] == expected and len(expected) <= 3
    assert max(counts) == expected[-1]  # nothing rendered above the match, no floor render
    floor = points[-1]
    assert (floor.family, floor.spp, floor.ssim_error, floor.flip, floor.warm_ms, floor.seeds) == (
        "noise floor",
        256,
        0.001,
        0.01,
        12.5,
        1,
    )
    assert (
        accuracy.matching_cost([Point("local", "local", 16, 1.0, stop, 0.1), *points])["monte_carlo_spp"]
        == expected[-1]
    )


@pytest.mark.slow
def test_a_cached_ladder_that_stopped_short_is_measured_again(tmp_path, monkeypatch):
    from lightcheck.runs import sweeps

    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path))
    scene = scenes.with_overrides(
        scenes.load(ROOT / "scenes" / "area_pawn.toml"), {"camera.resolution": [32, 24]}
    )
    ref = reference.Renderer(scene, spp=64).render(seed=0)
    meta = {
        "spp": 64,
        "key": "k",
        "sampler": "multijitter",
        "integrator": "direct",
        "noise": {"spp": 64, "ssim_error": 1e-4, "flip": 1e-3, "half_ms": 1.0},
    }
    first, info = sweeps.monte_carlo(scene, ref, meta, True, local_error=0.99)
    assert not info["cached"] and [p.spp for p in first if p.family == "monte carlo"] == [1]
    again, info = sweeps.monte_carlo(scene, ref, meta, True, local_error=0.99)
    assert info["cached"] and again == first
    deeper, info = sweeps.monte_carlo(scene, ref, meta, True, local_error=1e-9)
    assert not info["cached"] and len([p for p in deeper if p.family == "monte carlo"]) > 1


def test_the_sweeps_cap_renders_one_seed_from_its_count_up(monkeypatch):
    """From ``one_seed_spp`` up the sweep renders seed 1 only (``seeds == 1``, no spread) and
    times that render (no second render for the time); below it, every seed. A rule on the
    count, so the same points on any machine."""
    scene = scenes.with_overrides(
        scenes.load(ROOT / "scenes" / "area_pawn.toml"), {"camera.resolution": [24, 18]}
    )
    ref = reference.Renderer(scene, spp=64).render(seed=0)
    calls = []
    real = reference.Renderer.render
    monkeypatch.setattr(
        reference.Renderer,
        "render",
        lambda self, seed=0, spp=None: calls.append((spp, seed)) or real(self, seed, spp),
    )
    points = accuracy.monte_carlo_points(scene, ref, max_spp=16, budget_ms=0.0, one_seed_spp=4)
    mc = [p for p in points if p.family == "monte carlo"]
    counts = accuracy.spp_ladder(reference.Renderer(scene).sampler, 16)
    assert [p.spp for p in mc] == counts and counts[0] < 4 <= counts[-1]
    assert [p.seeds for p in mc] == [accuracy.SEEDS if n < 4 else 1 for n in counts]
    assert all(p.ssim_error_min == p.ssim_error_max for p in mc if p.spp >= 4)
    capped = [n for n in counts if n >= 4]
    assert [(spp, seed) for spp, seed in calls if spp >= 4] == [(n, 1) for n in capped]  # none to time
    assert {seed for spp, seed in calls if spp == 1} == set(range(1, accuracy.SEEDS + 1))
    calls.clear()
    full = accuracy.monte_carlo_points(scene, ref, max_spp=16, budget_ms=0.0, one_seed_spp=10**9)
    assert [p.seeds for p in full if p.family == "monte carlo"] == [accuracy.SEEDS] * len(counts)
    # the capped point is seed 1's render, measured as every point is
    seed_one = reference.Renderer(scene, spp=16).render(seed=1, spp=16)
    mask = stage.covered_mask(scene)
    assert (mc[-1].ssim_error, mc[-1].flip) == pytest.approx(accuracy._errors(seed_one, ref, mask), abs=1e-9)
