"""Measuring one scene for the report: the comparison, the ablation ladder, the accuracy sweep.

Nothing here draws or writes a page; :mod:`lightcheck.report.scene_card` turns a
:class:`SceneMeasurement` into a card and a ``report.json`` entry.
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from ..reference import ReferenceInfo
from ..runs import ablate, accuracy, fit, sweeps
from ..runs.compare import against, compare, render_timed
from ..runs.local_renders import LocalRenders
from ..runs.renderers import case_name
from ..store.result import Comparison


@contextmanager
def clock(store: dict, key: str):
    """Time the block into ``store[key]`` (wall milliseconds) and ``store[key + "_cpu"]`` (the
    process's CPU milliseconds, all threads: Dr.Jit's workers too; ``time.process_time``)."""
    start, cpu = time.perf_counter(), time.process_time()
    try:
        yield
    finally:
        store[key] = (time.perf_counter() - start) * 1e3
        store[key + "_cpu"] = (time.process_time() - cpu) * 1e3


@dataclass(frozen=True)
class SceneMeasurement:
    """Everything the report measured for one scene file."""

    path: Path
    scene: object
    comparison: Comparison
    ladder: ablate.Ladder
    points: list  # accuracy.Point: the local model's, then Monte Carlo's
    monte_carlo: dict  # {"cached": bool, "measured": date} of the Monte Carlo points
    times: dict = field(default_factory=dict)  # compare_ms, ablation_ms, sweep_ms (, glsl_ms)
    glsl: Comparison | None = None  # the GLSL render against the same reference (glsl_column)
    renders: dict = field(default_factory=dict)  # local renders made and reused
    fits: list = field(default_factory=list)  # fit.RungFit.as_dict() of the rungs fitted (fit_rungs)

    @property
    def match(self) -> dict:
        return accuracy.matching_cost(self.points)

    @property
    def reference_warm_ms(self) -> float | None:
        """The warm time of the sweep's noise-floor render (a half of a Monte Carlo reference,
        the reference's own spp for a delta-light one): :attr:`reference_warm_spp` samples."""
        floor = [p for p in self.points if p.family == "noise floor"]
        return floor[-1].warm_ms if floor else None

    @property
    def reference_warm_spp(self) -> int | None:
        floor = [p for p in self.points if p.family == "noise floor"]
        return floor[-1].spp if floor else None


#: The report's fit of a rung (docs/fitting.md "In the report"): to convergence by
#: FIT_STOPPING (the best loss improved by less than 0.1% over 10 steps, and by at most 5%
#: of its way so far, twice: the step halved once in between; the second condition keeps a
#: fit that is still falling from stopping on a slow start), capped at FIT_ITERATIONS Adam steps or FIT_BUDGET_S seconds
#: (Dr.Jit's compilation included), about FIT_WIDTH wide; each fit says why it
#: stopped (``stop``), and where a cap stopped it its structural cost is an upper bound.
#: The time cap is wall time, a safety net: on the loaded 2-core machine a 20 s cap stopped
#: a 128x72 fit after 47 steps and 3.1 s of CPU, and a 60 s cap stopped a 96x64 one after
#: 58 steps and 8.8 s of CPU (load 22), so the step cap is the one that counts (the figures
#: then do not depend on the machine's load).
#: The card shows SSIM and FLIP, so no HDR-FLIP is computed for the fits.
FIT_ITERATIONS = 200
FIT_BUDGET_S = 300.0
FIT_STOPPING = fit.Stopping(tolerance=1e-3, patience=10, decays=1, progress=0.05)


def fit_rule() -> str:
    """The report's fit budget in words (the page's hint says it)."""
    st = FIT_STOPPING
    return (
        f"to convergence (the best loss improving by less than {st.tolerance:.1%} over "
        f"{st.patience} steps"
        + (f" and by at most {st.progress:.0%} of its way so far" if st.progress is not None else "")
        + f", {st.decays + 1} times, the step halved in between), capped at "
        f"{FIT_ITERATIONS} steps or {FIT_BUDGET_S:g} s per rung, about {FIT_WIDTH} pixels wide"
    )


#: Only rungs that cost this much (dFLIP or dSSIM against the physical rung, covered pixels)
#: are fitted, and ``classic`` always: a rung that costs nothing has nothing to recover.
FIT_MIN_COST = 0.02


def rungs_to_fit(ladder: dict) -> list[str]:
    """The rungs of the fit's ladder the report fits: the ablation ladder's rungs of that name
    costing at least :data:`FIT_MIN_COST`, and classic.

    The fit's ladder (:func:`lightcheck.fit.rung_names`) is the physical rung, the
    approximations that can matter alone (the ablation ladder's ``switch`` rungs: the same
    switches, relevance and context) and classic, so it is read from the measured ladder
    instead of rendering the physical rung again (``tests/test_report_fit.py`` checks both
    give the same names)."""
    costly = {
        r["name"]
        for r in ladder["rungs"]
        if max(r.get("flip_cost") or 0.0, r.get("ssim_cost") or 0.0) >= FIT_MIN_COST
    }
    names = ["physical", *(r["name"] for r in ladder["rungs"] if r.get("kind") == "switch"), "classic"]
    return [n for n in names if n == "classic" or n in costly]


#: The fit runs about this wide: the card's resolution divided by the whole factor (dividing
#: both sides) that brings the width nearest to it, as a ratio (the reference box-averaged by
#: it: with the box filter that is the reference at the smaller size); at the card's 384x216
#: one step took more than the budget. Nearest, not at most: 320x240 is fitted at 160x120,
#: not 80x60 (3 does not divide 320), where mixed_spaces' classic fit missed 12% of what a
#: full-resolution fit recovers (docs/fitting.md "In the report").
FIT_WIDTH = 128


def fit_factor(width: int, height: int) -> int:
    """The factor dividing both sides that brings the width nearest to FIT_WIDTH, as a ratio
    (on a tie the larger factor, the cheaper fit; 1 where the width is at most FIT_WIDTH)."""
    if width <= FIT_WIDTH:
        return 1
    factors = [f for f in range(1, width + 1) if width % f == 0 and height % f == 0]
    return min(factors, key=lambda f: (abs(math.log(width / f / FIT_WIDTH)), -f))


def downsized(scene, ref, f: int):
    """``scene`` at 1/f of its resolution and ``ref`` (None: none) box-averaged by f, which with
    the box filter is the reference at the smaller size: the report's fit size for
    f = :func:`fit_factor`. Both as they are where f is 1."""
    from lightcheck import scenes

    if f == 1:
        return scene, ref
    width, height = scene.camera.resolution
    small = scenes.with_overrides(
        scene, {"camera.resolution": [width // f, height // f]}, name="the report's fit"
    )
    if ref is not None:
        ref = ref.reshape(height // f, f, width // f, f, ref.shape[-1]).mean(axis=(1, 3))
    return small, ref


def fit_ladder(scene, comparison: Comparison, ladder: dict, use_cache: bool) -> list[dict]:
    """The fitted cost of each rung of :func:`rungs_to_fit`, at the card's resolution over
    :func:`fit_factor`, cached (``fit.cached_rung_fits``, keyed by scene, rung, reference and
    code) where the reference has a cache key. Each dict has the ``resolution`` it was fitted at."""

    names = rungs_to_fit(ladder)
    if not names:
        return []
    width, height = scene.camera.resolution
    f = fit_factor(width, height)
    scene, ref = downsized(scene, comparison.reference, f)
    ref_key = comparison.reference_info.details.get("key")
    try:
        if use_cache and ref_key:
            out = fit.cached_rung_fits(
                scene,
                ref,
                f"{ref_key}/{f}",
                names,
                FIT_ITERATIONS,
                FIT_BUDGET_S,
                hdr_flip=False,
                stopping=FIT_STOPPING,
            )
        else:
            out = [
                dict(r.as_dict(), cached=False)
                for r in fit.fit_rungs(
                    scene, ref, names, FIT_ITERATIONS, FIT_BUDGET_S, hdr_flip=False, stopping=FIT_STOPPING
                )
            ]
    except fit.FitError:  # nothing to fit on any rung (a scene without lights): no column
        return []
    return [dict(d, resolution=[width // f, height // f]) for d in out]


def sweep_steps(sampler: str, max_spp: int) -> int:
    """How many steps the sweep reports: the spp ladder's counts and the noise floor."""
    return len(accuracy.spp_ladder(sampler, max_spp)) + 1


def measure_scene(
    path: Path, scene, *, repeats: int, use_cache: bool, steps, glsl: bool = False, fits: bool = True
) -> SceneMeasurement:
    """Compare, ablate and sweep one scene; ``steps`` is a tqdm bar advanced as it goes.

    ``glsl``: also render it with GLSL (the scene's ``[glsl]`` shaders, else the built-in
    ones) and measure that against the same reference. ``fits``: fit the costly rungs'
    parameters to the reference (:func:`fit_ladder`; ``report --no-fit`` turns it off).
    """
    times: dict[str, float] = {}
    renders = LocalRenders(repeats)  # a render equal to another of this scene's is made once
    steps.set_postfix_str("compare")
    with clock(times, "compare_ms"):
        comparison = compare(
            scene, use_cache=use_cache, repeats=repeats, name=path.name, scene_path=path, renders=renders
        )
    steps.update(1)
    ref_info = ReferenceInfo.of(comparison.reference_info.details)
    glsl_comparison = None
    if glsl:
        steps.set_postfix_str("glsl")
        with clock(times, "glsl_ms"):
            image, info = render_timed(scene, "glsl", repeats=repeats)
            glsl_comparison = against(
                scene,
                image,
                info,
                comparison.reference,
                dict(comparison.reference_info.details),
                name=case_name(path.name, "glsl"),
                scene_path=path,
            )
    steps.set_postfix_str("ablation")
    with clock(times, "ablation_ms"):
        lad = ablate.scene_ladder(
            scene,
            comparison.reference,
            comparison.reference_info.details,
            repeats=repeats,
            use_cache=use_cache,
            progress=lambda: steps.update(1),
            renders=renders,
        )
    steps.update(len(lad.left_out))
    fitted = []
    if fits:
        steps.set_postfix_str("fit")
        with clock(times, "fit_ms"):
            fitted = fit_ladder(scene, comparison, lad.as_dict(), use_cache)
    meta = comparison.reference_info.details
    max_spp = int(ref_info.spp)
    counts = sweep_steps(ref_info.sampler, max_spp)
    steps.total += counts
    steps.refresh()
    steps.set_postfix_str(f"accuracy sweep to {max_spp} spp")
    with clock(times, "sweep_ms"):
        points = accuracy.local_points(scene, comparison.reference, repeats, renders=renders)
        steps.update(1)
        best = min(p.ssim_error for p in points)
        done = []  # one entry per step the sweep reported
        mc_points, mc_info = sweeps.monte_carlo(
            scene,
            comparison.reference,
            dict(meta),
            use_cache,
            progress=lambda: (steps.update(1), done.append(1)),
            local_error=best,
            mask=renders.covered(scene),
        )
        steps.update(max(counts - len(done), 0))  # a cached ladder, or one that stopped early
    return SceneMeasurement(
        path,
        scene,
        comparison,
        lad,
        points + mc_points,
        mc_info,
        times,
        glsl_comparison,
        {"rendered": renders.rendered, "reused": renders.reused, "figures_reused": renders.figures_reused},
        fitted,
    )
