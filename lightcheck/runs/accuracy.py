"""Accuracy against time: what each method's error costs in milliseconds.

For one scene, against its converged reference, over the covered pixels
(:func:`lightcheck.scenes.stage.covered_mask`):

- the local model (``physical`` preset) with flat, Gouraud and Phong shading,
  and with local shadow rays where the reference has shadows (deterministic:
  one render each);
- Monte Carlo with the reference's own integrator (``lc_direct``, ``direct``
  or ``path``) on a ladder of powers of two, 1, 2, 4, ... spp (:func:`spp_ladder`),
  each count rendered with :data:`SEEDS` different seeds (none of them the
  reference's): a point is the *mean* error over the seeds, with the smallest
  and largest as its spread. A count of :data:`ONE_SEED_SPP` or more is the
  sweep's cap: one seed (``Point.seeds`` says so, :func:`_measure`). The ladder
  climbs until it has what the report reads from it (:func:`ladder_done`): the
  first count as accurate as the best local model (the match), or a mean within
  :data:`FLAT` times the noise floor (the curve has flattened: a local model
  below the floor cannot be matched), or the floor's own count;
- the *noise floor*: the error between two renders that differ only in their
  seeds. For a Monte Carlo reference it is the reference's own two halves
  (``reference.converge``: 1 - SSIM and FLIP between the halves, ``spp / 2``
  samples each, and half B's time): nothing is rendered again. For a
  delta-light reference (antialiasing only) it is :data:`SEEDS` renders at the
  reference's spp against it. No Monte Carlo point can be read below it: the
  reference's own noise is part of every error.

Each point is (warm ms, 1 - SSIM, mean FLIP), SSIM and FLIP over the covered
pixels. "spp to match" (:func:`matching_cost`) is read from the mean curve.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import asdict, dataclass, replace

from lightcheck import reference
from lightcheck.localmodel import PRESETS
from lightcheck.scenes import stage as stage_module

from ..figures import metrics
from ..figures.timing import timed, timed_with_compile
from .local_renders import LocalRenders

#: Seeds per Monte Carlo count (1, 2, 3; the reference itself is seed 0).
SEEDS = 3

#: The sweep's cap: a count of this many spp or more is rendered with one seed (seed 1) and
#: timed once (:func:`_measure`). Only the Monte Carlo ladders of the Cornell box,
#: ``ambient_occlusion`` and ``ambient_sphere`` reach it; their 256-spp renders take 1-3 s each.
ONE_SEED_SPP = 256

#: The ladder stops once its mean error is within this factor of the noise floor (flat from there).
FLAT = 2.0


@dataclass(frozen=True)
class Point:
    """One method at one cost: its warm time and its error, a mean over ``seeds`` renders.

    ``*_min``/``*_max``: the smallest and largest error over the seeds (equal
    to the mean for a deterministic method, ``seeds == 1``).
    """

    method: str  # e.g. "local phong", "direct"
    family: str  # "local" | "monte carlo" | "noise floor"
    spp: int
    warm_ms: float
    ssim_error: float  # 1 - SSIM over the covered pixels, mean over seeds
    flip: float  # mean FLIP over the covered pixels, mean over seeds
    seeds: int = 1
    ssim_error_min: float | None = None
    ssim_error_max: float | None = None
    flip_min: float | None = None
    flip_max: float | None = None

    def __post_init__(self):
        for key in ("ssim_error", "flip"):
            for end in ("_min", "_max"):
                if getattr(self, key + end) is None:
                    object.__setattr__(self, key + end, getattr(self, key))

    def as_dict(self) -> dict:
        return asdict(self)


def _errors(image, ref, mask) -> tuple[float, float]:
    f = metrics.compare(image, ref, hdr_flip=False, mask=mask).headline
    return 1.0 - f.ssim, f.flip


def _point(method, family, spp, ms, errors: list[tuple[float, float]]) -> Point:
    s = [e[0] for e in errors]
    f = [e[1] for e in errors]
    return Point(
        method,
        family,
        spp,
        ms,
        statistics.fmean(s),
        statistics.fmean(f),
        len(errors),
        min(s),
        max(s),
        min(f),
        max(f),
    )


def local_points(scene, ref, repeats: int = 3, renders=None) -> list[Point]:
    """``renders``: the scene's shared :class:`lightcheck.local_renders.LocalRenders` (the
    ladder's rungs of the same config are not rendered again)."""
    renders = renders if renders is not None else LocalRenders(repeats)
    variants = [(f"local {s}", replace(PRESETS["physical"], shading=s)) for s in ("flat", "gouraud", "phong")]
    if scene.effects.shadows:
        variants.append(
            ("local phong + shadow rays", replace(PRESETS["physical"], shading="phong", shadows=True))
        )
    points = []
    for name, config in variants:
        image, timing, m = renders.measure(scene, config, ref, hdr_flip=False)
        f = m.headline
        points.append(_point(name, "local", scene.camera.spp, timing.warm_ms, [(1.0 - f.ssim, f.flip)]))
    return points


def spp_ladder(sampler: str, max_spp: int) -> list[int]:
    """The Monte Carlo counts: powers of two up to ``max_spp`` that ``sampler`` renders exactly.

    The ``multijitter`` sampler takes a square grid and rounds other counts
    up (32 -> 35, 128 -> 132); for it the ladder keeps the powers of two that
    are squares (1, 4, 16, 64, ...), so every point is the count it says.
    """
    counts, spp = [], 1
    while spp <= max_spp:
        if reference.effective_spp(sampler, spp) == spp:
            counts.append(spp)
        spp *= 2
    return counts


def _measure(renderer, spp, ref, mask, seeds, budget_ms, long_ms, one_seed_spp) -> tuple[float, list]:
    """(warm ms, [(1 - SSIM, FLIP) per seed]) of the reference's integrator at ``spp``.

    Mitsuba bakes the sample count into its kernels, so the first render at
    each count compiles (about 0.3 s on 2 cores, unless Dr.Jit's disk cache
    has the kernel). A count of ``one_seed_spp`` or more is the sweep's cap: seed 1
    alone (the spread over seeds there is 2-3% of the mean, against the factor of
    3-4 between one count and the next: the two more renders would change no reading
    of the card; docs/benchmarks.md, "The sixth round"), timed once, less the
    compilation time Dr.Jit reports for it. Below it, every seed: a render shorter
    than ``long_ms`` is timed warm on the following seeds' renders, repeated (same
    seeds again) while the warm runs took less than ``budget_ms`` in all (at most 5;
    the median); a longer one is timed once, less its compilation.
    """
    image, first_ms, compile_ms = timed_with_compile(lambda: renderer.render(seed=1, spp=spp))
    errors = [_errors(image, ref, mask)]
    if spp >= one_seed_spp:
        return max(first_ms - compile_ms, 0.0), errors
    runs = []
    for seed in range(2, seeds + 1):
        image, ms = timed(lambda: renderer.render(seed=seed, spp=spp))  # noqa: B023
        errors.append(_errors(image, ref, mask))
        runs.append(ms)
    if first_ms < long_ms:
        seed = 1
        while not runs or (sum(runs) < budget_ms and len(runs) < 5):
            runs.append(timed(lambda: renderer.render(seed=seed, spp=spp))[1])  # noqa: B023
            seed = seed % seeds + 1
        return statistics.median(runs), errors
    return max(first_ms - compile_ms, 0.0), errors


def floor_of_halves(noise: dict | None, method: str) -> Point | None:
    """The noise floor of a Monte Carlo reference, from its own two halves (no render).

    ``noise``: the reference's ``reference.converge.Noise`` as a dict; None where it
    lacks the halves' FLIP and time (a reference cached before they were kept).
    """
    if not noise or noise.get("flip") is None or noise.get("half_ms") is None:
        return None
    return Point(
        method,
        "noise floor",
        int(noise["spp"]) // 2,
        float(noise["half_ms"]),
        float(noise["ssim_error"]),
        float(noise["flip"]),
    )


def ladder_top(noise: dict | None, max_spp: int) -> int:
    """The ladder's highest count: the halves' spp (:func:`floor_of_halves`) where the
    reference has them, else the reference's ``max_spp`` (one render is never the converged
    total)."""
    floor = floor_of_halves(noise, "")
    return floor.spp if floor is not None else max_spp


def ladder_done(points: list[Point], local_error: float | None, floor: Point | None) -> bool:
    """Has the ladder what the report reads from it? Its last mean is as small as the best
    local error (the match and the point before it bracket the crossing), or within
    :data:`FLAT` times the floor (flat from there on)."""
    if not points:
        return False
    last = points[-1].ssim_error
    if local_error is not None and last <= local_error:
        return True
    return floor is not None and last <= FLAT * floor.ssim_error


def monte_carlo_points(
    scene,
    ref,
    max_spp: int,
    seeds: int = SEEDS,
    progress=None,
    budget_ms: float = 100.0,
    long_ms: float = 2000.0,
    one_seed_spp: int = ONE_SEED_SPP,
    local_error: float | None = None,
    noise: dict | None = None,
    mask=None,
) -> list[Point]:
    """The Monte Carlo ladder (:func:`spp_ladder`) up to where it is done, then the noise floor.

    Each point: ``seeds`` renders with seeds 1..``seeds`` (the reference is
    seed 0; seed 1 alone at ``one_seed_spp`` spp or more, the sweep's cap), their
    mean error and spread, and the warm time (:func:`_measure`).
    ``local_error``: the best local model's 1 - SSIM (the ladder stops at the first
    count as accurate, :func:`ladder_done`; None: it climbs to the floor).
    ``noise``: the reference's noise figure; where it has the halves
    (:func:`floor_of_halves`) they are the floor (family ``"noise floor"``,
    ``spp / 2``) and the ladder climbs at most to that count. Otherwise the
    floor is measured at the reference's own ``max_spp`` (the ladder's last point
    again when it got there). ``mask``: the comparison's covered pixels where the caller has
    them (the scene's :class:`LocalRenders`); None: found here.
    """
    top = ladder_top(noise, max_spp)
    renderer = reference.Renderer(scene, spp=top)
    if mask is None:  # the comparison's mask (no emitter shapes)
        mask = stage_module.covered_mask(scene)
    method = renderer.plan.integrator
    floor = floor_of_halves(noise, method)
    points = []
    for spp in spp_ladder(renderer.sampler, top):
        ms, errors = _measure(renderer, spp, ref, mask, seeds, budget_ms, long_ms, one_seed_spp)
        points.append(_point(method, "monte carlo", spp, ms, errors))
        if progress:
            progress()
        if ladder_done(points, local_error, floor):
            break
    if floor is None:
        real = reference.effective_spp(renderer.sampler, max_spp)
        if points and points[-1].spp == real:
            floor = replace(points[-1], family="noise floor")
        else:
            ms, errors = _measure(renderer, real, ref, mask, seeds, budget_ms, long_ms, one_seed_spp)
            floor = _point(method, "noise floor", real, ms, errors)
    if progress:
        progress()
    return points + [floor]


def _interpolate(a: Point, b: Point, target: float) -> tuple[float, float]:
    """(spp, ms) where the log-log line from ``a`` to ``b`` (1 - SSIM against spp) meets ``target``."""
    if a.ssim_error <= 0 or b.ssim_error <= 0 or a.ssim_error == b.ssim_error:
        return float(b.spp), b.warm_ms
    t = (math.log(target) - math.log(a.ssim_error)) / (math.log(b.ssim_error) - math.log(a.ssim_error))
    t = min(max(t, 0.0), 1.0)
    spp = math.exp(math.log(a.spp) + t * (math.log(b.spp) - math.log(a.spp)))
    ms = math.exp(
        math.log(max(a.warm_ms, 1e-9)) + t * (math.log(max(b.warm_ms, 1e-9)) - math.log(max(a.warm_ms, 1e-9)))
    )
    return spp, ms


def matching_cost(points: list[Point]) -> dict:
    """For the best local point: the Monte Carlo count whose *mean* 1 - SSIM is as small.

    ``monte_carlo_spp``/``_ms``: the first point of the ladder at least as
    accurate; ``interpolated_spp``/``_ms``: where the mean curve crosses the
    local model's error (log-log between the two points around it);
    ``noise_floor``: the error between two renders that differ in their seeds. When the
    local error is below the floor, no Monte Carlo count can be said to match
    it (``below_noise_floor``).
    """
    local = [p for p in points if p.family == "local"]
    mc = sorted((p for p in points if p.family == "monte carlo"), key=lambda p: p.spp)
    floor = next((p for p in points if p.family == "noise floor"), None)
    best = min(local, key=lambda p: p.ssim_error)
    index = next((i for i, p in enumerate(mc) if p.ssim_error <= best.ssim_error), None)
    match = mc[index] if index is not None else None
    interpolated = (None, None)
    if match is not None:
        interpolated = (
            (float(match.spp), match.warm_ms)
            if index == 0
            else _interpolate(mc[index - 1], match, best.ssim_error)
        )
    return {
        "local": best.method,
        "local_ms": best.warm_ms,
        "local_ssim_error": best.ssim_error,
        "monte_carlo_spp": match.spp if match else None,
        "monte_carlo_ms": match.warm_ms if match else None,
        "interpolated_spp": interpolated[0],
        "interpolated_ms": interpolated[1],
        "noise_floor": floor.ssim_error if floor else None,
        "below_noise_floor": bool(floor and best.ssim_error < floor.ssim_error),
        "read_from": f"the mean over {mc[0].seeds if mc else SEEDS} seeds per count",
    }


def monotone_within_spread(points: list[Point], key: str = "ssim_error") -> list[str]:
    """The Monte Carlo curve's violations of "more samples, no more error": empty when monotone.

    Each mean must lie at or below the previous point's drawn spread (its
    largest error over the seeds): ``mean[i+1] <= max[i]``.
    """
    mc = sorted((p for p in points if p.family == "monte carlo"), key=lambda p: p.spp)
    return [
        f"{key} at {b.spp} spp: mean {getattr(b, key):.3g} above {a.spp} spp's spread "
        f"(max {getattr(a, key + '_max'):.3g})"
        for a, b in zip(mc, mc[1:])
        if getattr(b, key) > getattr(a, key + "_max")
    ]
