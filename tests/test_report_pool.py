"""The report's pool (``measure_all``: fits and cards in worker processes beside the renders)
writes the report a serial run writes.

Three small delta-light scenes at 48x36, one warm repeat, each run in its own empty cache:
with ``workers=2``, with ``workers=1`` (the third scene's job is then usually still queued when
the renders end, and runs in the report's own process) and with ``workers=0`` (all in the
report's process). Every figure of
report.json (times, dates, keys and paths left out, ``report_baseline.stable``) is the same,
exactly; so are the charts and images, byte for byte (but the accuracy chart, whose x axis is
the measured times); the fits ran (and were cached) in
both.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import VARIANT
from lightcheck.report import build, measure_all
from report_baseline import differences, stable
from report_helpers import DELTA_SCENE as DELTA
from report_helpers import cache_at

RESOLUTION = (48, 36)
#: three cold builds of three scenes with fits (40-80 s on 2 loaded cores)
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    root = tmp_path_factory.mktemp("pool")
    paths = []
    for title, x in (("left", -2.0), ("right", 2.0), ("above", 0.5)):
        path = root / "scenes" / f"{title}.toml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(DELTA.format(title=title, x=x), encoding="utf-8")
        paths.append(str(path))
    out = {}
    for name, workers in (("serial", 0), ("pool", 2), ("pool1", 1)):
        out[name] = root / name
        with cache_at(root / f"cache-{name}"):
            build(
                paths,
                out[name],
                progress=False,
                resolution=RESOLUTION,
                variant=VARIANT,
                repeats=1,
                workers=workers,
            )
    return out


def _report(folder: Path) -> dict:
    return json.loads((folder / "report.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("run", ["pool", "pool1"])
def test_the_pool_writes_the_serial_runs_figures_exactly(reports, run):
    serial, pool = _report(reports["serial"]), _report(reports[run])
    for key in ("scenes", "approximations", "summary"):
        a, b = stable(serial[key]), stable(pool[key])
        assert differences(a, b, rel=0.0, abs_=0.0) == [], key
        assert differences(b, a, rel=0.0, abs_=0.0) == [], key
    for entry in pool["scenes"]:
        assert entry["fits"], entry["id"]  # the workers fitted something
        assert all(f["cached"] is False for f in entry["fits"])
        for phase in ("fit_ms", "images_ms", "compare_ms", "ablation_ms", "sweep_ms"):
            assert entry["timing_ms"][phase] > 0, phase
            assert entry["timing_ms"][phase + "_cpu"] > 0, phase
        # the scene's CPU counts the worker's share too
        assert entry["timing_ms"]["total_ms_cpu"] >= entry["timing_ms"]["fit_ms_cpu"]
    assert pool["timing"]["this_run"]["phases_ms"]["fit_ms"] > 0


@pytest.mark.parametrize("run", ["pool", "pool1"])
def test_the_pool_draws_the_same_images_byte_for_byte(reports, run):
    def files(folder: Path) -> dict:
        return {
            p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted((folder / "scenes").rglob("*"))
            if p.is_file()
        }

    serial, pool = files(reports["serial"]), files(reports[run])
    assert sorted(serial) == sorted(pool)
    assert any(name.endswith("ablation.png") for name in pool)
    # the accuracy chart's x axis is the measured times, which differ from run to run
    assert [n for n in serial if serial[n] != pool[n] and not n.endswith("accuracy.png")] == []


def test_the_workers_are_niced_unless_the_machine_is_busy():
    """Niced beside the renders on a quiet machine (the report's own threads make a load of
    about 2 on 2 cores); at the report's priority where other work already loads every CPU
    twice over, where a niced fit would crawl toward its wall-clock cap."""
    assert measure_all.worker_niceness(2.5, 2) == measure_all.WORKER_NICENESS > 0
    assert measure_all.worker_niceness(3.9, 2) == measure_all.WORKER_NICENESS
    assert measure_all.worker_niceness(4.0, 2) == 0
    assert measure_all.worker_niceness(13.0, 2) == 0
    assert measure_all.worker_niceness(13.0, 16) == measure_all.WORKER_NICENESS
