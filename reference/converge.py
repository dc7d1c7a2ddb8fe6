"""Converging a Monte Carlo reference by measurement: passes until two independent halves agree.

The reference is rendered in passes with independent seeds; even-numbered
passes go to half A, odd-numbered ones to half B, one pass into each per
round and the same spp in both. After each round the *noise figure*

    e = 1 - SSIM_covered(A, B)

is measured (:func:`covered_ssim`). The loop stops when ``e <= target``,
where ``target = max(budget.target, local_error / 10)`` (so the noise cannot
change a conclusion about the local model), or when the next round would
exceed the budget's cap (total spp, passes, seconds); the cap's hitting is
recorded with the figure reached and the reason. The image returned is the
mean of all passes (A and B together): its noise is about 1/sqrt(2) of each
half's, so ``e`` is a conservative figure for it.

The two halves are kept long enough to measure what the report calls the
reference's *noise floor*: ``e`` itself, the mean LDR-FLIP between them over the
covered pixels (:func:`covered_flip`), and ``half_ms``, the time of half B's
passes (B renders each round's count right after A compiled it, so its passes
are warm): what rendering ``spp / 2`` samples costs. The accuracy sweep and
the ladder's leftover read the floor from here instead of rendering another
reference.

Round sizes: the first round renders ``budget.first_spp`` per half. For small
noise, 1 - SSIM grows with the pixel variance, which falls as 1/n, so the
count per half that meets the target is predicted as ``n * e / target`` (plus
10%); the next round adds the missing samples, at least 25% and at most 3x
the count so far (a last round shrinks to what the caps leave, if that is at
least 25%), and at most ``budget.max_pass_spp`` per pass (memory:
Dr.Jit renders a pass as one wavefront of pixels x spp lanes). With the
``multijitter`` sampler a pass takes a square of an even number of samples
(:func:`pass_spp`: odd grids converge ten times worse, measured).

*Covered pixels*: :func:`lightcheck.scenes.stage.covered_mask`, the one mask
every comparison figure uses too (both renderers share the stage, so it is the
local model's mask as well). The figures are those of
:mod:`lightcheck.scenes.imaging` (``covered_ssim``, ``covered_flip``): the SSIM
map is computed on the whole image (the background's black takes part in the
windows at the silhouettes) and averaged over covered pixels only, so an
empty background cannot dilute the figure; ``lightcheck.metrics.compare``
gives the same number for the same pair and mask. A frame where the camera
sees nothing (no covered pixel) is measured over the whole frame.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from lightcheck.scenes import stage as stage_module
from lightcheck.scenes.imaging import covered_flip, covered_ssim

#: the design's target for 1 - SSIM between the two halves (DESIGN.md)
TARGET = 0.002


@dataclass(frozen=True)
class Budget:
    """What a converged reference may spend, and what it aims at.

    ``target``: 1 - SSIM between the halves (covered pixels). ``max_spp``: total
    samples per pixel, both halves together. ``max_passes``: passes, both halves.
    ``max_seconds``: wall time of the passes (compilation included). ``first_spp``
    per half in the first round; ``max_pass_spp`` per pass.
    """

    target: float = TARGET
    max_spp: int = 8192
    max_passes: int = 40
    max_seconds: float = 60.0
    first_spp: int = 16
    max_pass_spp: int = 512

    def target_for(self, local_error: float | None) -> float:
        """``max(target, local_error / 10)``: the noise may not change a conclusion."""
        if local_error is None or not math.isfinite(local_error):
            return self.target
        return max(self.target, float(local_error) / 10.0)

    def as_dict(self) -> dict:
        return asdict(self)


#: The default spend per integrator. Measured (benchmarks/convergence.py, 2 cores): the
#: ``direct`` library scenes meet 0.002 within 116-1574 spp, and a tenth of the local model's
#: error within 32-1000 spp. Path tracing is the hard case: on the Cornell box 1 - SSIM between
#: the halves falls as ~110/spp (both halves' total) once below 0.2, so a tenth of its local
#: error (~0.02) takes ~5,000 spp: ~60 s at 128x128 on 2 quiet cores, a sample's cost
#: scaling with the pixels while the spp needed does not (1 - SSIM is a local figure); the
#: library's Cornell box is 112x112 for that reason (4544 spp, 37% fewer samples than 5512
#: at 128x128; 256x256 would take ~4.5 minutes; docs/reference-convergence.md), and 0.002
#: would take ~55,000. ``path`` may spend 8192 spp or 180 s; a scene that needs more is capped, and its
#: reference says so with the figure reached.
BUDGETS = {
    "direct": Budget(max_spp=4096, max_seconds=60.0),
    "lc_direct": Budget(max_spp=4096, max_seconds=60.0),
    "path": Budget(max_spp=8192, max_seconds=180.0),
}


@dataclass(frozen=True)
class Noise:
    """The measured noise of a reference: 1 - SSIM between two independent halves.

    ``spp`` is the total (both halves), ``passes`` the number of renders,
    ``seconds`` the wall time of the passes and the measurements. ``capped``:
    the loop stopped at a cap before reaching ``target``; ``caps`` names the caps
    the next round would have exceeded, each with its value (``{"max_seconds": 180.0}``),
    and ``reason`` says it in words. ``history``: (total spp, figure) after each round.
    ``local_error``: the local model's 1 - SSIM the target came from (None: not given).
    """

    ssim_error: float
    target: float | None  # None: spp given, no target
    spp: int
    passes: int
    seconds: float
    capped: bool
    reason: str
    covered_pixels: int
    budget: dict = field(default_factory=dict)
    history: tuple = ()
    local_error: float | None = None  # the local model's error the target was set from
    flip: float | None = None  # mean LDR-FLIP between the halves, covered pixels
    half_ms: float | None = None  # wall time of half B's passes (warm): spp / 2 samples
    caps: dict = field(default_factory=dict)  # the caps hit: name -> its value (empty: none)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["history"] = [list(h) for h in self.history]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Noise":
        """The noise :meth:`as_dict` wrote (keys it does not know are left out)."""
        known = {f.name for f in fields(cls)}
        values = {k: v for k, v in d.items() if k in known}
        values["history"] = tuple(tuple(h) for h in values.get("history", ()))
        values["caps"] = dict(values.get("caps") or {})
        return cls(**values)

    def caps_text(self) -> str:
        """The caps hit, as the budget names them: ``max_spp 4096, max_seconds 60``."""
        return caps_text(self.caps)


def caps_text(caps: dict) -> str:
    """``{"max_spp": 4096, "max_seconds": 60.0}`` -> ``max_spp 4096, max_seconds 60``."""
    return ", ".join(
        f"{name} {value:g}" if isinstance(value, float) else f"{name} {value}" for name, value in caps.items()
    )


# -- the loop -----------------------------------------------------------------------------------


def pass_spp(sampler: str, spp: int, at_most: int | None = None, nearest: bool = False) -> int:
    """The count a pass renders for a wish of ``spp``: for ``multijitter`` a square of an even number.

    Measured on normal_matrix.toml (384x216, direct + MIS), 1 - SSIM against a
    1024-spp render: 16 spp 0.0063, 25 spp 0.056, 35 spp (Mitsuba's rounding of
    32) 0.030, 36 spp 0.0026, 48 spp 0.0019, 49 spp 0.017, 64 spp 0.0013. Odd
    square grids leave structured error ten times larger, so passes take
    (2m)^2 samples: the smallest at or above ``spp`` (``nearest``: the nearest),
    and not above ``at_most``.
    """
    spp = max(1, int(spp))
    if sampler != "multijitter":
        return min(spp, at_most) if at_most else spp
    half_root = math.sqrt(spp) / 2
    m = max(1, round(half_root) if nearest else math.ceil(half_root))
    if at_most:
        m = max(1, min(m, int(math.isqrt(at_most) // 2)))
    return (2 * m) ** 2


def _next_pass_spp(n_half: int, figure: float, target: float, budget: Budget) -> int:
    """Samples per half for the next round: the predicted shortfall, within [n/4, 3n] and the pass cap."""
    needed = n_half * (figure / target) * 1.1 if target > 0 else 3 * n_half
    extra = min(max(needed - n_half, 0.25 * n_half), 3.0 * n_half)
    return int(max(1, min(math.ceil(extra), budget.max_pass_spp)))


def _mask(renderer, mask: np.ndarray | None) -> np.ndarray | None:
    """The covered pixels of ``renderer``'s stage (given or found); None when nothing is covered."""
    if mask is None:
        mask = stage_module.covered_mask(renderer.scene)
    return mask if np.any(mask) else None


def local_error_of(local_error, image: np.ndarray) -> float | None:
    """``local_error`` as a number: a float as it is, a callable evaluated on the reference ``image``."""
    if callable(local_error):
        return float(local_error(image))
    return None if local_error is None else float(local_error)


def converge(
    renderer, budget: Budget = Budget(), local_error=None, mask: np.ndarray | None = None
) -> tuple[np.ndarray, Noise]:
    """Render ``renderer`` (a :class:`reference.Renderer`) in passes until its halves agree.

    Returns the mean of all passes (linear float32 RGB) and its :class:`Noise`.
    Pass ``k`` has seed ``k``: A gets 0, 2, 4, ..., B gets 1, 3, 5, ...
    ``local_error``: None, the local model's 1 - SSIM on this scene, or a callable
    giving it for a reference image (evaluated on the current estimate after each
    round, so the caller need not have a reference first).
    """
    start = time.perf_counter()
    target = budget.target_for(local_error if not callable(local_error) else None)
    error = None
    mask = _mask(renderer, mask)
    sums = [None, None]
    n_half = 0
    passes = 0
    half_b_seconds = 0.0  # half B's passes: warm (A compiled each count just before)
    history = []
    spp_now = pass_spp(renderer.sampler, min(budget.first_spp, budget.max_spp // 2), budget.max_pass_spp)
    figure, capped, reason, caps = math.nan, False, "", {}
    while True:
        round_start = time.perf_counter()
        for half in (0, 1):
            pass_start = time.perf_counter()
            image = renderer.render(seed=passes, spp=spp_now).astype(np.float64) * spp_now
            if half == 1:
                half_b_seconds += time.perf_counter() - pass_start
            sums[half] = image if sums[half] is None else sums[half] + image
            passes += 1
        n_half += spp_now
        figure = 1.0 - covered_ssim(sums[0] / n_half, sums[1] / n_half, mask)
        if local_error is not None:
            error = local_error_of(local_error, ((sums[0] + sums[1]) / (2 * n_half)).astype(np.float32))
            target = budget.target_for(error)
        history.append((2 * n_half, round(figure, 6)))
        elapsed = time.perf_counter() - start
        round_seconds = time.perf_counter() - round_start
        if figure <= target:
            reason = (
                f"converged: 1 - SSIM between halves {figure:.5f} <= target {target:.4g} at {2 * n_half} spp"
            )
            break
        want = pass_spp(renderer.sampler, _next_pass_spp(n_half, figure, target, budget), budget.max_pass_spp)
        # the last round shrinks to what is left of the spp and time caps (this round's ms per sample)
        per_spp = round_seconds / spp_now
        room = min(budget.max_spp // 2 - n_half, (budget.max_seconds - elapsed) / per_spp)
        if want > room:
            # a last round of what is left, unless that is under a quarter of the count so far
            fit = pass_spp(renderer.sampler, max(1, int(room)), max(1, int(room)))
            want = fit if fit >= n_half / 4 else want
        over = {
            "max_spp": budget.max_spp if 2 * (n_half + want) > budget.max_spp else None,
            "max_passes": budget.max_passes if passes + 2 > budget.max_passes else None,
            "max_seconds": float(budget.max_seconds)
            if elapsed + per_spp * want > budget.max_seconds
            else None,
        }
        caps = {name: value for name, value in over.items() if value is not None}
        if caps:
            capped = True
            reason = (
                f"capped ({caps_text(caps)}): "
                f"1 - SSIM between halves {figure:.5f} > target "
                f"{target:.4g} at {2 * n_half} spp after {elapsed:.1f} s; another round "
                f"would exceed the cap"
            )
            break
        spp_now = want
    flip = covered_flip(sums[0] / n_half, sums[1] / n_half, mask)
    noise = Noise(
        ssim_error=float(figure),
        target=float(target),
        spp=2 * n_half,
        passes=passes,
        seconds=time.perf_counter() - start,
        capped=capped,
        reason=reason,
        covered_pixels=_count(mask),
        budget=budget.as_dict(),
        history=tuple(history),
        local_error=error,
        flip=flip,
        half_ms=half_b_seconds * 1e3,
        caps=caps,
    )
    image = ((sums[0] + sums[1]) / (2 * n_half)).astype(np.float32)
    return image, noise


def fixed(renderer, spp: int, mask: np.ndarray | None = None) -> tuple[np.ndarray, Noise]:
    """A Monte Carlo reference at a *given* spp, its noise measured: two halves of ``spp / 2``."""
    start = time.perf_counter()
    mask = _mask(renderer, mask)
    half = pass_spp(renderer.sampler, spp // 2, nearest=True)
    a = renderer.render(seed=0, spp=half).astype(np.float64)
    b_start = time.perf_counter()
    b = renderer.render(seed=1, spp=half).astype(np.float64)
    half_ms = (time.perf_counter() - b_start) * 1e3  # warm: a compiled this count
    figure = 1.0 - covered_ssim(a, b, mask)
    noise = Noise(
        ssim_error=float(figure),
        target=None,
        spp=2 * half,
        passes=2,
        seconds=time.perf_counter() - start,
        capped=False,
        reason=f"spp given ({spp}): not converged by measurement; noise measured "
        f"between two halves of {half} spp",
        covered_pixels=_count(mask),
        history=((2 * half, round(figure, 6)),),
        flip=covered_flip(a, b, mask),
        half_ms=half_ms,
    )
    return ((a + b) / 2).astype(np.float32), noise


def _count(mask: np.ndarray | None) -> int:
    return 0 if mask is None else int(np.count_nonzero(mask))


def acceptable(noise: dict | None, budget: Budget, local_error=None, image: np.ndarray | None = None) -> bool:
    """Does a stored reference's noise figure serve this request?

    Yes when it meets the request's target (a callable ``local_error`` is
    evaluated on the stored ``image``), or when it was capped under the same
    budget (rendering again would spend the same and reach about the same).
    """
    if not isinstance(noise, dict):
        return False
    try:
        if callable(local_error) and image is None:
            return False
        error = local_error_of(local_error, image) if callable(local_error) else local_error
        if float(noise["ssim_error"]) <= budget.target_for(error):
            return True
        return bool(noise["capped"]) and noise.get("budget") == budget.as_dict()
    except (KeyError, TypeError, ValueError):
        return False
