"""The report's matplotlib charts (PNG): one scene's ablation costs and accuracy, and the library's.

Drawn with matplotlib's object API (``Figure``), which needs no pyplot state
and no GUI backend, and written by :func:`save` (one draw, not ``savefig``'s two).
"""

from __future__ import annotations

import functools
import math
import warnings
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import ticker
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

WORSE, BETTER, TOTAL = "#c0392b", "#2e8b57", "#34495e"
#: A chart's title is cut to this many characters (the page shows it whole).
TITLE_CHARS = 160


def plain_text(chart):
    """Draw every text of ``chart`` as plain text: no mathtext (a title ``Cost: $\\frac{1}{$``
    that ``check`` accepts is the user's text, not a formula to parse). Set for the
    call only (importing lightcheck changes no matplotlib setting)."""

    @functools.wraps(chart)
    def drawn(*args, **kwargs):
        with (
            matplotlib.rc_context({"text.parse_math": False, "text.usetex": False}),
            warnings.catch_warnings(),
        ):
            # a control character has no glyph: drawn as a box, not a warning on stderr
            warnings.filterwarnings("ignore", r"Glyph \d+ .* missing from font", UserWarning)
            return chart(*args, **kwargs)

    return drawn


def _figure(width: float, height: float, cols: int = 2, sharey: bool = True):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)  # a canvas with a renderer (titles are measured to fit)
    return fig, fig.subplots(1, cols, sharey=sharey)


def fit_title(fig, text: str, fontsize: float) -> None:
    """``fig.suptitle(text)``, wrapped onto as many lines as it needs to stay inside the figure.

    Measured with the figure's own renderer: the longest line must fit in 96% of its width.
    """
    import textwrap

    text = " ".join(text.split())  # one paragraph: newlines and tabs are spaces
    if len(text) > TITLE_CHARS:  # a 10 KB title would squeeze the axes to nothing
        text = text[: TITLE_CHARS - 1] + "\u2026"
    title = fig.suptitle(text, fontsize=fontsize)
    renderer = fig.canvas.get_renderer()
    width = len(text)
    while width > 10 and title.get_window_extent(renderer).width > 0.96 * fig.bbox.width:
        width = int(width * 0.85)
        title.set_text(textwrap.fill(text, width, break_long_words=False))


_SUPERSCRIPT = str.maketrans(
    "-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079"
)


def tick_text(value: float, _pos=None) -> str:
    """A log axis's tick value as plain text (the charts draw no mathtext): ``0.002``, ``40``,
    ``10\u207b\u2075``, ``2\u00d710\u207b\u2075``."""
    if not value > 0:
        return "0"
    if 1e-3 <= value < 1e5:
        return f"{value:.6g}"
    exp = math.floor(math.log10(value) + 1e-9)
    mantissa = round(value / 10.0**exp, 2)
    power = "10" + str(exp).translate(_SUPERSCRIPT)
    return power if mantissa == 1 else f"{mantissa:g}\u00d7{power}"


class LogTicks(ticker.Locator):
    """Major ticks of a log axis at 1 or at 1, 2 and 5 times a power of ten, whichever is the
    sparser set with at least three ticks in view; a narrower span (7 to 14 ms) gets evenly
    spaced round numbers (8, 10, 12, 14) instead; every ``step``-th of them (:func:`fit_ticks`
    raises it while labels overlap)."""

    SUBS = ((1.0,), (1.0, 2.0, 5.0))

    def __init__(self) -> None:
        self.step = 1

    def __call__(self):
        lo, hi = self.axis.get_view_interval()
        return self.tick_values(lo, hi)

    def tick_values(self, vmin, vmax):
        lo, hi = sorted((float(vmin), float(vmax)))
        if not (lo > 0 and np.isfinite(hi)):
            return []
        ticks: list[float] = []
        for subs in self.SUBS:
            ticks = [
                m * 10.0**e
                for e in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
                for m in subs
                if lo * (1 - 1e-9) <= m * 10.0**e <= hi * (1 + 1e-9)
            ]
            if len(ticks) >= 3:
                break
        else:
            steps = ticker.MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
            ticks = [float(t) for t in steps if lo * (1 - 1e-9) <= t <= hi * (1 + 1e-9)]
        return ticks[:: self.step]


def log_axis(axis) -> None:
    """``axis`` (already on a log scale) with plain-text labels at :class:`LogTicks` and no minor labels."""
    axis.set_major_locator(LogTicks())
    axis.set_major_formatter(ticker.FuncFormatter(tick_text))
    axis.set_minor_locator(ticker.LogLocator(subs="auto"))
    axis.set_minor_formatter(ticker.NullFormatter())


def tick_labels(axis) -> list:
    """The major tick labels ``axis`` draws: in its view, with text (a locator may return
    ticks outside the view, and their labels keep stale positions)."""
    lo, hi = sorted(axis.get_view_interval())
    slack = 1e-9 * max(abs(lo), abs(hi), 1e-300)
    locs = axis.get_majorticklocs()
    return [
        tick.label1
        for tick, loc in zip(axis.get_major_ticks(len(locs)), locs)
        if lo - slack <= loc <= hi + slack and tick.label1.get_visible() and tick.label1.get_text().strip()
    ]


def fit_ticks(fig, dpi: float, tries: int = 5) -> None:
    """Thin the numeric tick labels of ``fig`` at ``dpi`` until no two labels overlap, within an
    axis or across neighbouring panels (the last label of one, the first of the next).

    Laid out (``draw_without_rendering``, no pixels), measured with the renderer; an axis
    with an overlapping label gets every second tick (:class:`LogTicks`) or half the bins
    (matplotlib's ``MaxNLocator``); named ticks (rungs) are left as they are.
    """
    fig.set_dpi(dpi)
    for _ in range(tries):
        fig.draw_without_rendering()
        renderer = fig.canvas.get_renderer()
        labels = [
            (axis, t.get_window_extent(renderer))
            for ax in fig.axes
            for axis in (ax.xaxis, ax.yaxis)
            for t in tick_labels(axis)
        ]
        crowded = {
            id(axis): axis
            for i, (a_axis, a) in enumerate(labels)
            for b_axis, b in labels[i + 1 :]
            if a.overlaps(b)
            for axis in (a_axis, b_axis)
        }
        thinned = False
        for axis in crowded.values():
            locator = axis.get_major_locator()
            if isinstance(locator, LogTicks):
                locator.step += 1
            elif isinstance(locator, ticker.MaxNLocator):
                locator.set_params(nbins=max(2, len(tick_labels(axis)) // 2))
            else:
                continue
            thinned = True
        if not thinned:
            return


def save(fig, path: Path, dpi: float) -> None:
    """``fig`` as an RGBA PNG at ``dpi``, drawn once.

    ``fig.savefig`` draws a figure that has a layout engine twice: once to lay it out
    (painting switched off), then again to paint it. ``canvas.draw()`` runs the
    constrained layout and paints in one pass; the pixels are the same as ``savefig``'s
    (``tests/test_cards_cache.py`` compares them).
    """
    from PIL import Image  # a dependency of matplotlib

    fig.set_dpi(dpi)
    fig.canvas.draw()
    try:
        Image.fromarray(np.asarray(fig.canvas.buffer_rgba())).save(path, format="PNG")
    except OSError as exc:  # a full disk: PIL's error names no file
        if exc.filename is not None:
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None


def _bar_colours(kinds, values):
    return [TOTAL if k == "total" else (BETTER if v < 0 else WORSE) for k, v in zip(kinds, values)]


@plain_text
def ablation_chart(rows: list[dict], path: Path, title: str) -> None:
    """Horizontal bars of dSSIM and dFLIP against the physical rung, one bar per rung.

    ``rows``: the ladder's ``as_dict()["rungs"]`` (with ``ssim_cost`` and
    ``flip_cost``); the physical rung itself is left out (its cost is 0).
    Red: the approximation makes the image worse; green: better (local shadow
    rays); dark: the full classic preset.
    """
    rows = [r for r in rows if r.get("kind", "switch") != "baseline"]
    names = [r["name"] for r in rows][::-1]
    kinds = [r.get("kind", "switch") for r in rows][::-1]
    panels = (("ssim_cost", "\u0394SSIM (SSIM lost)"), ("flip_cost", "\u0394FLIP (FLIP gained)"))
    height = 0.9 + 0.34 * max(len(rows), 1)
    fig, axes = _figure(5.8, height)
    for ax, (key, label) in zip(axes, panels):
        values = [float(r.get(key) or 0.0) for r in rows][::-1]
        ax.barh(range(len(values)), values, color=_bar_colours(kinds, values), height=0.62)
        ax.axvline(0, color="#333", lw=0.8)
        ax.set_xlabel(label, fontsize=8)
        ax.tick_params(labelsize=8)
        ax.grid(True, axis="x", alpha=0.3)
        span = max([abs(v) for v in values] + [1e-4])
        ax.set_xlim(min(0.0, min(values + [0.0])) - 0.06 * span, max(0.0, max(values + [0.0])) + 0.06 * span)
        for spine in ("top", "right"):
            ax.spines[spine].set_visible(False)
    axes[0].set_yticks(range(len(names)))
    axes[0].set_yticklabels(names, fontsize=8.5)
    fit_title(fig, title, 9)
    fit_ticks(fig, 120)
    save(fig, path, dpi=120)


@plain_text
def library_chart(entries: list[dict], path: Path) -> None:
    """Mean (bar) and worst (marker) cost of each approximation across the library, per figure.

    Four panels, all over the covered pixels: the display figures (dFLIP,
    dSSIM) and the HDR-aware ones (dHDR-FLIP, |denergy|), so that an
    approximation invisible on the display (clamping) shows its cost.
    ``entries``: the report's approximation entries with ``mean_<figure>_cost``
    and ``max_<figure>_cost`` (None where never measured); sorted by mean dFLIP.
    """
    measured = [e for e in entries if e.get("scenes_measured")]
    measured.sort(key=lambda e: e["mean_flip_cost"] if e["mean_flip_cost"] is not None else 0.0)
    names = [e["name"] for e in measured]
    fig, axes = _figure(14.0, 1.1 + 0.36 * max(len(names), 1), cols=4)
    panels = (
        ("flip_cost", "\u0394FLIP (display)"),
        ("ssim_cost", "\u0394SSIM (display)"),
        ("hdr_flip_cost", "\u0394HDR-FLIP (linear, HDR)"),
        ("energy_cost", "|\u0394energy| (linear, share of light)"),
    )
    for ax, (key, label) in zip(axes, panels):
        means = [e.get(f"mean_{key}") for e in measured]
        worst = [e.get(f"max_{key}") for e in measured]
        bars = [v if v is not None else 0.0 for v in means]
        ax.barh(
            range(len(names)), bars, color=[BETTER if v < 0 else WORSE for v in bars], height=0.6, alpha=0.85
        )
        ax.plot(
            [w if w is not None else float("nan") for w in worst], range(len(names)), "D", color="#222", ms=4
        )
        ax.axvline(0, color="#333", lw=0.8)
        ax.set_xlabel(label + "\nmean (bar), worst scene (\u25c6)", fontsize=8.5)
        ax.tick_params(labelsize=8)
        ax.grid(True, axis="x", alpha=0.3)
        if all(v is None for v in means):
            ax.text(0.5, 0.5, "not computed", transform=ax.transAxes, ha="center", fontsize=8)
        for spine in ("top", "right"):
            ax.spines[spine].set_visible(False)
    axes[0].set_yticks(range(len(names)))
    axes[0].set_yticklabels(names, fontsize=8.5)
    fit_title(
        fig,
        "What each approximation costs across the scenes of this report "
        "(each measured alone against the physical preset, covered pixels)",
        9.5,
    )
    fit_ticks(fig, 110)
    save(fig, path, dpi=110)


@plain_text
def accuracy_chart(points: list, path: Path, title: str, match: dict | None = None) -> None:
    """Log time on x; 1 - SSIM (left) and mean FLIP (right) on y (``accuracy.Point`` list).

    Monte Carlo: the mean over seeds (line) with the smallest and largest
    error over the seeds (error bars), labelled with its spp; the noise floor
    (the reference's halves, or renders with other seeds) as a dashed grey line; each
    local model variant as a square with a dotted line at its error; with
    ``match`` (:func:`lightcheck.accuracy.matching_cost`), the Monte Carlo
    time that matches the best local model as a vertical line.
    """
    tiny = 1e-6  # log axes: an exact match is drawn at this value
    value = lambda p, key: max(getattr(p, key), tiny)  # noqa: E731
    fig, axes = _figure(9.0, 4.2, sharey=False)
    mc = sorted((p for p in points if p.family == "monte carlo"), key=lambda p: p.spp)
    floor = next((p for p in points if p.family == "noise floor"), None)
    local = [p for p in points if p.family == "local"]
    for ax, key, label in ((axes[0], "ssim_error", "1 \u2212 SSIM"), (axes[1], "flip", "mean FLIP")):
        if mc:
            xs = [p.warm_ms for p in mc]
            ys = [value(p, key) for p in mc]
            lo = [y - max(getattr(p, key + "_min"), tiny) for p, y in zip(mc, ys)]
            hi = [max(getattr(p, key + "_max"), tiny) - y for p, y in zip(mc, ys)]
            ax.errorbar(
                xs,
                ys,
                yerr=[lo, hi],
                fmt="o-",
                color="#555",
                ms=4,
                capsize=3,
                lw=1.2,
                label=(
                    f"Monte Carlo ({mc[0].method}), {mc[0].spp}..{mc[-1].spp} spp: "
                    f"mean of {mc[0].seeds} seeds, bars min..max"
                ),
            )
            for p in mc:
                ax.annotate(
                    f"{p.spp}",
                    (p.warm_ms, value(p, key)),
                    fontsize=7,
                    textcoords="offset points",
                    xytext=(4, 4),
                    color="#555",
                )
        if floor is not None:
            ax.axhline(
                value(floor, key),
                color="#999",
                lw=1.0,
                ls="--",
                label=(
                    f"noise floor: the reference's halves, {floor.spp} spp each"
                    if floor.seeds == 1
                    else f"noise floor: {floor.spp} spp, other seeds"
                ),
            )
        for p, colour in zip(local, ("#d95f02", "#7570b3", "#1b9e77", "#e7298a")):
            ax.plot([p.warm_ms], [value(p, key)], "s", color=colour, ms=7, label=p.method)
            ax.axhline(value(p, key), color=colour, lw=0.8, ls=":")
        if match and match.get("interpolated_ms"):
            ax.axvline(
                match["interpolated_ms"],
                color="#c0392b",
                lw=0.8,
                ls="-.",
                label=f"Monte Carlo matches {match['local']}: ~{match['interpolated_spp']:.0f} spp",
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        log_axis(ax.xaxis)
        log_axis(ax.yaxis)
        ax.set_xlabel("warm render time (ms, log)")
        ax.set_ylabel(f"{label}, covered pixels (log)")
        ax.grid(True, which="both", alpha=0.25)
    # below both panels: inside the left one it covered the points and the tick labels
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=7, frameon=False)
    fit_title(fig, title, 10)
    fit_ticks(fig, 110)
    save(fig, path, dpi=110)
