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

import statistics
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
    from lightcheck import localmodel
    from lightcheck.localmodel import PRESETS
    from lightcheck.scenes import stage as stage_module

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


def effective_spp(sampler: str, spp: int) -> int:
    """The sample count Mitsuba's ``sampler`` really takes for ``spp`` (multijitter rounds up)."""
    if sampler != "multijitter":
        return spp
    import mitsuba as mi

    level = mi.logger().log_level()
    mi.set_log_level(mi.LogLevel.Error)  # the rounding is recorded here, no warning needed
    try:
        return int(mi.load_dict({"type": sampler, "sample_count": spp}).sample_count())
    finally:
        mi.set_log_level(level)


def _timed_with_compile(fn) -> tuple[object, float, float]:
    """``timed(fn)`` plus the milliseconds Dr.Jit spent compiling kernels during it."""
    import drjit as dr

    dr.kernel_history()  # reading it clears it
    previous = dr.flag(dr.JitFlag.KernelHistory)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        result, ms = timed(fn)
        history = dr.kernel_history()
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, previous)
    compile_ms = sum(float(k.get("codegen_time", 0.0)) + float(k.get("backend_time", 0.0))
                     for k in history
                     if k.get("type") == dr.KernelType.JIT and not k.get("cache_hit", False))
    return result, ms, compile_ms


def monte_carlo_points(scene, ref, max_spp: int, seed: int = 1, progress=None,
                       budget_ms: float = 300.0, long_ms: float = 2000.0) -> list[Point]:
    """The reference's integrator at 1, 2, 4, ... spp up to ``max_spp`` (warm times).

    Mitsuba bakes the sample count into its kernels, so the first render at
    each count compiles (about 0.3 s on 2 cores, unless Dr.Jit's disk cache
    has the kernel). A render shorter than ``long_ms`` is therefore rendered
    again and timed warm, repeated while the warm runs took less than
    ``budget_ms`` in all (at most 5; the median); a longer one is timed once,
    less the compilation time Dr.Jit reports for it. The multijitter sampler
    rounds some counts up (32 -> 35): a point's ``spp`` is the count actually
    rendered, and counts that round to one already rendered are skipped.
    """
    from lightcheck import reference

    counts = [1]
    while counts[-1] * 2 <= max_spp:
        counts.append(counts[-1] * 2)
    if counts[-1] != max_spp:
        counts.append(max_spp)
    renderer = reference.Renderer(scene, spp=max_spp)
    points, done = [], set()
    for spp in counts:
        real = effective_spp(renderer.sampler, spp)
        if real not in done:
            done.add(real)
            render = lambda: renderer.render(seed=seed, spp=real)  # noqa: E731
            image, first_ms, compile_ms = _timed_with_compile(render)
            if first_ms < long_ms:
                runs = []
                while not runs or (sum(runs) < budget_ms and len(runs) < 5):
                    image, ms = timed(render)
                    runs.append(ms)
                warm_ms = statistics.median(runs)
            else:
                warm_ms = max(first_ms - compile_ms, 0.0)
            points.append(_point(renderer.plan.integrator, "monte carlo", real, warm_ms,
                                 image, ref))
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

