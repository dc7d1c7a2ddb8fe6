"""One measured scene presented: its card (the template data) and its ``report.json`` entry.

:func:`present` draws the scene's charts and images into the report folder and turns a
:class:`~lightcheck.report.measure.SceneMeasurement` into the card and the entry;
:func:`gate_status` is the scene's status from each renderer under test's.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..reference import ReferenceInfo
from ..runs import fit
from ..runs.compare import noise_line
from . import cards, charts, glsl_column, teaching, viewer
from .measure import SceneMeasurement


def _config_text(scene) -> str:
    """``format 2, classic preset; shading = phong``: the format, the preset, the keys set."""
    local = scene.local.model_dump(exclude_none=True)
    local.pop("preset", None)
    extra = ", ".join(f"{k} = {v}" for k, v in local.items())
    return scene.version_label + (f"; {extra}" if extra else "")


def display_path(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


MISTAKES_HINT = (
    "Each rung starts from the <code>classic</code> preset (the lecture as taught, "
    "the maths done right) and makes one mistake the lecture warns about; "
    "<code>naive</code> makes all of them. \u0394SSIM and \u0394FLIP are against "
    "the classic rung: positive is worse. The mistakes are measured on the display "
    "figures (SSIM, FLIP, energy); HDR-FLIP, which costs more than all of them "
    "together, is kept for the approximations, where light above white matters."
)


def _fit_title(f: dict) -> str:
    """A fitted rung's hover text: each parameter that moved (given -> fitted), and the fit."""

    def fmt(v):
        return f"{v:.3g}" if isinstance(v, (int, float)) else "(" + ", ".join(f"{x:.3g}" for x in v) + ")"

    moved = [
        f"{k}: {fmt(p['given'])} -> {fmt(p['fitted'])}"
        for k, p in f["parameters"].items()
        if p["given"] != p["fitted"]
    ]
    at = f"fitted at {f['resolution'][0]}x{f['resolution'][1]}: " if f.get("resolution") else ""
    how = (
        at + f"{f['iterations']} steps, {f['seconds']:.1f} s, loss {f['loss_given']:.3g} -> "
        f"{f['loss_fitted']:.3g}"
        + ("; no fit better: as given kept" if f["kept_given"] else "")
        + (f"; stopped: {f['stopped']}" if f.get("stopped") else "")
        + (f"; stop: {f['stop']}" if f.get("stop") else "")
        + ("; a cap, not convergence, stopped it: the fitted cost is an upper bound" if fit.capped(f) else "")
    )
    return "\n".join(moved + [how]) if moved and not f["kept_given"] else how


def _ablation_rows(lad: dict, fits=None) -> list[dict]:
    """The ladder's rows; with ``fits`` (``fit.RungFit.as_dict()`` of some rungs), a rung
    fitted has its fitted covered SSIM and FLIP and the fitted parameters (hover)."""
    fitted = {f["name"]: f for f in fits or ()}
    rows = []
    base = next(r for r in lad["rungs"] if r.get("kind") == "baseline")  # physical or classic
    for r in lad["rungs"]:
        kind = r.get("kind", "switch")  # baseline | switch | extension | total
        ds, df = r.get("ssim_cost", 0.0), r.get("flip_cost", 0.0)
        dh = teaching.costs(r, base)["hdr_flip"]
        fig = teaching.headline(r)  # over the covered pixels
        rows.append(
            {
                "name": r["name"],
                "what": r["what"],
                "kind": kind,
                "ssim": cards.fmt(fig["ssim"]),
                "flip": cards.fmt(fig["flip"]),
                "hdr_flip": cards.fmt(fig.get("hdr_flip")),
                "dhdr_flip": "" if kind == "baseline" else cards.fmt(dh, "{:+.4f}"),
                "hdr_flip_class": ""
                if kind == "baseline" or dh is None
                else ("worse" if dh > 5e-5 else "better" if dh < -5e-5 else ""),
                "dssim": "" if kind == "baseline" else cards.fmt(ds, "{:+.4f}"),
                "dflip": "" if kind == "baseline" else cards.fmt(df, "{:+.4f}"),
                "ssim_class": ""
                if kind == "baseline"
                else ("worse" if ds > 5e-5 else "better" if ds < -5e-5 else ""),
                "flip_class": ""
                if kind == "baseline"
                else ("worse" if df > 5e-5 else "better" if df < -5e-5 else ""),
                "relmse": cards.fmt(fig["relmse"], "{:.3g}"),
                "energy": cards.fmt(fig["energy_ratio"], "{:.3f}"),
                "warm": cards.fmt_ms(r["warm_ms"]),
            }
        )
        f = fitted.get(r["name"])
        rows[-1].update(
            {
                "fit_ssim": cards.fmt(f["fitted"]["ssim"]) if f else "",
                "fit_flip": cards.fmt(f["fitted"]["flip"]) if f else "",
                "fit_title": _fit_title(f) if f else "not fitted",
            }
        )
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
    best = (
        f"The best local model ({match['local']}, {cards.fmt_ms(match['local_ms'])}) is at "
        f"1 \u2212 SSIM = {cards.fmt(match['local_ssim_error'], '{:.4f}')} (covered pixels)."
    )
    floor = (
        f" The noise floor ({_floor_words(floor_point)}) is "
        f"{cards.fmt(match.get('noise_floor'), '{:.4f}')}; each Monte Carlo point is "
        f"{match.get('read_from', 'a mean over seeds')}, its bar the smallest and largest."
    )
    if match["monte_carlo_spp"] is None:
        why = (
            "it is below the noise floor, so no count can be said to match it"
            if match.get("below_noise_floor")
            else "no count of the ladder reaches it"
        )
        return (
            best + f" No Monte Carlo render ({integrator}, powers of two up to {top} spp, "
            f"where the curve has flattened) is as close on average: {why}." + floor
        )
    ratio = match["interpolated_ms"] / max(match["local_ms"], 1e-9)
    return (
        best + f" Monte Carlo ({integrator}) is as close on average at about "
        f"{match['interpolated_spp']:.0f} spp and {cards.fmt_ms(match['interpolated_ms'])} "
        f"(read from the mean curve; the first count of the ladder there: "
        f"{match['monte_carlo_spp']} spp, {cards.fmt_ms(match['monte_carlo_ms'])}; the ladder "
        f"stops there), {ratio:,.0f}\u00d7 the local model's time." + floor
    )


def _noise_entry(meta) -> dict | None:
    """report.json's summary of the reference's noise figure (None: delta lights, no noise).

    ``within_target``: the halves met the target; otherwise ``capped`` says the
    budget stopped the loop (``caps``: which caps, with their values), and ``line``
    states the cap with the figure reached.
    """
    info = ReferenceInfo.of(meta)
    noise = info.noise if info is not None else None
    if noise is None:
        return None
    return {
        "line": noise_line(meta),
        "ssim_error": noise.ssim_error,
        "spp": noise.spp,
        "target": noise.target,
        "capped": noise.capped,
        "caps": dict(noise.caps),
        "within_target": noise.target is not None and noise.ssim_error <= noise.target,
        "local_error": noise.local_error,
    }


def worst_switch(rungs: list[dict]) -> dict | None:
    """The rung of one switch alone (``kind == "switch"``: not the baseline, an extension or
    the total) that costs the most ΔFLIP; None if the ladder has none."""
    return max((r for r in rungs if r["kind"] == "switch"), key=lambda r: r["flip_cost"], default=None)


def present(m: SceneMeasurement, folder: Path, card_id: str) -> tuple[dict, dict, float]:
    """Present one measured scene: (card for the template, entry for report.json, ms spent)."""
    start = time.perf_counter()
    rel = f"scenes/{card_id}"
    (folder / rel).mkdir(parents=True, exist_ok=True)
    scene, comparison = m.scene, m.comparison
    meta = comparison.reference_info.details
    ref_info = ReferenceInfo.of(meta)
    max_spp = int(ref_info.spp)
    lad_dict = m.ladder.as_dict()
    charts.ablation_chart(
        lad_dict["rungs"],
        folder / rel / "ablation.png",
        f"{scene.title}: cost of each approximation vs the physical preset",
    )
    match = m.match
    charts.accuracy_chart(
        m.points, folder / rel / "accuracy.png", f"{scene.title}: accuracy against time", match
    )
    reference_warm_ms = m.reference_warm_ms
    extra = {
        "file": display_path(m.path),
        "config": _config_text(scene),
        "reference_warm": (
            f"{cards.fmt_ms(reference_warm_ms)} at {m.reference_warm_spp} spp" if reference_warm_ms else None
        ),
        "reference_noise": (noise_line(meta) or "").replace("1 - SSIM", "1 \u2212 SSIM") or None,
        "ablation": {
            "rows": _ablation_rows(lad_dict, m.fits),
            "chart": f"{rel}/ablation.png",
            "left_out": lad_dict["left_out"],
            "fitted": bool(m.fits),
        },
        "ladders": [viewer.ladder_strip(m.ladder, folder / rel, rel)],  # rung pictures
        "leftover": lad_dict.get("leftover", []),
        "accuracy": {
            "plot": f"{rel}/accuracy.png",
            "sentence": _accuracy_sentence(match, m.points, ref_info.integrator),
            "cached": m.monte_carlo["cached"],
            "measured": m.monte_carlo["measured"],
        },
    }
    mistakes = m.ladder.mistakes
    if mistakes is not None:
        mist_dict = lad_dict["mistakes"]
        charts.ablation_chart(
            mist_dict["rungs"],
            folder / rel / "mistakes.png",
            f"{scene.title}: cost of each mistake vs the classic preset",
        )
        extra["mistakes"] = {
            "title": "What each mistake the lecture warns about costs here",
            "hint": MISTAKES_HINT,
            "rows": _ablation_rows(mist_dict),
            "chart": f"{rel}/mistakes.png",
            "left_out": mist_dict["left_out"],
        }
        extra["ladders"].append(viewer.ladder_strip(mistakes, folder / rel, rel))
    if m.glsl is not None:  # the GLSL column (docs/glsl.md): figures, times, a thumbnail
        extra["glsl"], glsl_strip = glsl_column.column(m.glsl, folder / rel, rel)
        extra["ladders"].insert(0, glsl_strip)
    card = cards.card(comparison, folder, rel, card_id=card_id, extra=extra)
    gate = {comparison.local_info.renderer: comparison.status}  # each renderer under test
    if m.glsl is not None:
        gate[m.glsl.local_info.renderer] = m.glsl.status
    card["status"] = gate_status(gate)
    card["failed_renderers"] = [r for r, s in gate.items() if s == "fail"]
    entry = {
        "id": card_id,
        "file": display_path(m.path),
        "title": scene.title,
        "description": scene.description,
        "status": card["status"],
        "gate": gate,
        "local_config": _config_text(scene),
        "comparison": comparison.as_dict(),
        "reference_warm_ms": reference_warm_ms,
        "reference_noise": _noise_entry(meta),
        "ablation": {
            **lad_dict,
            "costs": (
                "ssim_cost, flip_cost: against the physical rung, "
                "over the covered pixels (each rung's covered block)"
            ),
        },
        "accuracy": {
            "points": [p.as_dict() for p in m.points],
            "matching_cost": match,
            "monte_carlo": {"integrator": ref_info.integrator, "max_spp": max_spp, **m.monte_carlo},
        },
        "images": {**card["images"], "ablation": f"{rel}/ablation.png", "accuracy": f"{rel}/accuracy.png"},
        "image_scales": {
            "diff": {"vmin": 0.0, "vmax": card["diff_vmax_value"], "cmap": "magma", "pipeline": "linear"},
            "ssim": {"vmin": 0.0, "vmax": 1.0, "cmap": "magma", "shows": "1 - SSIM"},
            "flip": {"vmin": 0.0, "vmax": 1.0, "cmap": "magma", "shows": "LDR-FLIP"},
        },
        "timing_ms": dict(m.times),
        "fits": [{k: v for k, v in f.items() if k != "loss_history"} for f in m.fits],
    }
    if m.glsl is not None:
        entry["glsl"] = m.glsl.as_dict()
    worst = worst_switch(lad_dict["rungs"])
    figures = comparison.metrics.headline  # over the covered pixels
    card["summary"] = {
        "ssim": cards.fmt(figures.ssim),
        "flip": cards.fmt(figures.flip),
        "energy": cards.fmt(figures.energy_ratio, "{:.3f}"),
        "worst": (
            f"{worst['name']} (\u0394FLIP {worst['flip_cost']:+.3f})"
            if worst and worst["flip_cost"] > 0
            else "\u2014"
        ),
        "match": (
            f"~{match['interpolated_spp']:.0f} spp, {cards.fmt_ms(match['interpolated_ms'])}"
            if match["monte_carlo_spp"]
            else "below the noise floor"
            if match.get("below_noise_floor")
            else "not reached"
        ),
    }
    card["checks_by_metric"] = {c["metric"]: c for c in card["checks"]}
    return card, entry, (time.perf_counter() - start) * 1e3


def gate_status(gate: dict) -> str:
    """A scene's status from its renderers' (``{"local": "pass", "glsl": "fail"}``): it fails
    if any renderer under test fails, passes if any passes, else has no thresholds."""
    statuses = set(gate.values())
    return "fail" if "fail" in statuses else "pass" if "pass" in statuses else "none"
