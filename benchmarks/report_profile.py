"""Profile ``lightcheck report``: a cold run (a fresh empty cache) and a warm one (the same cache).

    python benchmarks/report_profile.py                      # the whole library (make report)
    python benchmarks/report_profile.py scenes/a.toml --resolution 64x48

Each run is a subprocess ``lightcheck report --quiet``; its wall time, its CPU time
(user + sys of the child, ``resource.getrusage(RUSAGE_CHILDREN)``) and the load
average before and after are printed with the per-phase totals that report.json
records (``timing.this_run.phases_ms``: compare, ablation, sweep, images, the
measurement cache (card_store: scenes stored, card_cache: scenes taken from it), html),
each as wall and CPU seconds (``<phase>_ms_cpu``: the report process's CPU time in the
phase, Dr.Jit's threads included), then each scene's CPU seconds by phase, the costliest
first. The CPU time of the child includes its pool's workers (``lightcheck report`` fits
and draws the measured scenes in two worker processes beside the renders: the fit and images
phases' CPU is the workers'). On a shared machine the wall time depends on the load; the CPU
time much less.
Dr.Jit's kernel cache (``~/.drjit``) is left as it is. ``--cold-only``: no warm run;
``--keep DIR``: keep the cold run's report folder (and cache) in DIR.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PHASES = (
    "compare_ms",
    "glsl_ms",
    "ablation_ms",
    "fit_ms",
    "sweep_ms",
    "images_ms",
    "card_store_ms",
    "card_cache_ms",
    "html_ms",
)
SCENE_PHASES = ("compare_ms", "glsl_ms", "ablation_ms", "fit_ms", "sweep_ms", "images_ms")


def run_once(args: list[str], cache: Path, out: Path) -> dict:
    env = dict(os.environ, LIGHTCHECK_CACHE=str(cache))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "lightcheck.cli", "report", "--quiet", "--out", str(out), *args],
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):
        raise SystemExit(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "failed")
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    run = report["timing"]["this_run"]
    return {
        "wall_s": wall,
        "user_s": after.ru_utime - before.ru_utime,
        "sys_s": after.ru_stime - before.ru_stime,
        "load": (load_before, os.getloadavg()[0]),
        "cache": run["cache"],
        "phases_s": {k: run["phases_ms"].get(k, 0.0) / 1e3 for k in PHASES},
        "phases_cpu_s": {k: run["phases_ms"].get(k + "_cpu", 0.0) / 1e3 for k in PHASES},
        "scenes": run["scenes"],
        "per_scene_cpu_s": {
            e["id"]: {k: e["timing_ms"].get(k + "_cpu", 0.0) / 1e3 for k in (*SCENE_PHASES, "total_ms")}
            for e in report["scenes"]
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--resolution")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--cold-only", action="store_true")
    parser.add_argument("--keep")
    ns = parser.parse_args()
    args = list(ns.scenes) + (["--resolution", ns.resolution] if ns.resolution else [])
    with tempfile.TemporaryDirectory(prefix="lightcheck-profile-") as tmp:
        base = Path(ns.keep) if ns.keep else Path(tmp)
        cache, out = base / "cache", base / "report"
        runs = {"cold": run_once(args, cache, out)}
        if not ns.cold_only:
            runs["warm"] = run_once(args, cache, out)
    if ns.json:
        print(json.dumps(runs, indent=1))
        return
    print(
        f"{'run':6s} {'wall s':>8s} {'user+sys s':>11s} {'load':>11s}  "
        + " ".join(f"{p.removesuffix('_ms'):>9s}" for p in PHASES)
    )
    for name, r in runs.items():
        print(
            f"{name:6s} {r['wall_s']:8.1f} {r['user_s'] + r['sys_s']:11.1f} "
            f"{r['load'][0]:5.1f}-{r['load'][1]:<5.1f}  "
            + " ".join(f"{r['phases_s'][p]:9.1f}" for p in PHASES)
        )
        print(
            f"{'  CPU':6s} {'':8s} {'':11s} {'':11s}  "
            + " ".join(f"{r['phases_cpu_s'][p]:9.1f}" for p in PHASES)
        )
    cold = runs["cold"]["per_scene_cpu_s"]
    print("\ncold, CPU s per scene: " + " ".join(f"{p.removesuffix('_ms'):>8s}" for p in SCENE_PHASES))
    for sid, t in sorted(cold.items(), key=lambda kv: -kv[1]["total_ms"]):
        print(f"  {sid:26s} {t['total_ms']:7.1f} " + " ".join(f"{t[p]:8.1f}" for p in SCENE_PHASES))


if __name__ == "__main__":
    main()
