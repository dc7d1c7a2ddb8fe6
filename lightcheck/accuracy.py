"""Accuracy against time: what each method's error costs in milliseconds.

For one scene, against its converged reference:

- the local model (``physical`` preset) with flat, Gouraud and Phong shading,
  and with local shadow rays where the reference has shadows;
- Monte Carlo with the reference's own integrator (``lc_direct``, ``direct``
  or ``path``) at 1, 2, 4, ... spp up to the reference's count, rendered with
  another seed, so the last point is the noise between two converged images.

Each point is (warm ms, 1 - SSIM, mean FLIP). The local model's points show
its error floor; the Monte Carlo curve shows how many milliseconds buy the
same accuracy.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from . import metrics
from .timing import cold_and_warm, timed


@dataclass(frozen=True)
class Point:
    method: str      # e.g. "local phong", "direct"
    family: str      # "local" | "monte carlo"
    spp: int
    warm_ms: float
    ssim_error: float  # 1 - SSIM
    flip: float

    def as_dict(self) -> dict:
        return asdict(self)


def _point(method, family, spp, ms, image, ref) -> Point:
    return Point(method, family, spp, ms, 1.0 - metrics.ssim(image, ref)[0],
                 metrics.flip(image, ref)[0])


def local_points(scene, ref, repeats: int = 3) -> list[Point]:
    import localmodel
    from localmodel import PRESETS
    from scenes import stage as stage_module

    stage = stage_module.load(scene)
    variants = [(f"local {s}", replace(PRESETS["physical"], shading=s))
                for s in ("flat", "gouraud", "phong")]
    if scene.effects.shadows:
        variants.append(("local phong + shadow rays",
                         replace(PRESETS["physical"], shading="phong", shadows=True)))
    points = []
    for name, config in variants:
        renderer = localmodel.Renderer(scene, config=config, stage=stage)
        image, timing = cold_and_warm(renderer.render, repeats)
        points.append(_point(name, "local", renderer.spp, timing.warm_ms, image, ref))
    return points


def monte_carlo_points(scene, ref, max_spp: int, seed: int = 1, progress=None) -> list[Point]:
    """The reference's integrator at 1, 2, 4, ... spp (warm times; compiled once at 1 spp)."""
    import reference

    counts = [1]
    while counts[-1] * 2 <= max_spp:
        counts.append(counts[-1] * 2)
    if counts[-1] != max_spp:
        counts.append(max_spp)
    renderer = reference.Renderer(scene, spp=max_spp)
    renderer.render(seed=seed, spp=1)  # compile once
    points = []
    for spp in counts:
        image, ms = timed(lambda: renderer.render(seed=seed, spp=spp))
        points.append(_point(renderer.plan.integrator, "monte carlo", spp, ms, image, ref))
        if progress:
            progress()
    return points


def sweep(scene, ref, max_spp: int, repeats: int = 3, progress=None) -> list[Point]:
    return local_points(scene, ref, repeats) + monte_carlo_points(scene, ref, max_spp,
                                                                  progress=progress)


def matching_cost(points: list[Point]) -> dict:
    """For the best local point: the cheapest Monte Carlo point at least as accurate (1 - SSIM)."""
    local = [p for p in points if p.family == "local"]
    mc = sorted((p for p in points if p.family == "monte carlo"), key=lambda p: p.warm_ms)
    best = min(local, key=lambda p: p.ssim_error)
    match = next((p for p in mc if p.ssim_error <= best.ssim_error), None)
    return {"local": best.method, "local_ms": best.warm_ms, "local_ssim_error": best.ssim_error,
            "monte_carlo_spp": match.spp if match else None,
            "monte_carlo_ms": match.warm_ms if match else None}


def plot(points: list[Point], path, title: str) -> None:
    """Log time on x; 1 - SSIM (left) and mean FLIP (right) on y; one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    floor = 1e-6  # log axes: an exact match is drawn at the floor
    value = lambda p, key: max(getattr(p, key), floor)  # noqa: E731
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4), constrained_layout=True)
    mc = [p for p in points if p.family == "monte carlo"]
    local = [p for p in points if p.family == "local"]
    for ax, key, label in ((axes[0], "ssim_error", "1 - SSIM"), (axes[1], "flip", "mean FLIP")):
        if mc:
            ax.plot([p.warm_ms for p in mc], [value(p, key) for p in mc], "o-", color="#555",
                    label=f"Monte Carlo ({mc[0].method}), 1..{mc[-1].spp} spp", ms=4)
            for p in mc[:: max(1, len(mc) // 4)] + [mc[-1]]:
                ax.annotate(f"{p.spp}", (p.warm_ms, value(p, key)), fontsize=7,
                            textcoords="offset points", xytext=(3, 3), color="#555")
        for p, colour in zip(local, ("#d95f02", "#7570b3", "#1b9e77", "#e7298a")):
            ax.plot([p.warm_ms], [value(p, key)], "s", color=colour, ms=7, label=p.method)
            ax.axhline(value(p, key), color=colour, lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("warm render time (ms, log)")
        ax.set_ylabel(f"{label} vs converged reference (log)")
        ax.grid(True, which="both", alpha=0.25)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)

