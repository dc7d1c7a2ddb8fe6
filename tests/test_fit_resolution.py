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

    monkeypatch.setattr(report, "FIT_MAX_WIDTH", 64)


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


def test_nothing_to_recover_is_not_judged():
    row = {"loss_given": 0.5, "loss_full_fit": 0.499, "scene": "s", "rung": "r"}
    assert not fit_resolution.judged(row)  # under 1% of the loss
    assert fit_resolution.judged(dict(row, loss_full_fit=0.45))
    assert not fit_resolution.judged(dict(row, loss_given=0.0005, loss_full_fit=0.0))  # under 1e-3
    assert "nothing to recover" in fit_resolution._line(
        dict(row, full_steps=3, full_stop="converged", full_cpu_s=0.1)
    )
