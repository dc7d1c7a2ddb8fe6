"""The report's matplotlib charts (PNG): one scene's ablation costs, and the library's."""

from __future__ import annotations

from pathlib import Path

WORSE, BETTER, TOTAL = "#c0392b", "#2e8b57", "#34495e"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fit_title(fig, text: str, fontsize: float) -> None:
    """``fig.suptitle(text)``, wrapped onto as many lines as it needs to stay inside the figure.

    Measured with the figure's own renderer: the longest line must fit in 96% of its width.
    """
    import textwrap

    title = fig.suptitle(text, fontsize=fontsize)
    renderer = fig.canvas.get_renderer()
    width = len(text)
    while width > 10 and title.get_window_extent(renderer).width > 0.96 * fig.bbox.width:
        width = int(width * 0.85)
        title.set_text(textwrap.fill(text, width, break_long_words=False))


def _bar_colours(names, values):
    return [TOTAL if n == "classic" else (BETTER if v < 0 else WORSE) for n, v in zip(names, values)]


def ablation_chart(rows: list[dict], path: Path, title: str) -> None:
    """Horizontal bars of dSSIM and dFLIP against the physical rung, one bar per rung.

    ``rows``: the ladder's ``as_dict()["rungs"]`` (with ``ssim_cost`` and
    ``flip_cost``); the physical rung itself is left out (its cost is 0).
    Red: the approximation makes the image worse; green: better (local shadow
    rays); dark: the full classic preset.
    """
    plt = _pyplot()
    rows = [r for r in rows if r["name"] != "physical"]
    names = [r["name"] for r in rows][::-1]
    panels = (("ssim_cost", "\u0394SSIM (SSIM lost)"), ("flip_cost", "\u0394FLIP (FLIP gained)"))
    height = 0.9 + 0.34 * max(len(rows), 1)
    fig, axes = plt.subplots(1, 2, figsize=(5.8, height), sharey=True, constrained_layout=True)
    for ax, (key, label) in zip(axes, panels):
        values = [float(r.get(key) or 0.0) for r in rows][::-1]
        ax.barh(range(len(values)), values, color=_bar_colours(names, values), height=0.62)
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
    fig.savefig(path, dpi=120)
    plt.close(fig)


def library_chart(entries: list[dict], path: Path) -> None:
    """Mean (bar) and worst (marker) dFLIP and dSSIM of each approximation across the library.

    ``entries``: the report's approximation entries with ``mean_flip_cost``,
    ``max_flip_cost``, ``mean_ssim_cost``, ``max_ssim_cost`` (None where never measured).
    """
    plt = _pyplot()
    measured = [e for e in entries if e.get("scenes_measured")]
    measured.sort(key=lambda e: e["mean_flip_cost"])
    names = [e["name"] for e in measured]
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 0.9 + 0.36 * max(len(names), 1)), sharey=True,
                             constrained_layout=True)
    panels = (("flip_cost", "\u0394FLIP: mean (bar) and worst scene (\u25c6)"),
              ("ssim_cost", "\u0394SSIM: mean (bar) and worst scene (\u25c6)"))
    for ax, (key, label) in zip(axes, panels):
        means = [e[f"mean_{key}"] for e in measured]
        worst = [e[f"max_{key}"] for e in measured]
        ax.barh(range(len(names)), means, color=[BETTER if v < 0 else WORSE for v in means],
                height=0.6, alpha=0.85)
        ax.plot(worst, range(len(names)), "D", color="#222", ms=4)
        ax.axvline(0, color="#333", lw=0.8)
        ax.set_xlabel(label, fontsize=8.5)
        ax.tick_params(labelsize=8)
        ax.grid(True, axis="x", alpha=0.3)
        for spine in ("top", "right"):
            ax.spines[spine].set_visible(False)
    axes[0].set_yticks(range(len(names)))
    axes[0].set_yticklabels(names, fontsize=8.5)
    fit_title(fig, "What each approximation costs across the scenes of this report "
              "(each measured alone, against the physical preset)", 9.5)
    fig.savefig(path, dpi=110)
    plt.close(fig)
