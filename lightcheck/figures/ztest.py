"""A statistical regression test for Monte Carlo images: per-pixel z-test against a variance image.

A Monte Carlo render is a random variable. Comparing two of them with a
fixed tolerance either mistakes noise for a regression (tolerance too tight)
or misses real bias (too loose). Mitsuba's own render tests
(``src/render/tests/test_renders.py``) instead store, with each converged
reference image R, a *per-sample variance* image V from the ``moment``
integrator (second moment minus squared mean over a pixel's samples), and
test a fresh render X of n samples per pixel with one z statistic per pixel
and channel:

    z = |X - R| / sqrt(V / n + V / N)        (N = the reference's spp; V/N is
                                             dropped when N is unknown, as Mitsuba does)
    p = 2 (1 - Phi(z))                        (two-sided p-value)

A pixel channel fails when p < alpha_pixel, the Sidak-corrected level
``1 - (1 - alpha)^(1 / pixel_count)`` for ``alpha = SIGNIFICANCE = 0.01``:
the probability that an unbiased image fails *anywhere* is then about 1%.
The image passes when at least ``PASS_SHARE = 99.75%`` of its pixel
channels pass (Mitsuba's tolerance for the heavy tails of low-spp
estimates). V is floored at ``VARIANCE_FLOOR = 1e-4`` (as Mitsuba does) so
that pixels with no variance (background) do not divide by zero.

Like Mitsuba we test in CIE XYZ: the ``moment`` integrator reports its
moments in XYZ, and a variance does not convert between colour spaces by a
3x3 matrix, so the images are converted to XYZ instead (a linear map: an
unbiased RGB image is an unbiased XYZ image).

With the ``multijitter`` sampler (what the references use for Monte Carlo)
the true variance of a pixel mean is smaller than V/n, since stratified
samples are not independent: the test is conservative there (fewer false
alarms, a little less power).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck import reference

#: The family-wise significance level: the chance that an unbiased image fails the test.
SIGNIFICANCE = 0.01
#: Share of pixel channels that must pass (Mitsuba's render tests: 99.75%).
PASS_SHARE = 0.9975
#: Per-sample variances are floored at this (Mitsuba's render tests: 1e-4).
VARIANCE_FLOOR = 1e-4
#: Samples a fresh render spends on the whole image by default (Mitsuba's render tests: 2e6).
SAMPLE_BUDGET = 2_000_000


def to_xyz(rgb: np.ndarray) -> np.ndarray:
    """Linear sRGB/Rec.709 (H, W, 3) -> CIE XYZ, with Mitsuba's own conversion."""
    bitmap = mi.Bitmap(np.ascontiguousarray(rgb, dtype=np.float32))
    return np.array(
        bitmap.convert(mi.Bitmap.PixelFormat.XYZ, mi.Struct.Type.Float32, False), dtype=np.float32
    )


def budget_spp(width: int, height: int, budget: int = SAMPLE_BUDGET) -> int:
    """Samples per pixel for a fresh render: ``budget / pixels``, at least 4, a perfect square
    (the ``multijitter`` sampler would round another count up, and say so)."""
    k = max(2, math.isqrt(max(1, int(budget) // max(1, width * height))))
    return k * k


def _normal_sf2(z: np.ndarray) -> np.ndarray:
    """Two-sided tail 2 (1 - Phi(z)) = erfc(z / sqrt 2), elementwise in float64."""
    erfc = np.vectorize(math.erfc, otypes=[np.float64])
    return erfc(np.asarray(z, np.float64) / math.sqrt(2.0))


@dataclass(frozen=True)
class ZTest:
    """The result of :func:`z_test`; ``p_value`` and ``failed`` are (H, W) maps (min / any over XYZ)."""

    spp: int
    reference_spp: int | None
    alpha: float
    alpha_pixel: float
    share_passed: float
    pass_share: float
    p_min: float
    z_max: float
    p_value: np.ndarray = field(repr=False, compare=False)
    failed: np.ndarray = field(repr=False, compare=False)

    @property
    def passed(self) -> bool:
        return self.share_passed >= self.pass_share

    def describe(self) -> str:
        verdict = "pass" if self.passed else "FAIL"
        return (
            f"z-test {100 * self.share_passed:.2f}% of pixel channels pass "
            f"(expect >= {100 * self.pass_share:g}%; alpha {self.alpha:g}, "
            f"per pixel {self.alpha_pixel:.2e}, min p {self.p_min:.2e}, "
            f"max z {self.z_max:.1f}, {self.spp} spp): {verdict}"
        )

    def as_dict(self) -> dict:
        return {
            "spp": self.spp,
            "reference_spp": self.reference_spp,
            "alpha": self.alpha,
            "alpha_pixel": self.alpha_pixel,
            "share_passed": self.share_passed,
            "pass_share": self.pass_share,
            "p_min": self.p_min,
            "z_max": self.z_max,
            "passed": self.passed,
        }

    def row(self) -> dict:
        """The line of a report card's check list."""
        return {
            "metric": "z-test (share of pixels passing)",
            "value": self.share_passed,
            "threshold": self.pass_share,
            "op": ">=",
            "passed": self.passed,
        }


def z_test(
    image,
    reference,
    variance,
    spp: int,
    reference_spp: int | None = None,
    alpha: float = SIGNIFICANCE,
    pass_share: float = PASS_SHARE,
    variance_floor: float = VARIANCE_FLOOR,
) -> ZTest:
    """Is ``image`` (``spp`` samples per pixel, linear RGB) an unbiased estimate of ``reference``?

    ``variance`` is the per-sample variance of the estimator, (H, W, 3) in
    XYZ, as :func:`moment_render` returns it. ``reference_spp`` adds the
    reference's own noise V/N to the denominator (None: the reference is
    taken as exact).
    """
    x = to_xyz(np.asarray(image, np.float32)).astype(np.float64)
    r = to_xyz(np.asarray(reference, np.float32)).astype(np.float64)
    v = np.asarray(variance, np.float64)
    if not (x.shape == r.shape == v.shape):
        raise ValueError(
            f"z-test: image {x.shape}, reference {r.shape} and variance {v.shape} must have the same shape"
        )
    if spp < 1:
        raise ValueError(f"z-test: spp must be >= 1, got {spp}")
    v = np.maximum(v, variance_floor)
    sigma2 = v / spp + (v / reference_spp if reference_spp else 0.0)
    z = np.abs(x - r) / np.sqrt(sigma2)
    p = _normal_sf2(z)
    pixels = x.shape[0] * x.shape[1]
    alpha_pixel = 1.0 - (1.0 - alpha) ** (1.0 / pixels)
    ok = p > alpha_pixel
    return ZTest(
        spp=int(spp),
        reference_spp=reference_spp,
        alpha=alpha,
        alpha_pixel=alpha_pixel,
        share_passed=float(np.count_nonzero(ok)) / ok.size,
        pass_share=pass_share,
        p_min=float(p.min()),
        z_max=float(z.max()),
        p_value=p.min(axis=-1).astype(np.float32),
        failed=~ok.all(axis=-1),
    )


def moment_render(scene, spp: int | None = None, seed: int = 0):
    """The scene's reference with Mitsuba's ``moment`` integrator around the planned one.

    Returns ``(mean, variance, spp)``: the mean linear RGB image (what the
    plain reference renders with this seed and spp) and the per-sample
    variance (H, W, 3) in XYZ (``m2 - m1^2``, clipped at 0).
    """
    renderer = reference.Renderer(scene, spp)
    spp = renderer.spp  # what the sampler really takes
    moment = mi.load_dict({"type": "moment", "nested": renderer.plan.integrator_dict(scene)})
    image = mi.render(renderer.stage, integrator=moment, spp=spp, seed=seed)
    dr.sync_thread()
    a = np.array(image, dtype=np.float32)
    if a.shape[-1] < 9:
        raise RuntimeError(
            f"moment integrator returned {a.shape[-1]} channels, expected 9 "
            "(RGB, then the nested integrator's m1 and m2 in XYZ)"
        )
    mean, m1, m2 = a[..., 0:3], a[..., 3:6].astype(np.float64), a[..., 6:9].astype(np.float64)
    variance = np.maximum(m2 - m1 * m1, 0.0).astype(np.float32)
    return np.ascontiguousarray(mean), variance, spp


def fresh_render(scene, spp: int, seed: int = 1) -> tuple[np.ndarray, int]:
    """One render of the scene's planned reference at ``spp`` with ``seed`` (no cache).

    Returns the image and the spp the sampler really took (``multijitter``
    rounds some counts up).
    """
    renderer = reference.Renderer(scene, spp)
    return renderer.render(seed=seed), renderer.spp
