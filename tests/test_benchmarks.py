"""The benchmarks' machinery: interleaved pairs and their spread, the NumPy row's camera rays."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import bench_local  # noqa: E402
from benchmarks.numpy_local import pinhole_rays  # noqa: E402


def test_rows_are_timed_in_interleaved_pairs_with_the_floor(monkeypatch):
    """A B A C, then B A C A: every row next to an aov run, the order flipped each round."""
    monkeypatch.setattr(bench_local, "timed_ms", lambda fn: fn())
    log = []

    def runner(name, values):
        it = iter(values)

        def run():
            log.append(name)
            return next(it)

        return run

    floor = bench_local.Row("aov", runner("aov", [10.0] * 100))
    b = bench_local.Row("b", runner("b", [5.0, 20.0, 30.0, 25.0, 40.0]))
    c = bench_local.Row("c", runner("c", [1.0, 10.0, 10.0, 10.0, 10.0]), scale=3.0)
    skipped = bench_local.Row("glsl", None, skipped="not importable")
    bench_local.measure(floor, [b, c, skipped], repeats=4)
    assert log[:3] == ["aov", "b", "c"]  # cold runs
    assert log[3:] == [
        "aov",
        "aov",
        "aov",
        "b",
        "aov",
        "c",  # round 0: floor first
        "aov",
        "aov",
        "b",
        "aov",
        "c",
        "aov",  # round 1: row first
        "aov",
        "aov",
        "aov",
        "b",
        "aov",
        "c",
        "aov",
        "aov",
        "b",
        "aov",
        "c",
        "aov",
    ]
    row = bench_local.row_dict(b)
    assert row["ratio_to_aov"] == pytest.approx(2.75)  # median of 2, 3, 2.5, 4
    assert (row["ratio_q1"], row["ratio_q3"]) == pytest.approx((2.375, 3.25))
    assert row["pairs"] == 4 and row["cold_ms"] == 5.0 and row["warm_ms"] == 27.5
    assert bench_local.row_dict(c)["ratio_to_aov"] == pytest.approx(3.0)  # scaled per sample
    assert bench_local.row_dict(skipped)["skipped"] == "not importable"
    assert bench_local.row_dict(skipped)["ratio_to_aov"] is None


def test_imprecise_rows_get_more_pairs_until_the_target(monkeypatch):
    """After the fixed rounds only rows whose median's standard error is above the target get
    more pairs, each still alternating which of the two goes first, up to max_pairs."""
    import itertools

    monkeypatch.setattr(bench_local, "timed_ms", lambda fn: fn())
    log = []

    def runner(name, values):
        it = itertools.cycle(values)

        def run():
            log.append(name)
            return next(it)

        return run

    floor = bench_local.Row("aov", runner("aov", [10.0]))
    steady = bench_local.Row("steady", runner("steady", [20.0]))
    noisy = bench_local.Row("noisy", runner("noisy", [10.0, 30.0, 12.0, 25.0]))
    bench_local.measure(floor, [steady, noisy], repeats=4, target_se=0.01, budget_s=60.0, max_pairs=9)
    assert len(steady.ratios) == 4 and len(floor.ratios) == 4  # exact: standard error 0
    assert len(noisy.ratios) == 9  # capped by max_pairs
    assert bench_local.relative_se(steady.ratios) == 0.0
    assert bench_local.relative_se(noisy.ratios) > 0.01
    extra = log[3 + 2 * 3 * 4 :]  # after cold runs and 4 rounds
    assert extra == ["aov", "noisy", "noisy", "aov"] * 2 + ["aov", "noisy"]
    assert bench_local.row_dict(noisy)["pairs"] == 9


def test_numpy_rows_camera_rays_are_mitsubas():
    """The NumPy row shades pinhole rays through pixel centres: those of Mitsuba's camera."""
    import mitsuba as mi

    from lightcheck import scenes
    from lightcheck.scenes import stage as stage_module

    scene = scenes.loads(bench_local.scene_text(16, 1, "phong"), "bench.toml")
    scene = scenes.with_overrides(scene, {"camera.resolution": [24, 16]})
    o, d = pinhole_rays(scene.camera, 24, 16)
    sensor = stage_module.load(scene).sensors()[0]
    j, i = np.divmod(np.arange(24 * 16), 24)
    uv = mi.Point2f((i + 0.5) / 24, (j + 0.5) / 16)
    ray, _ = sensor.sample_ray(0.0, 0.5, uv, mi.Point2f(0.5, 0.5))
    np.testing.assert_allclose(np.array(ray.d).T, d, atol=1e-5)
    # Mitsuba starts the ray at the near clip plane (1e-3 along the axis)
    np.testing.assert_allclose(np.array(ray.o).T, o, atol=2e-3)


@pytest.mark.slow
def test_report_profile_runs_cold_then_warm(tmp_path):
    """benchmarks/report_profile.py: a cold run fills a fresh cache, the warm one reads it."""
    from benchmarks import report_profile

    scene = tmp_path / "tiny.toml"
    scene.write_text(
        'title = "tiny"\n[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 30.0\n'
        "resolution = [16, 12]\nspp = 1\n[materials.m]\nkd = [0.5, 0.5, 0.5]\n"
        '[[objects]]\nshape = "sphere"\nmaterial = "m"\n[ambient]\ncolor = [0.2, 0.2, 0.2]\n'
        '[[lights]]\ntype = "point"\nposition = [1.0, 2.0, 3.0]\ncolor = [4.0, 4.0, 4.0]\n'
    )
    args = [str(scene), "--repeats", "1"]
    cold = report_profile.run_once(args, tmp_path / "cache", tmp_path / "out")
    warm = report_profile.run_once(args, tmp_path / "cache", tmp_path / "out")
    assert (cold["cache"], warm["cache"]) == ("cold", "warm")
    assert cold["user_s"] > 0 and cold["wall_s"] > 0 and cold["scenes"] == 1
    assert set(cold["phases_s"]) == set(report_profile.PHASES)
    assert cold["phases_s"]["compare_ms"] > 0 and cold["phases_s"]["ablation_ms"] > 0
    # warm: the scene comes from the measurement cache, nothing is measured again
    assert warm["phases_s"]["card_cache_ms"] > 0 and warm["phases_s"]["ablation_ms"] == 0
