"""Is the report's low-resolution fit the full-resolution optimum? (docs/fitting.md, "In the report")

For each library scene and each rung the report fits (``report.measure.rungs_to_fit``: the
costly rungs of the scene's ablation ladder, and classic; ``--rungs all`` for every rung of
``fit.rungs``, or a comma-separated list): fit the rung's parameters the report's way
(``fit.fit_rungs`` at the card's width over ``report.measure.fit_factor``, the reference
box-averaged, the report's stopping rule and caps), render the fitted parameters at the
scene's own resolution, and compare that loss with a fit at the full resolution (``fit.STRICT``,
capped by ``--full-iterations`` / ``--full-budget``; the report's guard applied at the full
size: a fit that looks worse than as given on covered SSIM or FLIP is not taken), both
against the same full-resolution reference (``--spp``):

    recovered = loss as given - loss fitted          (both at the full resolution)
    gap       = (recovered by the full fit - recovered by the low-res optimum)
                / recovered by the full fit

the share of what the full fit recovers that the low-res fit misses (0: the same optimum;
negative: the low-res fit did better than the capped full one). Tolerance: 5%
(``TOLERANCE``). With ``--old``, also the low-res fit without the lights' scale search
(``fit.SCALE_SEARCH = (0,)``: the fit before docs/fitting.md "The lights' scale first"); with
``--previous``, also the report's previous rule and size (:data:`PREVIOUS_STOPPING`); with
``--full-from``, each pair's full fit from an earlier run where its loss as given is the same
(:func:`reused`). CPU
seconds are ``time.process_time`` of the worker doing the fit (a low-res figure includes the
fit's metrics and the ladder's physical render, as in the report).

    python benchmarks/fit_resolution.py [scenes/a.toml ...] [--rungs report|all|a,b]
        [--spp 64] [--jobs 2] [--old] [--previous] [--full-start given|low]
        [--full-from earlier.json] [--json rows.json]
    python benchmarks/fit_resolution.py --rows rows.json --markdown      (print a run again)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

#: The most of the full fit's recovered loss the low-res fit may miss.
TOLERANCE = 0.05
#: A pair whose full fit recovers less than FLOOR of the loss as given, or less than
#: FLOOR_LOSS (the loss is 0 for a perfect image, 1 for black), has nothing to recover: its
#: gap is a ratio of two numbers near 0 and is not judged.
FLOOR = 0.01
FLOOR_LOSS = 1e-3


def judged(r: dict) -> bool:
    """Is this row's gap judged (the full fit recovered at least FLOOR of the loss and FLOOR_LOSS)?"""
    if "loss_full_fit" not in r:
        return False
    recovered = r["loss_given"] - r["loss_full_fit"]
    return recovered >= max(FLOOR * r["loss_given"], FLOOR_LOSS)


#: A row's fields that describe its full fit (what ``--full-from`` takes from an earlier run).
FULL_FIELDS = (
    "full_start",
    "full_steps",
    "full_stop",
    "full_cpu_s",
    "full_kept_given",
    "loss_full_fit_unguarded",
    "loss_full_fit",
)


def reused(row: dict, full_rows: dict | None) -> dict | None:
    """The earlier row of this (scene, rung) whose full fit can stand for this one's: the same
    sizes and the same loss as given (to 1e-9, relative: the same scene, reference and rung),
    with a full fit; else None (fit again)."""
    earlier = (full_rows or {}).get((row["scene"], row["rung"]))
    if not earlier or "loss_full_fit" not in earlier:
        return None
    if earlier.get("full_resolution") != row["full_resolution"]:
        return None
    if abs(earlier["loss_given"] - row["loss_given"]) > 1e-9 * max(1.0, abs(row["loss_given"])):
        return None
    return earlier


def within(r: dict, tag: str = "low") -> bool:
    """Is a judged row's ``tag`` fit within the tolerance of the full fit?"""
    return r[f"{tag}_gap"] <= TOLERANCE


#: The report's rule before the second round of issue 22 (``--previous``; docs/fitting.md "In
#: the report"): 0.1% over 6 steps, twice, at most 128 pixels wide (the smallest whole factor).
PREVIOUS_STOPPING = (1e-3, 6, 1)
PREVIOUS_MAX_WIDTH = 128


def previous_factor(width: int, height: int) -> int:
    """The previous rule's fit factor: the smallest dividing both sides that brings the width
    to at most PREVIOUS_MAX_WIDTH (1: none)."""
    for f in range(max(1, -(-width // PREVIOUS_MAX_WIDTH)), width + 1):
        if width % f == 0 and height % f == 0:
            return f
    return 1


#: The low-resolution fits a row can have: ``low`` the report's rule, ``prev`` the previous
#: rule (``--previous``), ``old`` the report's rule without the lights' scale search (``--old``).
TAGS = ("low", "prev", "old")


def rule(tag: str, width: int, height: int):
    """(fit factor, stopping rule) of a tag's fit of a width x height card."""
    from lightcheck.report import measure as report
    from lightcheck.runs import fit

    if tag == "prev":
        return previous_factor(width, height), fit.Stopping(*PREVIOUS_STOPPING)
    return report.fit_factor(width, height), report.FIT_STOPPING


def _low_fit(small, small_ref, name: str, old: bool, stopping=None) -> tuple[dict, float]:
    """The report's fit of one rung at the small size (``stopping``: a rule other than the
    report's): (its parameters, CPU seconds)."""
    from lightcheck.report import measure as report
    from lightcheck.runs import fit

    search = fit.SCALE_SEARCH
    if old:
        fit.SCALE_SEARCH = (0,)
    try:
        t0 = time.process_time()
        r = fit.fit_rungs(
            small,
            small_ref,
            [name],
            report.FIT_ITERATIONS,
            report.FIT_BUDGET_S,
            hdr_flip=False,
            stopping=stopping or report.FIT_STOPPING,
        )[0]
        return {
            "values": r.fit.values(),
            "steps": r.fit.iterations,
            "stop": r.fit.stop,
            "kept_given": r.fit.kept_given,
        }, time.process_time() - t0
    finally:
        fit.SCALE_SEARCH = search


def _gaps(row: dict, lows, given: float, full_loss: float) -> None:
    """Each low fit's gap in ``row``: (its loss at full size - the full fit's) / what the full
    fit recovers (given - full), 0 where it recovers nothing."""
    recoverable = given - full_loss
    for tag in lows:
        loss = row[f"loss_{tag}_at_full"]
        row[f"{tag}_gap"] = (loss - full_loss) / recoverable if recoverable > 1e-9 else 0.0


def report_rungs(scene, ref, meta) -> list[str]:
    """The rungs the report fits on this scene (against this reference)."""
    from lightcheck.report import measure as report
    from lightcheck.runs import ablate

    lad = ablate.scene_ladder(scene, ref, meta, repeats=1, use_cache=True)
    return report.rungs_to_fit(lad.as_dict())


def measure(
    path: Path,
    rungs: str = "report",
    spp: int = 64,
    full_iterations: int = 1000,
    full_budget: float = 600.0,
    old: bool = False,
    overrides: dict | None = None,
    full_start: str = "given",
    full_rows: dict | None = None,
    previous: bool = False,
) -> list[dict]:
    """The rows of one scene (``overrides``: dotted keys, ``scenes.with_overrides``, e.g. a
    smaller 'full' ``camera.resolution`` for a test; ``full_start``: the full fit from the
    as-given values, or from the low-res optimum, ``"low"``; ``full_rows``: earlier rows by
    (scene, rung), whose full fit is taken instead of fitting again where its loss as given
    is this one's, :func:`reused`; ``previous``: also the previous rule's fit, ``prev``)."""
    from lightcheck import reference, scenes
    from lightcheck.figures import metrics
    from lightcheck.report import measure as report
    from lightcheck.runs import fit, session
    from lightcheck.scenes import stage
    from localmodel.renderer import Renderer

    session.ensure()
    scene = scenes.load(path)
    if overrides:
        scene = scenes.with_overrides(scene, overrides, name=path.stem)
    ref, meta = reference.render_cached(scene, spp)
    width, height = scene.camera.resolution
    f = report.fit_factor(width, height)
    tags = ["low", *(["prev"] if previous else []), *(["old"] if old else [])]
    mask = stage.covered_mask(scene)
    ladder = {name: (s, config) for name, s, config in fit.rungs(scene)}
    if rungs == "report":
        names = report_rungs(scene, ref, meta)
    elif rungs == "all":
        names = list(ladder)
    else:
        names = [n for n in rungs.split(",") if n in ladder]
    out = []
    for name in names:
        s_full, config = ladder[name]
        row: dict = {"scene": path.stem, "rung": name, "low_resolution": [width // f, height // f]}
        row["full_resolution"] = [width, height]
        full_fitter = fit.Fitter(s_full, config, ref, mask)
        given = full_fitter.image_loss(full_fitter.given_image)
        row.update(loss_given=given, full_start=full_start)
        if not full_fitter.parameters:
            out.append(dict(row, stop="nothing to fit"))
            continue
        earlier = reused(row, full_rows)
        lows, images = {}, {}
        for tag in tags:
            tf, stopping = rule(tag, width, height)
            small, small_ref = report.downsized(scene, ref, tf)
            low, cpu = _low_fit(small, small_ref, name, tag == "old", stopping)
            lows[tag] = fit.with_parameters(s_full, full_fitter.parameters, low["values"])
            images[tag] = Renderer(lows[tag], config, full_fitter.spp).render()
            row.update(
                {
                    f"{tag}_steps": low["steps"],
                    f"{tag}_stop": low["stop"],
                    f"{tag}_kept_given": low["kept_given"],
                    f"{tag}_cpu_s": cpu,
                    f"{tag}_resolution": [width // tf, height // tf],
                    f"loss_{tag}_at_full": full_fitter.image_loss(images[tag]),
                }
            )
        if earlier is not None:
            row.update({k: earlier[k] for k in FULL_FIELDS if k in earlier}, full_reused=True)
            full_loss = row["loss_full_fit"]
            _gaps(row, lows, given, full_loss)
            out.append(row)
            continue
        try:
            t0 = time.process_time()
            fitter = full_fitter if full_start == "given" else fit.Fitter(lows["low"], config, ref, mask)
            full = fitter.run(full_iterations, full_budget)
            row.update(full_steps=full.iterations, full_stop=full.stop, full_cpu_s=time.process_time() - t0)
        except fit.FitError as exc:  # nothing to fit: nothing to recover at either size
            out.append(dict(row, stop=str(exc)))
            continue
        full_loss, image = full.loss_fitted, full.image
        if full_start == "low" and row["loss_low_at_full"] < full_loss:
            full_loss, image = row["loss_low_at_full"], images["low"]
        # the report's guard (fit.fit_rungs), at the full size: a fit that looks worse on covered
        # SSIM or FLIP than as given is not taken, however much lower its loss
        given_m = metrics.compare(full_fitter.given_image, ref, hdr_flip=False, mask=mask)
        row["full_kept_given"] = bool(
            fit.worse(metrics.compare(image, ref, hdr_flip=False, mask=mask), given_m)
        )
        row["loss_full_fit_unguarded"] = full_loss
        row["loss_full_fit"] = given if row["full_kept_given"] else full_loss
        full_loss = row["loss_full_fit"]
        _gaps(row, lows, given, full_loss)
        out.append(row)
    return out


def _line(r: dict) -> str:
    head = f"{r['scene']:<22} {r['rung']:<32}"
    if "loss_full_fit" not in r:
        return f"{head} {r.get('stop', '')}"
    given, full = r["loss_given"], r["loss_full_fit"]
    if not judged(r):
        return (
            f"{head} given {given:.4f} | nothing to recover: the full fit recovers {given - full:.2g} "
            f"({(given - full) / given:.1%} of it; {r['full_steps']} {r['full_stop']}, {r['full_cpu_s']:.1f} s CPU)"
        )
    text = (
        f"{head} given {given:.4f} | full {r['full_resolution'][0]}x{r['full_resolution'][1]} "
        f"recovers {given - full:.4f} ({r['full_steps']} {r['full_stop']}, {r['full_cpu_s']:5.1f} s CPU)"
    )
    for tag in TAGS:
        if f"{tag}_gap" in r:
            size = r.get(f"{tag}_resolution", r["low_resolution"])
            text += (
                f" | {tag} {size[0]}x{size[1]} recovers "
                f"{given - r[f'loss_{tag}_at_full']:.4f} gap {r[f'{tag}_gap']:+.1%} "
                f"({r[f'{tag}_steps']} {r[f'{tag}_stop']}{', kept given' if r.get(f'{tag}_kept_given') else ''}, "
                f"{r[f'{tag}_cpu_s']:4.1f} s CPU)"
            )
    return text


#: The Markdown table's column of each tag (:func:`markdown`).
HEADS = {
    "low": "low-res recovers: gap (steps, CPU s)",
    "prev": "the previous rule: gap (steps, CPU s)",
    "old": "before the scale search: gap (steps, CPU s)",
}


def markdown(rows: list[dict]) -> list[str]:
    """The rows as a Markdown table (docs/fitting.md): a column for each tag the rows have."""
    tags = [t for t in TAGS if any(f"{t}_gap" in r for r in rows)]
    head = "| scene | rung | sizes | loss given | full fit recovers (steps, stop, CPU s) |"
    lines = [head + "".join(f" {HEADS[t]} |" for t in tags)]
    lines.append("|" + " --- |" * (5 + len(tags)))
    for r in rows:
        if "loss_full_fit" not in r:
            lines.append(
                f"| {r['scene']} | {r['rung']} | | {r['loss_given']:.4f} | {r.get('stop', '')} |"
                + " |" * len(tags)
            )
            continue
        given, full = r["loss_given"], r["loss_full_fit"]
        sizes = "{}x{} / {}x{}".format(*r["low_resolution"], *r["full_resolution"])
        cells = [r["scene"], r["rung"], sizes, f"{given:.4f}"]
        cells.append(f"{given - full:.4f} ({r['full_steps']}, {r['full_stop']}, {r['full_cpu_s']:.1f})")
        for tag in tags:
            if not judged(r):
                gap = "nothing to recover"
            else:
                g = r[f"{tag}_gap"]
                gap = f"{g:+.1%}" if within(r, tag) else f"**{g:+.1%}**"
            size = r.get(f"{tag}_resolution", r["low_resolution"])
            at = f" at {size[0]}x{size[1]}" if size != r["low_resolution"] else ""
            cells.append(
                f"{given - r[f'loss_{tag}_at_full']:.4f}: {gap} ({r[f'{tag}_steps']}, {r[f'{tag}_cpu_s']:.1f}{at})"
            )
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _work(args: tuple) -> list[dict]:
    return measure(*args)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", help="scene files (default: the library, scenes/*.toml)")
    parser.add_argument("--rungs", default="report", help="report (default), all, or comma-separated names")
    parser.add_argument("--spp", type=int, default=64, help="the reference's spp (default 64)")
    parser.add_argument("--full-iterations", type=int, default=1000)
    parser.add_argument("--full-budget", type=float, default=600.0)
    parser.add_argument(
        "--full-start",
        choices=("given", "low"),
        default="given",
        help="the full fit from the as-given values (default) or from the low-res optimum (cheaper: "
        "then it says whether a full-res fit improves on the low-res answer)",
    )
    parser.add_argument("--old", action="store_true", help="also the low-res fit without the scale search")
    parser.add_argument(
        "--previous",
        action="store_true",
        help="also the report's previous fit rule (PREVIOUS_STOPPING, size)",
    )
    parser.add_argument(
        "--full-from",
        help="an earlier run's rows (--json): take a pair's full fit from there where its loss as given "
        "is the same, instead of fitting again (the full fits are most of the cost)",
    )
    parser.add_argument("--jobs", type=int, default=1, help="scenes measured at once (default 1)")
    parser.add_argument("--json", help="write the rows here")
    parser.add_argument("--markdown", action="store_true", help="with --rows: also a Markdown table")
    parser.add_argument("--rows", help="print the lines and summary of rows a --json run wrote (no fits)")
    args = parser.parse_args(argv)
    from lightcheck import scenes

    if args.rows:
        rows = json.loads(Path(args.rows).read_text())
        for r in rows:
            print(_line(r))
        report_rows(rows)
        if args.markdown:
            print("\n".join(markdown(rows)))
        return 0

    paths = [Path(p) for p in args.scenes] or scenes.library()
    print(f"load {os.getloadavg()[0]:.2f}; {len(paths)} scenes, tolerance {TOLERANCE:.0%}", flush=True)
    full_rows = (
        {(r["scene"], r["rung"]): r for r in json.loads(Path(args.full_from).read_text())}
        if args.full_from
        else None
    )
    tasks = [
        (
            p,
            args.rungs,
            args.spp,
            args.full_iterations,
            args.full_budget,
            args.old,
            None,
            args.full_start,
            full_rows,
            args.previous,
        )
        for p in paths
    ]
    rows: list[dict] = []
    if args.jobs > 1:
        import multiprocessing

        with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            for done in as_completed([pool.submit(_work, t) for t in tasks]):
                scene_rows = done.result()
                rows += scene_rows
                for r in scene_rows:
                    print(_line(r), flush=True)
    else:
        for t in tasks:
            scene_rows = measure(*t)
            rows += scene_rows
            for r in scene_rows:
                print(_line(r), flush=True)
    order = {p.stem: i for i, p in enumerate(paths)}
    rows.sort(key=lambda r: order[r["scene"]])
    report_rows(rows)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


def report_rows(rows: list[dict]) -> None:
    """The summary lines of measured rows."""
    for tag in TAGS:
        measured = [r for r in rows if f"{tag}_gap" in r and judged(r)]
        if measured:
            worst = max(measured, key=lambda r: r[f"{tag}_gap"])
            outside = [r for r in measured if not within(r, tag)]
            print(
                f"{tag}: worst gap {worst[f'{tag}_gap']:+.1%} ({worst['scene']}, {worst['rung']}); "
                f"{len(outside)} of {len(measured)} judged pairs outside {TOLERANCE:.0%} "
                f"({len(rows) - len(measured)} with nothing to recover); low-res CPU "
                f"{sum(r[f'{tag}_cpu_s'] for r in rows if f'{tag}_cpu_s' in r):.1f} s in all",
                flush=True,
            )
    full = [r for r in rows if "full_cpu_s" in r]
    print(f"full-res CPU {sum(r['full_cpu_s'] for r in full):.1f} s in all; load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    raise SystemExit(main())
