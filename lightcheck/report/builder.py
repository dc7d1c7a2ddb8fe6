"""``lightcheck report``: the whole comparison, per scene and across the library, in one folder.

For each scene :func:`lightcheck.report.measure.measure_scene` measures the
comparison (the scene's own local model against its cached reference), the
ablation ladder and the accuracy-vs-time sweep, unless the measurement cache
(:mod:`lightcheck.report.cards_cache`) holds the scene unchanged; this module presents them:
the cards of ``index.html``, ``report.json`` (every figure; each scene's
``comparison`` is :meth:`lightcheck.result.Comparison.as_dict`) and
``scenes/<id>/`` with the PNGs. The folder is built in a hidden sibling and
moved into place at the end, so an interrupted run leaves the previous
report whole.
"""

from __future__ import annotations

import datetime
import importlib.metadata as md
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from lightcheck import scenes

from .. import ablate, metrics, renderers, session, storage
from ..compare import noise_line
from ..result import json_safe
from . import atomic, cards, cards_cache, charts, glsl_column, html, shards, teaching, viewer
from .measure import SceneMeasurement, measure_scene
from .shards import Shard

#: How many earlier runs' timings report.json keeps (see ``timing.runs``).
RUN_HISTORY = 10


# -- progress ------------------------------------------------------------------

def _bars(progress: bool):
    """tqdm factory; quiet when ``progress`` is off or stderr is not a terminal."""
    enabled = bool(progress) and hasattr(sys.stderr, "isatty") and sys.stderr.isatty()

    def bar(**kwargs):
        return tqdm(disable=not enabled, file=sys.stderr, dynamic_ncols=True, **kwargs)
    return bar


# -- JSON ----------------------------------------------------------------------

def _previous_runs(out_dir: Path) -> list[dict]:
    try:
        old = json.loads((out_dir / "report.json").read_text(encoding="utf-8"))
        runs = old.get("timing", {}).get("runs", [])
        return [r for r in runs if isinstance(r, dict)][-(RUN_HISTORY - 1):]
    except (OSError, ValueError, AttributeError):
        return []


# -- one scene -----------------------------------------------------------------

def _config_text(scene) -> str:
    local = scene.local.model_dump(exclude_none=True)
    preset = local.pop("preset", "classic")
    extra = ", ".join(f"{k} = {v}" for k, v in local.items())
    return f"{preset} preset" + (f"; {extra}" if extra else "")


def _display_path(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


MISTAKES_HINT = ("Each rung starts from the <code>classic</code> preset (the lecture as taught, "
                 "the maths done right) and makes one mistake the lecture warns about; "
                 "<code>naive</code> makes all of them. \u0394SSIM and \u0394FLIP are against "
                 "the classic rung: positive is worse. The mistakes are measured on the display "
                 "figures (SSIM, FLIP, energy); HDR-FLIP, which costs more than all of them "
                 "together, is kept for the approximations, where light above white matters.")


def _ablation_rows(lad: dict) -> list[dict]:
    rows = []
    base = next(r for r in lad["rungs"] if r.get("kind") == "baseline")  # physical or classic
    for r in lad["rungs"]:
        kind = r.get("kind", "switch")  # baseline | switch | extension | total
        ds, df = r.get("ssim_cost", 0.0), r.get("flip_cost", 0.0)
        dh = teaching.costs(r, base)["hdr_flip"]
        fig = teaching.headline(r)  # over the covered pixels
        rows.append({
            "name": r["name"], "what": r["what"], "kind": kind,
            "ssim": cards.fmt(fig["ssim"]), "flip": cards.fmt(fig["flip"]),
            "hdr_flip": cards.fmt(fig.get("hdr_flip")),
            "dhdr_flip": "" if kind == "baseline" else cards.fmt(dh, "{:+.4f}"),
            "hdr_flip_class": "" if kind == "baseline" or dh is None else (
                "worse" if dh > 5e-5 else "better" if dh < -5e-5 else ""),
            "dssim": "" if kind == "baseline" else cards.fmt(ds, "{:+.4f}"),
            "dflip": "" if kind == "baseline" else cards.fmt(df, "{:+.4f}"),
            "ssim_class": "" if kind == "baseline" else ("worse" if ds > 5e-5 else "better" if ds < -5e-5 else ""),
            "flip_class": "" if kind == "baseline" else ("worse" if df > 5e-5 else "better" if df < -5e-5 else ""),
            "relmse": cards.fmt(fig["relmse"], "{:.3g}"), "energy": cards.fmt(fig["energy_ratio"], "{:.3f}"),
            "warm": cards.fmt_ms(r["warm_ms"]),
        })
    return rows


def _floor_words(floor) -> str:
    """What the sweep's noise floor is: the reference's halves, or renders with other seeds."""
    if floor is None:
        return "no noise floor"
    if floor.seeds == 1:
        return f"the reference's two independent halves, {floor.spp} spp each"
    return f"{floor.seeds} renders at the reference's {floor.spp} spp with other seeds"


def _accuracy_sentence(match: dict, points: list, integrator: str) -> str:
    mc = [p for p in points if p.family == "monte carlo"]
    floor_point = next((p for p in points if p.family == "noise floor"), None)
    top = max((p.spp for p in mc), default=0)
    best = (f"The best local model ({match['local']}, {cards.fmt_ms(match['local_ms'])}) is at "
            f"1 \u2212 SSIM = {cards.fmt(match['local_ssim_error'], '{:.4f}')} (covered pixels).")
    floor = (f" The noise floor ({_floor_words(floor_point)}) is "
             f"{cards.fmt(match.get('noise_floor'), '{:.4f}')}; each Monte Carlo point is "
             f"{match.get('read_from', 'a mean over seeds')}, its bar the smallest and largest.")
    if match["monte_carlo_spp"] is None:
        why = ("it is below the noise floor, so no count can be said to match it"
               if match.get("below_noise_floor") else "no count of the ladder reaches it")
        return (best + f" No Monte Carlo render ({integrator}, powers of two up to {top} spp, "
                f"where the curve has flattened) is as close on average: {why}." + floor)
    ratio = match["interpolated_ms"] / max(match["local_ms"], 1e-9)
    return (best + f" Monte Carlo ({integrator}) is as close on average at about "
            f"{match['interpolated_spp']:.0f} spp and {cards.fmt_ms(match['interpolated_ms'])} "
            f"(read from the mean curve; the first count of the ladder there: "
            f"{match['monte_carlo_spp']} spp, {cards.fmt_ms(match['monte_carlo_ms'])}; the ladder "
            f"stops there), {ratio:,.0f}\u00d7 the local model's time." + floor)


def _noise_entry(meta: dict) -> dict | None:
    """report.json's summary of the reference's noise figure (None: delta lights, no noise).

    ``within_target``: the halves met the target; otherwise ``capped`` says the
    budget stopped the loop, and ``line`` states the cap with the figure reached.
    """
    noise = meta.get("noise")
    if not noise:
        return None
    target = noise.get("target")
    return {"line": noise_line(meta), "ssim_error": noise["ssim_error"], "spp": noise["spp"],
            "target": target, "capped": bool(noise.get("capped")),
            "within_target": target is not None and noise["ssim_error"] <= target,
            "local_error": noise.get("local_error")}


def _scene(m: SceneMeasurement, folder: Path, card_id: str) -> tuple[dict, dict, float]:
    """Present one measured scene: (card for the template, entry for report.json, ms spent)."""
    start = time.perf_counter()
    rel = f"scenes/{card_id}"
    (folder / rel).mkdir(parents=True, exist_ok=True)
    scene, comparison = m.scene, m.comparison
    meta = comparison.reference_info.details
    max_spp = int(meta["spp"])
    lad_dict = m.ladder.as_dict()
    charts.ablation_chart(lad_dict["rungs"], folder / rel / "ablation.png",
                          f"{scene.title}: cost of each approximation vs the physical preset")
    match = m.match
    charts.accuracy_chart(m.points, folder / rel / "accuracy.png", f"{scene.title}: accuracy against time",
                          match)
    reference_warm_ms = m.reference_warm_ms
    extra = {
        "file": _display_path(m.path),
        "config": _config_text(scene),
        "reference_warm": (f"{cards.fmt_ms(reference_warm_ms)} at {m.reference_warm_spp} spp"
                           if reference_warm_ms else None),
        "reference_noise": (noise_line(meta) or "").replace("1 - SSIM", "1 \u2212 SSIM") or None,
        "ablation": {"rows": _ablation_rows(lad_dict), "chart": f"{rel}/ablation.png",
                     "left_out": lad_dict["left_out"]},
        "ladders": [viewer.ladder_strip(m.ladder, folder / rel, rel)],  # rung pictures
        "leftover": lad_dict.get("leftover", []),
        "accuracy": {"plot": f"{rel}/accuracy.png",
                     "sentence": _accuracy_sentence(match, m.points, meta["integrator"]),
                     "cached": m.monte_carlo["cached"], "measured": m.monte_carlo["measured"]},
    }
    mistakes = m.ladder.mistakes
    if mistakes is not None:
        mist_dict = lad_dict["mistakes"]
        charts.ablation_chart(mist_dict["rungs"], folder / rel / "mistakes.png",
                              f"{scene.title}: cost of each mistake vs the classic preset")
        extra["mistakes"] = {
            "title": "What each mistake the lecture warns about costs here",
            "hint": MISTAKES_HINT, "rows": _ablation_rows(mist_dict),
            "chart": f"{rel}/mistakes.png", "left_out": mist_dict["left_out"]}
        extra["ladders"].append(viewer.ladder_strip(mistakes, folder / rel, rel))
    if m.glsl is not None:  # the GLSL column (docs/glsl.md): figures, times, a thumbnail
        extra["glsl"], glsl_strip = glsl_column.column(m.glsl, folder / rel, rel)
        extra["ladders"].insert(0, glsl_strip)
    card = cards.card(comparison, folder, rel, card_id=card_id, extra=extra)
    entry = {
        "id": card_id,
        "file": _display_path(m.path),
        "title": scene.title,
        "description": scene.description,
        "status": card["status"],
        "local_config": _config_text(scene),
        "comparison": comparison.as_dict(),
        "reference_warm_ms": reference_warm_ms,
        "reference_noise": _noise_entry(meta),
        "ablation": {**lad_dict, "costs": ("ssim_cost, flip_cost: against the physical rung, "
                                           "over the covered pixels (each rung's covered block)")},
        "accuracy": {"points": [p.as_dict() for p in m.points], "matching_cost": match,
                     "monte_carlo": {"integrator": meta["integrator"], "max_spp": max_spp,
                                     **m.monte_carlo}},
        "images": {**card["images"], "ablation": f"{rel}/ablation.png",
                   "accuracy": f"{rel}/accuracy.png"},
        "image_scales": {"diff": {"vmin": 0.0, "vmax": card["diff_vmax_value"],
                                  "cmap": "magma", "pipeline": "linear"},
                         "ssim": {"vmin": 0.0, "vmax": 1.0, "cmap": "magma", "shows": "1 - SSIM"},
                         "flip": {"vmin": 0.0, "vmax": 1.0, "cmap": "magma", "shows": "LDR-FLIP"}},
        "timing_ms": dict(m.times),
    }
    if m.glsl is not None:
        entry["glsl"] = m.glsl.as_dict()
    worst = max((r for r in lad_dict["rungs"] if r["name"] not in ("physical", "classic", "+ shadow rays")),
                key=lambda r: r["flip_cost"], default=None)
    figures = comparison.metrics.headline  # over the covered pixels
    card["summary"] = {
        "ssim": cards.fmt(figures.ssim), "flip": cards.fmt(figures.flip),
        "energy": cards.fmt(figures.energy_ratio, "{:.3f}"),
        "worst": (f"{worst['name']} (\u0394FLIP {worst['flip_cost']:+.3f})"
                  if worst and worst["flip_cost"] > 0 else "\u2014"),
        "match": (f"~{match['interpolated_spp']:.0f} spp, {cards.fmt_ms(match['interpolated_ms'])}"
                  if match["monte_carlo_spp"] else
                  "below the noise floor" if match.get("below_noise_floor") else "not reached"),
    }
    card["checks_by_metric"] = {c["metric"]: c for c in card["checks"]}
    return card, entry, (time.perf_counter() - start) * 1e3


# -- the whole report ----------------------------------------------------------

def _teaching_cards(approx: list[dict]) -> list[dict]:
    out = []
    for a in approx:
        c = dict(a)
        c["figures"] = [{"key": key, "label": label, "sees": sees, "misses": misses,
                         "mean": cards.fmt(a[f"mean_{key}_cost"], "{:+.4f}"),
                         "worst": cards.fmt(a[f"max_{key}_cost"], "{:+.4f}"),
                         "scene": a[f"max_{key}_scene"], "scene_id": a[f"max_{key}_scene_id"]}
                        for key, label, sees, misses in teaching.COST_FIGURES]
        out.append(c)
    return out


#: How report.html labels the entries of ``metrics.flip_settings()``.
FLIP_LABELS = {
    "flip_evaluator_version": "flip-evaluator", "parameters_passed": "parameters passed",
    "ppd": "pixels per degree", "ppd_meaning": "viewing condition", "ldr_input": "LDR input",
    "hdr_input": "HDR input", "hdr_tonemapper": "HDR tone mapper",
    "hdr_exposures": "HDR exposures", "error_map": "error map",
}


def _flip_rows(settings: dict) -> list[tuple[str, str]]:
    rows = []
    for key, value in settings.items():
        if isinstance(value, float):
            value = f"{value:.2f}"
        elif isinstance(value, dict):
            value = ", ".join(f"{k}={v}" for k, v in value.items()) or "none (flip-evaluator's defaults)"
        rows.append((FLIP_LABELS.get(key, key.replace("_", " ")), str(value)))
    return rows


def _versions() -> dict:
    out = {}
    for dist in ("lightcheck", "mitsuba", "drjit", "flip-evaluator", "scikit-image"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = None
    return out


@dataclass(frozen=True)
class Summary:
    """What a report run produced, for the CLI to print (the same figures as ``report.json``)."""
    index: Path
    scenes: int
    failed: list
    passed: list
    no_thresholds: list
    total_ms: float
    cache: str          # "cold" | "warm" | "mixed"


def _load(paths, resolution) -> list[tuple[Path, object]]:
    """Every scene file loaded and validated (and resized) before anything renders."""
    loaded = []
    for path in paths:
        scene = scenes.load(path)
        if resolution is not None:
            scene = scenes.with_overrides(scene, {"camera.resolution": [int(v) for v in resolution]},
                                          name=path.name)
        loaded.append((path, scene))
    return loaded


def _card_ids(paths) -> list[str]:
    """One card id per scene file, over the whole list (a shard's ids are a single run's)."""
    taken: set[str] = set()
    return [cards.slug(Path(p).stem, taken) for p in paths]


def _measure_one(path, scene, card_id, folder: Path, bar, *, repeats: int, use_cache: bool,
                 with_glsl: bool) -> tuple[dict, dict, dict]:
    """Measure and present one scene: (card, report.json entry, its phase times in ms)."""
    steps = bar(total=1 + len(ablate.SWITCHES) + 3, desc=f"  {path.stem}", leave=False, unit="step")
    try:
        measured = measure_scene(path, scene, repeats=repeats, use_cache=use_cache, steps=steps,
                                 glsl=with_glsl)
        steps.set_postfix_str("images")
        card, entry, images_ms = _scene(measured, folder, card_id)
        steps.update(1)
    finally:
        steps.close()
    entry["local_renders"] = measured.renders  # moved into timing_ms by the caller
    return card, entry, dict(measured.times, images_ms=images_ms)


def _from_cache(cached: cards_cache.Cached, path: Path, k: str) -> tuple[dict, dict]:
    """A cached scene's card and entry, marked as taken from the cache in this run.

    Where the files are (``file``, ``scene_file``) is this run's; the reference and the
    Monte Carlo points count as cached (nothing was rendered); ``measured`` says when, where
    and in how long the scene was measured.
    """
    card, entry = cached.card, cached.entry
    card["file"] = entry["file"] = _display_path(path)
    for comparison in (entry.get("comparison"), entry.get("glsl")):
        if comparison is not None:
            comparison["scene_file"] = str(path)
            if comparison.get("reference"):
                comparison["reference"]["cached"] = True
    entry["accuracy"]["monte_carlo"]["cached"] = True
    if card.get("reference"):
        card["reference"]["cached"] = True
    if card.get("accuracy"):
        card["accuracy"]["cached"] = True
    entry["measured"] = {**cached.measured, "from_cache": True, "key": k,
                         "timing_ms": entry.get("timing_ms")}
    card["measured"] = _measured_line(entry["measured"])
    return card, entry


def _measured_line(measured: dict) -> dict:
    """The card's ``measured`` fact: in this run, or when (and where) the cached card was."""
    at = str(measured.get("at", ""))
    return {"from_cache": bool(measured.get("from_cache")), "at": at.replace("T", " ")[:16],
            "host": measured.get("host")}


def _store(k, card_id: str, card: dict, entry: dict, folder: Path) -> float:
    """Put a measured scene into the measurement cache; returns the ms it took."""
    start = time.perf_counter()
    cards_cache.store(k, card_id, card, entry, entry["measured"], folder / "scenes" / card_id)
    return (time.perf_counter() - start) * 1e3


def _measure_all(loaded, ids, folder: Path, bar, *, repeats: int, use_cache: bool, wants_glsl,
                 variant: str, resolution):
    """Measure and present every scene of ``loaded``: (cards, report.json entries, phase totals).

    With ``use_cache``, a scene whose measurement cache entry (:mod:`.cards_cache`) is whole
    is taken from there; every other one is measured and then stored.
    """
    card_list, entries, phase_totals = [], [], {}
    with bar(total=len(loaded), desc="report", unit="scene") as outer:
        for (path, scene), card_id, with_glsl in zip(loaded, ids, wants_glsl):
            outer.set_postfix_str(path.name)
            start = time.perf_counter()
            options = cards_cache.Options(variant, repeats, tuple(resolution) if resolution else None,
                                          with_glsl)
            k = cards_cache.key(scene, path, card_id, options) if use_cache else None
            cached = cards_cache.take(k, card_id, folder / "scenes" / card_id) if k else None
            if cached is not None:
                card, entry = _from_cache(cached, path, k)
                times = {"card_cache_ms": (time.perf_counter() - start) * 1e3}
                renders = {"rendered": 0, "reused": 0}
            else:
                card, entry, times = _measure_one(path, scene, card_id, folder, bar, repeats=repeats,
                                                  use_cache=use_cache, with_glsl=with_glsl)
                renders = entry.pop("local_renders")
                entry["measured"] = {**cards_cache.measured_now(), "from_cache": False}
                card["measured"] = _measured_line(entry["measured"])
            entry["timing_ms"] = dict(times, total_ms=(time.perf_counter() - start) * 1e3,
                                      local_renders=renders)
            if cached is None and use_cache and entry["comparison"]["reference"].get("key") == \
                    cards_cache.reference_key(scene, variant):
                k = cards_cache.key(scene, path, card_id, options)  # the reference is cached now
                if k is not None:
                    entry["measured"]["key"] = k
                    times["card_store_ms"] = _store(k, card_id, card, entry, folder)
                    entry["timing_ms"]["card_store_ms"] = times["card_store_ms"]
            for name, v in times.items():
                phase_totals[name] = phase_totals.get(name, 0.0) + v
            card_list.append(card)
            entries.append(entry)
            outer.update(1)
    return card_list, entries, phase_totals


def _cache_state(entries) -> tuple[str, int, int]:
    """(state, references rendered, scenes from the measurement cache) of a run's entries.

    cold: every reference rendered and nothing from the measurement cache; warm: every
    scene from the measurement cache; mixed: anything between (e.g. references read from
    their cache, scenes measured).
    """
    rendered = sum(not e["comparison"]["reference"].get("cached") for e in entries)
    from_cache = sum(bool((e.get("measured") or {}).get("from_cache")) for e in entries)
    state = ("warm" if from_cache == len(entries) else
             "cold" if rendered == len(entries) and not from_cache else "mixed")
    return state, rendered, from_cache


def _write_page(folder: Path, card_list, entries, phase_totals, *, started, run_start, variant,
                resolution, from_library: bool, previous: list, marks: dict):
    """The library chart, ``index.html`` and ``report.json`` of measured scenes.

    ``marks``: extra top-level keys of report.json (``shard``, ``merged_from``) and of
    this run's timing (``timing_run``). Returns (scenes by status, total ms, cache state).
    """
    html_start = time.perf_counter()
    approx = teaching.approximations(entries)
    charts.library_chart(approx, folder / "approximations.png")
    order = {"fail": 0, "pass": 1, "none": 2}
    ordered = sorted(card_list, key=lambda c: order[c["status"]])  # stable: library order within
    cache_state, rendered, from_cache = _cache_state(entries)
    counts = {s: sum(c["status"] == s for c in card_list) for s in ("fail", "pass", "none")}
    page_context = {
        "title": "lightcheck: the local lighting model against a physically based reference",
        "generated": started.isoformat(timespec="seconds"),
        "cards": ordered, "counts": counts,
        "approximations": _teaching_cards(approx),
        "cost_figures": teaching.COST_FIGURES,
        "hdr_rank_figure": approx[0]["hdr_rank_figure"] if approx else "hdr_flip",
        "pipeline": metrics.PIPELINE, "ssim_settings": metrics.SSIM_SETTINGS,
        "flip_rows": _flip_rows(metrics.flip_settings()), "versions": _versions(),
        "variant": variant,
        "resolution": "x".join(str(v) for v in resolution) if resolution else None,
        "from_library": from_library,  # the header says "the library" only when it is
    }
    html_ms = (time.perf_counter() - html_start) * 1e3
    total_ms = (time.perf_counter() - run_start) * 1e3  # all but writing the two files
    run = {"started": started.isoformat(timespec="seconds"), "total_ms": total_ms,
           "cache": cache_state, "references_rendered": rendered,
           "references_cached": len(entries) - rendered, "scenes": len(entries),
           "scenes_from_cache": from_cache, "scenes_measured": len(entries) - from_cache,
           "resolution": list(resolution) if resolution else None,
           "phases_ms": {**phase_totals, "html_ms": html_ms}, **marks.get("timing_run", {})}
    runs = previous + [run]
    last = {kind: next((r for r in reversed(runs) if r.get("cache") == kind), None)
            for kind in ("cold", "warm")}
    timing = {
        "this_run": run,
        "cold_run_ms": last["cold"]["total_ms"] if last["cold"] else None,
        "warm_run_ms": last["warm"]["total_ms"] if last["warm"] else None,
        "runs": runs,
        "note": ("cold: every reference rendered and every scene measured in the run (empty "
                 "caches); warm: every scene taken from the measurement cache (cache root "
                 "cards/, see docs/architecture.md); mixed: anything between, e.g. references "
                 "read from their cache and the scenes measured. Earlier runs' figures come "
                 "from the report.json this run replaced. Dr.Jit's own kernel cache (~/.drjit) "
                 "is not cleared for a cold run."),
    }
    page_context["timing"] = {
        "this": cards.fmt_ms(total_ms), "cache": cache_state,
        "cold": cards.fmt_ms(timing["cold_run_ms"]) if timing["cold_run_ms"] else None,
        "warm": cards.fmt_ms(timing["warm_run_ms"]) if timing["warm_run_ms"] else None,
        "rendered": rendered, "cached": len(entries) - rendered,
        "from_cache": from_cache, "scenes": len(entries),
    }
    storage.write_text(folder / "index.html", html.render("report.html.j2", **page_context))
    by_status = {s: [e["title"] for e in entries if e["status"] == s] for s in ("fail", "pass", "none")}
    report = {
        "format": "lightcheck-report/1",
        "generated": started.isoformat(timespec="seconds"),
        "versions": _versions(), "variant": variant,
        "resolution_override": list(resolution) if resolution else None,
        "pipeline": metrics.PIPELINE, "ssim_settings": metrics.SSIM_SETTINGS,
        "flip_settings": metrics.flip_settings(),
        "summary": {"scenes": len(entries), "failed": by_status["fail"],
                    "passed": by_status["pass"], "no_thresholds": by_status["none"]},
        "scenes": entries,
        "approximations": approx,
        "timing": timing,
        **{k: v for k, v in marks.items() if k != "timing_run"},
    }
    storage.write_text(folder / "report.json",
                       json.dumps(json_safe(report), indent=1, allow_nan=False) + "\n")
    return by_status, total_ms, cache_state


def build(scene_paths=None, out_dir="reports/latest", progress: bool = True,
          resolution=None, *, variant: str | None = None, repeats: int = 3,
          use_cache: bool = True, glsl: bool = False, shard: Shard | None = None) -> Summary:
    """Build the report for ``scene_paths`` (default: the whole library) into ``out_dir``.

    ``resolution``: ``(width, height)`` to render every scene at instead of
    its own (tests use a tiny one). ``repeats``: warm runs per timing
    (median). ``use_cache``: take references, sweeps and whole measured scenes
    (:mod:`.cards_cache`) from the cache (``LIGHTCHECK_CACHE``) where present, and store
    what was measured; ``False`` measures and renders everything and stores nothing. Every scene file is loaded and
    validated before anything renders. ``glsl``: a GLSL column on every card (a scene
    with a ``[glsl]`` table has one anyway; docs/glsl.md); where any card has one, the
    OpenGL context is checked before anything renders. Returns the :class:`Summary`
    (``summary.index`` is the path of ``index.html``).

    ``shard``: measure only this shard's share of the files (:mod:`.shards`);
    report.json is then marked as a shard and ``cards.json`` is written for
    :func:`merge`.

    ``out_dir`` is replaced only at the end; if anything fails or the run is
    interrupted, the previous report stays as it was.
    """
    run_start = time.perf_counter()
    started = datetime.datetime.now().astimezone()
    out_dir = Path(out_dir)
    atomic.check_replaceable(out_dir)  # before anything renders: never replace a user's files
    variant = session.start(variant)
    paths = [Path(p) for p in (scene_paths or scenes.library())]
    if not paths:
        raise ValueError("no scene files to report on")
    ids = _card_ids(paths)
    marks = {}
    if shard is not None:
        mine = shard.positions(paths)
        marks["shard"] = {**shard.as_dict(), "positions": mine, "from_library": not scene_paths,
                          "all_scenes": [p.name for p in paths]}
        marks["timing_run"] = {"shard": str(shard)}
        paths, ids = [paths[i] for i in mine], [ids[i] for i in mine]
    loaded = _load(paths, resolution)
    wants_glsl = [glsl or scene.glsl is not None for _, scene in loaded]
    if any(wants_glsl):
        renderers.check_setup("glsl")  # a missing driver: GlslSetupError (exit 3), nothing written
    previous = _previous_runs(out_dir)
    with atomic.report_folder(out_dir) as folder:
        card_list, entries, phase_totals = _measure_all(
            loaded, ids, folder, _bars(progress), repeats=repeats, use_cache=use_cache,
            wants_glsl=wants_glsl, variant=variant, resolution=resolution)
        by_status, total_ms, cache_state = _write_page(
            folder, card_list, entries, phase_totals, started=started, run_start=run_start,
            variant=variant, resolution=resolution, from_library=not scene_paths,
            previous=previous, marks=marks)
        if shard is not None:
            storage.write_text(folder / shards.CARDS_FILE,
                               json.dumps(json_safe(card_list), allow_nan=False) + "\n")
    return Summary(out_dir / "index.html", len(entries), by_status["fail"], by_status["pass"],
                   by_status["none"], total_ms, cache_state)


def merge(shard_dirs, out_dir="reports/latest") -> Summary:
    """One report from shard folders (``build(..., shard=...)`` of 1..N), without rendering.

    The scenes come in the order of one run over all the files; report.json's
    ``merged_from`` lists the shards, and this run's timing adds the shards'
    phases (``shards_ms``: each shard's own total).
    """
    run_start = time.perf_counter()
    started = datetime.datetime.now().astimezone()
    out_dir = Path(out_dir)
    atomic.check_replaceable(out_dir)
    parts = [shards.read(d) for d in shard_dirs]
    shards.check_complete(parts)
    placed = []  # (position in the whole list, card, entry)
    for part in parts:
        positions = part.report["shard"]["positions"]
        entries = part.report["scenes"]
        if not (len(positions) == len(entries) == len(part.cards)):
            raise shards.ShardError(f"--merge {part.folder}: report.json and {shards.CARDS_FILE} "
                                    "do not hold the same scenes")
        placed += zip(positions, part.cards, entries)
    placed.sort(key=lambda t: t[0])
    phase_totals: dict[str, float] = {}
    for part in parts:
        for k, v in part.report["timing"]["this_run"].get("phases_ms", {}).items():
            if k != "html_ms":
                phase_totals[k] = phase_totals.get(k, 0.0) + v
    first = parts[0].report
    resolution = first.get("resolution_override")
    marks = {"merged_from": [{"folder": str(p.folder), **{k: p.report["shard"][k]
                                                         for k in ("index", "count")}}
                             for p in sorted(parts, key=lambda p: p.report["shard"]["index"])],
             "timing_run": {"merged": True, "shards_ms": [
                 p.report["timing"]["this_run"]["total_ms"]
                 for p in sorted(parts, key=lambda p: p.report["shard"]["index"])]}}
    previous = _previous_runs(out_dir)
    with atomic.report_folder(out_dir) as folder:
        shards.copy_scene_folders(parts, folder)
        by_status, total_ms, cache_state = _write_page(
            folder, [c for _, c, _ in placed], [e for _, _, e in placed], phase_totals,
            started=started, run_start=run_start, variant=first.get("variant"),
            resolution=resolution, from_library=bool(first["shard"].get("from_library")),
            previous=previous, marks=marks)
    return Summary(out_dir / "index.html", len(placed), by_status["fail"], by_status["pass"],
                   by_status["none"], total_ms, cache_state)
