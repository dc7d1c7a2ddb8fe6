"""The report's low-resolution fit gives the full-resolution fit's answer (docs/fitting.md,
"In the report"), measured by ``benchmarks/fit_resolution.py`` on a few (scene, rung) pairs,
small: the 'full' size 192x108 at 4 spp, the report's fit size capped at 64 px wide (64x36)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks import fit_resolution  # noqa: E402

SMALL = {"camera.resolution": [192, 108], "camera.spp": 4}


@pytest.fixture
def small_fit_size(monkeypatch):
    from lightcheck.report import measure as report

    monkeypatch.setattr(report, "FIT_WIDTH", 64)


def _row(scene: str, rung: str, old: bool = False) -> dict:
    (row,) = fit_resolution.measure(ROOT / "scenes" / f"{scene}.toml", rung, 16, old=old, overrides=SMALL)
    assert row["low_resolution"] == [64, 36] and row["full_resolution"] == [192, 108]
    assert fit_resolution.judged(row)  # the full fit recovers something to compare
    return row


def test_spot_pawns_classic_low_res_fit_is_the_full_res_optimum(small_fit_size):
    """spot_pawns' classic rung: without the lights' scale search the fit stalled on the
    clamp's plateau (the lit board saturated, gradient 0) and missed 13-14% of what a full fit
    recovers; with it, within the tolerance."""
    row = _row("spot_pawns", "classic", old=True)
    assert row["low_gap"] <= fit_resolution.TOLERANCE, fit_resolution._line(row)
    assert row["old_gap"] > fit_resolution.TOLERANCE, fit_resolution._line(row)  # the test can fail


def test_point_pawns_classic_low_res_fit_is_the_full_res_optimum(small_fit_size):
    row = _row("point_pawns", "classic")
    assert row["low_gap"] <= fit_resolution.TOLERANCE, fit_resolution._line(row)


def test_point_light_phong_classic_slow_start_is_fitted_by_the_new_rule():
    """point_light_phong's classic rung starts slowly (the loss falls under 0.1% a step for its
    first steps): the previous rule (0.1% over 6 steps, twice) called it converged after 14
    steps and kept the given values (+100%); the report's rule (10 steps, and a plateau only
    where the last steps gained at most 5% of the way so far) fits it. 240x180 against
    120x90: the same factor (2) under both rules' sizes, so the stopping rule is the
    difference."""
    (row,) = fit_resolution.measure(
        ROOT / "scenes" / "point_light_phong.toml",
        "classic",
        16,
        full_iterations=400,
        overrides={"camera.resolution": [240, 180], "camera.spp": 4},
        previous=True,
    )
    assert row["low_resolution"] == row["prev_resolution"] == [120, 90]
    assert fit_resolution.judged(row)
    assert row["low_gap"] <= fit_resolution.TOLERANCE, fit_resolution._line(row)
    assert row["prev_gap"] > fit_resolution.TOLERANCE, fit_resolution._line(row)  # the test can fail


def test_plateau_needs_the_loss_to_have_stopped_falling():
    from lightcheck.runs import fit

    old = fit.Stopping(tolerance=1e-3, patience=6, decays=1)
    new = fit.Stopping(tolerance=1e-3, patience=6, decays=1, progress=0.05)
    steady = [1.0 - 2e-4 * i for i in range(15)]  # 0.02% a step: under the tolerance every step
    assert old.plateau(6, steady) and not new.plateau(6, steady)  # still falling: not a plateau
    fell = [1.0, 0.5, 0.3, 0.25, *([0.2499] * 8)]  # fell far, then flat
    assert new.plateau(6, fell) and old.plateau(6, fell)
    still = [0.7] * 10  # nothing to recover: stops as before
    assert new.plateau(6, still)
    assert not new.plateau(5, still)  # patience first
    # a constant slow fall stops after about patience / progress steps
    assert not new.plateau(6, [1.0 - 2e-4 * i for i in range(100)])
    assert new.plateau(6, [1.0 - 2e-4 * i for i in range(130)])


def test_fit_size_is_the_width_nearest_128():
    from lightcheck.report import measure as report

    sizes = {
        (320, 240): 160,
        (384, 216): 128,
        (384, 256): 96,
        (480, 224): 120,
        (128, 128): 128,
        (1920, 1080): 128,
    }
    for (w, h), fitted in sizes.items():
        assert w // report.fit_factor(w, h) == fitted, (w, h)
    assert fit_resolution.previous_factor(320, 240) == 4  # at most 128: 80x60


def test_nothing_to_recover_is_not_judged():
    row = {"loss_given": 0.5, "loss_full_fit": 0.499, "scene": "s", "rung": "r"}
    assert not fit_resolution.judged(row)  # under 1% of the loss
    assert fit_resolution.judged(dict(row, loss_full_fit=0.45))
    assert not fit_resolution.judged(dict(row, loss_given=0.0005, loss_full_fit=0.0))  # under 1e-3
    assert "nothing to recover" in fit_resolution._line(
        dict(row, full_steps=3, full_stop="converged", full_cpu_s=0.1)
    )


def test_library_table_reads_tuning_and_structural():
    """benchmarks/fit_cost.py's library table: the mean error as given and fitted per
    approximation, and its reading."""
    from benchmarks import fit_cost

    def fit(name, given, fitted, stop="converged"):
        return {
            "name": name,
            "stop": stop,
            "iterations": 40,
            "kept_given": given == fitted,
            "as_given": {"ssim": 1 - given[0], "flip": given[1]},
            "fitted": {"ssim": 1 - fitted[0], "flip": fitted[1]},
        }

    physical = {"ssim": 0.9, "flip": 0.1}  # the base of scene a's costs (b's: a perfect image)
    rows = [
        {
            "scene": "a",
            "resolution": [128, 72],
            "physical": physical,
            "fits": [fit("classic", (0.4, 0.6), (0.1, 0.2))],
        },
        {
            "scene": "b",
            "resolution": [160, 120],
            "fits": [
                fit("classic", (0.2, 0.4), (0.1, 0.2), "step cap"),
                fit("flat shading", (0.1, 0.2), (0.1, 0.2)),
            ],
        },
    ]
    lines = fit_cost.table(rows)
    classic = next(line for line in lines if line.startswith("| classic |"))
    # dSSIM: a 0.3 -> 0.0, b 0.2 -> 0.1: mean 0.25 -> 0.05 (80% tuning); dFLIP: a 0.5 -> 0.1,
    # b 0.4 -> 0.2: 0.45 -> 0.15 (67%); one fit capped
    cells = classic.rstrip(" |").split(" | ")
    assert cells[1:8] == ["2", "+0.250", "+0.050", "80%", "+0.450", "+0.150", "67%"]
    assert cells[9:] == ["1", "mostly tuning"]
    assert next(line for line in lines if line.startswith("| flat shading |")).endswith("| structural |")
    assert fit_cost.reading(0.3, 0.7) == "part tuning"
    per_scene = fit_cost.scene_table(rows)
    assert len(per_scene) == 4 and "| 160x120 |" in per_scene[3] and "step cap" in per_scene[3]
