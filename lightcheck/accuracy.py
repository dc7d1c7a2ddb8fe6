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

from lightcheck import reference
from lightcheck.localmodel import PRESETS

from . import metrics
from .local_renders import LocalRenders
from .timing import timed, timed_with_compile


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
    m = metrics.compare(image, ref, hdr_flip=False)
    return Point(method, family, spp, ms, 1.0 - m.ssim, m.flip)


def local_points(scene, ref, repeats: int = 3, renders=None) -> list[Point]:
    """``renders``: the scene's shared :class:`lightcheck.local_renders.LocalRenders` (the
    ladder's rungs of the same config are not rendered again)."""
    renders = renders if renders is not None else LocalRenders(repeats)
    variants = [(f"local {s}", replace(PRESETS["physical"], shading=s))
                for s in ("flat", "gouraud", "phong")]
    if scene.effects.shadows:
        variants.append(("local phong + shadow rays",
                         replace(PRESETS["physical"], shading="phong", shadows=True)))
    points = []
    for name, config in variants:
        image, timing, m = renders.measure(scene, config, ref, hdr_flip=False)
        points.append(Point(name, "local", scene.camera.spp, timing.warm_ms, 1.0 - m.ssim, m.flip))
    return points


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
    counts = [1]
    while counts[-1] * 2 <= max_spp:
        counts.append(counts[-1] * 2)
    if counts[-1] != max_spp:
        counts.append(max_spp)
    renderer = reference.Renderer(scene, spp=max_spp)
    points, done = [], set()
    for spp in counts:
        real = reference.effective_spp(renderer.sampler, spp)
        if real not in done:
            done.add(real)
            render = lambda: renderer.render(seed=seed, spp=real)  # noqa: E731
            image, first_ms, compile_ms = timed_with_compile(render)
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


def matching_cost(points: list[Point]) -> dict:
    """For the best local point: the cheapest Monte Carlo point at least as accurate (1 - SSIM)."""
    local = [p for p in points if p.family == "local"]
    mc = sorted((p for p in points if p.family == "monte carlo"), key=lambda p: p.warm_ms)
    best = min(local, key=lambda p: p.ssim_error)
    match = next((p for p in mc if p.ssim_error <= best.ssim_error), None)
    return {"local": best.method, "local_ms": best.warm_ms, "local_ssim_error": best.ssim_error,
            "monte_carlo_spp": match.spp if match else None,
            "monte_carlo_ms": match.warm_ms if match else None}
