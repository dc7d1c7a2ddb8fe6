"""What the fits add to a cold ``lightcheck report``: per library scene, the report's fit phase
(``report.measure.fit_ladder``, the rungs the report fits, its resolution, stopping rule and
caps) timed cold (no fits cache: ``use_cache=False``), in CPU seconds (``time.process_time``,
every thread of this process) and wall seconds, with the rungs and why each stopped; then the
medians and totals (docs/fitting.md "In the report", docs/benchmarks.md).

What it needs and does not time: each scene's reference and ablation ladder (the rungs to fit
are the costly ones), as the report makes them, from the cache where present. Dr.Jit's
kernel cache (~/.drjit) is left as it is: a first run on a fresh machine compiles more.

    python benchmarks/fit_cost.py [scenes/a.toml ...] [--json rows.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


class _NoBar:
    total = 0

    def update(self, n=1):
        pass

    def set_postfix_str(self, s):
        pass

    def refresh(self):
        pass


def measure(path: Path) -> dict:
    from lightcheck import scenes
    from lightcheck.report import measure as report
    from lightcheck.runs import ablate
    from lightcheck.runs.compare import compare

    scene = scenes.load(path)
    comparison = compare(scene, use_cache=True, repeats=1, name=path.name, scene_path=path)
    lad = ablate.scene_ladder(
        scene, comparison.reference, comparison.reference_info.details, repeats=1, use_cache=True
    )
    cpu, wall = time.process_time(), time.perf_counter()
    fits = report.fit_ladder(scene, comparison, lad.as_dict(), use_cache=False)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    return {
        "scene": path.stem,
        "rungs": [f["name"] for f in fits],
        "stops": [f["stop"] for f in fits],
        "steps": [f["iterations"] for f in fits],
        "resolution": fits[0]["resolution"] if fits else None,
        "cpu_s": cpu,
        "wall_s": wall,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", help="scene files (default: the library, scenes/*.toml)")
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)
    from lightcheck import scenes
    from lightcheck.report import measure as report
    from lightcheck.runs import session

    session.start()
    paths = [Path(p) for p in args.scenes] or scenes.library()
    print(
        f"load {os.getloadavg()[0]:.2f}; the report's fit: about {report.FIT_WIDTH} px wide, "
        f"{report.FIT_ITERATIONS} steps or {report.FIT_BUDGET_S:g} s per rung, {report.FIT_STOPPING}",
        flush=True,
    )
    rows = []
    for p in paths:
        r = measure(p)
        rows.append(r)
        stops = ", ".join(f"{n} {s} ({k})" for n, s, k in zip(r["rungs"], r["stops"], r["steps"])) or "-"
        print(f"{r['scene']:<24} CPU {r['cpu_s']:6.1f} s  wall {r['wall_s']:6.1f} s  {stops}", flush=True)
    fitted = [r for r in rows if r["rungs"]]
    rungs = [s for r in rows for s in r["stops"]]
    if fitted:
        print(
            f"{len(fitted)} of {len(rows)} scenes fitted, {len(rungs)} rungs "
            f"({', '.join(f'{rungs.count(s)} {s}' for s in dict.fromkeys(rungs))}); "
            f"per fitted scene median CPU {statistics.median(r['cpu_s'] for r in fitted):.1f} s, "
            f"wall {statistics.median(r['wall_s'] for r in fitted):.1f} s; "
            f"total CPU {sum(r['cpu_s'] for r in rows):.1f} s, wall {sum(r['wall_s'] for r in rows):.1f} s; "
            f"load {os.getloadavg()[0]:.2f}"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
