"""What the fits add to a cold ``lightcheck report``: per library scene, the report's fit phase
(``report.measure.fit_ladder``, the rungs the report fits, its resolution, stopping rule and
caps) timed cold (no fits cache: ``use_cache=False``), in CPU seconds (``time.process_time``,
every thread of this process) and wall seconds, with the rungs and why each stopped; then the
medians and totals (docs/fitting.md "In the report", docs/benchmarks.md); with ``--table``,
the library table of issue 22 from those fits: per approximation, its cost against the
physical rung (dSSIM, dFLIP over the covered pixels, at the fit's size) as given and fitted,
and the share the fit recovers (:func:`reading`: mostly tuning, part tuning or structural).

What it needs and does not time: each scene's reference and ablation ladder (the rungs to fit
are the costly ones), as the report makes them, from the cache where present. Dr.Jit's
kernel cache (~/.drjit) is left as it is: a first run on a fresh machine compiles more.

    python benchmarks/fit_cost.py [scenes/a.toml ...] [--previous] [--json rows.json]
    python benchmarks/fit_cost.py --table rows.json      (the table of a run again, no fits)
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
        "physical": physical_at_fit_size(scene, comparison.reference) if fits else None,
        "scene": path.stem,
        "rungs": [f["name"] for f in fits],
        "stops": [f["stop"] for f in fits],
        "steps": [f["iterations"] for f in fits],
        "resolution": fits[0]["resolution"] if fits else None,
        "fits": [
            {k: f[k] for k in ("name", "stop", "iterations", "kept_given")}
            | {"as_given": {k: f["as_given"][k] for k in ("ssim", "flip")}}
            | {"fitted": {k: f["fitted"][k] for k in ("ssim", "flip")}}
            for f in fits
        ],
        "cpu_s": cpu,
        "wall_s": wall,
    }


#: A rung is mostly tuning where the fit recovers more than half of its cost as given (in
#: dSSIM and in dFLIP alike), structural where it recovers under a tenth of it (in both),
#: part tuning between (docs/fitting.md "The library table").
TUNING, STRUCTURAL = 0.5, 0.1


def reading(recovered_ssim: float, recovered_flip: float) -> str:
    """The reading of a share of the error recovered in 1 - SSIM and in FLIP."""
    if min(recovered_ssim, recovered_flip) > TUNING:
        return "mostly tuning"
    if max(recovered_ssim, recovered_flip) < STRUCTURAL:
        return "structural"
    return "part tuning"


def table(rows: list[dict]) -> list[str]:
    """Per approximation (rung), over the scenes whose report fits it: its mean cost against
    the physical rung as given (dSSIM, dFLIP: ``teaching.costs``, all at the fit's size) as
    given and fitted (the structural cost), the share the fit recovers (tuning) and the
    reading (Markdown). Also the mean error against the reference, as given and fitted."""
    by: dict[str, list[dict]] = {}
    for r in rows:
        for f in r.get("fits", []):
            by.setdefault(f["name"], []).append(dict(f, physical=r.get("physical")))
    lines = [
        "| approximation | scenes | dSSIM as given | fitted (structural) | tuning | dFLIP as given "
        "| fitted (structural) | tuning | 1 - SSIM, FLIP as given -> fitted | capped | reading |",
        "|" + " --- |" * 11,
    ]

    def mean(xs):
        return statistics.fmean(xs) if xs else 0.0

    def share(given, fitted):
        return (given - fitted) / given if given > 0 else 0.0

    def cost(f, which):
        p = f["physical"] or {"ssim": 1.0, "flip": 0.0}
        return p["ssim"] - f[which]["ssim"], f[which]["flip"] - p["flip"]

    rows_out = []
    for name, fits in by.items():
        s_given = mean([cost(f, "as_given")[0] for f in fits])
        s_fit = mean([cost(f, "fitted")[0] for f in fits])
        f_given = mean([cost(f, "as_given")[1] for f in fits])
        f_fit = mean([cost(f, "fitted")[1] for f in fits])
        rs, rf = share(s_given, s_fit), share(f_given, f_fit)
        errors = "{:.3f}, {:.3f} -> {:.3f}, {:.3f}".format(
            mean([1 - f["as_given"]["ssim"] for f in fits]),
            mean([f["as_given"]["flip"] for f in fits]),
            mean([1 - f["fitted"]["ssim"] for f in fits]),
            mean([f["fitted"]["flip"] for f in fits]),
        )
        capped = sum(f["stop"] in ("step cap", "time cap") for f in fits)
        rows_out.append(
            (
                -f_given,
                f"| {name} | {len(fits)} | {s_given:+.3f} | {s_fit:+.3f} | {rs:.0%} | {f_given:+.3f} | {f_fit:+.3f} "
                f"| {rf:.0%} | {errors} | {capped} | {reading(rs, rf)} |",
            )
        )
    return lines + [line for _, line in sorted(rows_out)]


def scene_table(rows: list[dict], rung: str = "classic") -> list[str]:
    """Per scene, one rung's covered SSIM and FLIP as given and fitted, steps, stop and the
    reading of the share of its cost against the physical rung the fit recovers (Markdown)."""
    lines = [
        f"| scene | fit size | {rung}: SSIM as given -> fitted | FLIP as given -> fitted | steps, stop | reading |",
        "|" + " --- |" * 6,
    ]
    for r in rows:
        for f in r.get("fits", []):
            if f["name"] != rung:
                continue
            g, t = f["as_given"], f["fitted"]
            p = r.get("physical") or {"ssim": 1.0, "flip": 0.0}  # the cost's base (table)
            e, fl = p["ssim"] - g["ssim"], g["flip"] - p["flip"]
            rs = (t["ssim"] - g["ssim"]) / e if e > 0 else 0.0
            rf = (g["flip"] - t["flip"]) / fl if fl > 0 else 0.0
            size = "{}x{}".format(*r["resolution"])
            what = "as given kept" if f["kept_given"] else reading(rs, rf)
            lines.append(
                f"| {r['scene']} | {size} | {g['ssim']:.3f} -> {t['ssim']:.3f} | {fl:.3f} -> {t['flip']:.3f} "
                f"| {f['iterations']}, {f['stop']} | {what} |"
            )
    return lines


def physical_at_fit_size(scene, ref) -> dict:
    """The physical rung's covered SSIM and FLIP as given at the report's fit size (the fits'
    figures are at that size; the card's ladder is at the full one): the base of a rung's
    cost in :func:`table`. Not timed."""
    from lightcheck.figures import metrics
    from lightcheck.report import measure as report
    from lightcheck.runs import fit
    from lightcheck.scenes import stage

    small, small_ref = report.downsized(scene, ref, report.fit_factor(*scene.camera.resolution))
    name, s, config = fit.rungs(small)[0]
    assert name == "physical", name
    mask = stage.covered_mask(small)
    image = fit.Fitter(s, config, small_ref, mask).given_image
    h = metrics.compare(image, small_ref, hdr_flip=False, mask=mask).headline
    return {"ssim": h.ssim, "flip": h.flip}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", help="scene files (default: the library, scenes/*.toml)")
    parser.add_argument("--json", help="write the rows here")
    parser.add_argument("--table", help="print the library table of a run's rows (--json) and stop")
    parser.add_argument(
        "--previous",
        action="store_true",
        help="the report's previous fit rule and size (benchmarks/fit_resolution.py PREVIOUS_STOPPING)",
    )
    args = parser.parse_args(argv)
    if args.table:
        rows = json.loads(Path(args.table).read_text())
        print("\n".join([*table(rows), "", *scene_table(rows)]))
        return 0
    from lightcheck import scenes
    from lightcheck.report import measure as report
    from lightcheck.runs import session

    session.start()
    if args.previous:
        from benchmarks import fit_resolution
        from lightcheck.runs import fit

        report.FIT_STOPPING = fit.Stopping(*fit_resolution.PREVIOUS_STOPPING)
        report.fit_factor = fit_resolution.previous_factor
    paths = [Path(p) for p in args.scenes] or scenes.library()
    print(
        f"load {os.getloadavg()[0]:.2f}; the report's fit: "
        + (
            "the previous rule, at most 128 px wide, "
            if args.previous
            else f"about {report.FIT_WIDTH} px wide, "
        )
        + f"{report.FIT_ITERATIONS} steps or {report.FIT_BUDGET_S:g} s per rung, {report.FIT_STOPPING}",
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
    print("\n".join([*table(rows), "", *scene_table(rows)]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
