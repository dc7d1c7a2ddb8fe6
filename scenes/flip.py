"""FLIP and HDR-FLIP, in NumPy, with the reference's half of the work kept between calls.

The metric is NVIDIA's FLIP (Andersson et al., "FLIP: A Difference Evaluator for Alternating
Images", HPG 2020) and HDR-FLIP (Andersson et al., "Visualizing Errors in Rendered High
Dynamic Range Images", Eurographics 2021), at the default viewing condition of its reference
implementation, ``flip_evaluator`` (0.7 m from a 0.7 m wide display of 3840 pixels: 67.02
pixels per degree). Written from the papers and the published algorithm, not copied; every
figure it gives is checked against ``flip_evaluator`` (``tests/test_flip.py``: error maps
within 1e-4, means within 1e-5, on LDR and HDR pairs, small frames, black and saturated
regions).

Why our own: HDR-FLIP is LDR-FLIP at 2-25 exposures, and for every exposure both images are
filtered (a contrast-sensitivity filter in YCxCz, an edge and a point detector on the
luminance). The report compares up to a dozen images (the ablation's rungs) with the same
reference, and ``flip_evaluator``'s API filters that reference again each time. Here the
reference's filtered exposures are kept (:func:`_prepared`, by the reference's content), so a
rung costs its own filtering only: about a tenth of ``flip_evaluator``'s CPU per rung at
384x216 (docs/benchmarks.md, "FLIP").

The pipeline for one exposure, per image (linear RGB in [0, 1]):

1. linear RGB -> XYZ (D65) -> YCxCz (the Lab-like opponent space, before the cube root);
2. each channel is filtered by its contrast-sensitivity function (separable sums of
   Gaussians; the blue-yellow channel's sum of two is separated as two passes), then the
   filtered image goes back to linear RGB, is clamped to [0, 1], and goes to CIELab with the
   Hunt adjustment ``a, b <- 0.01 L a, 0.01 L b``;
3. the luminance ``(Y + 16) / 116`` is filtered by the first and second derivatives of a
   Gaussian (sd ``0.5 * 0.082 * ppd``), giving an edge and a point magnitude per pixel.

The error of a pixel: the colour difference ``c = HyAB(ref, test) ** 0.7`` remapped to [0, 1]
(below ``0.4 cmax`` linearly to [0, 0.95], above to (0.95, 1]; ``cmax`` is the distance of
green to blue), the feature difference ``f = sqrt(max(|edge| diff, |point| diff) / sqrt 2)``,
and ``error = c ** (1 - f)``. HDR-FLIP tone maps both images with FLIP's ACES fit at each
exposure (``2**e`` times the linear image, then clamped), and takes each pixel's largest
error over the exposures. Borders clamp to the edge pixel, as flip_evaluator's do.

**The box.** Where the two images are the same within :data:`FILTER_REACH` of a pixel, its
error is exactly 0 (both images' filtered values are the same numbers). The entry points take
``box``, the region outside which that holds (``imaging.differing_box`` of the two images
grown by the reach; ``None``: the whole frame): the test image is filtered only on the box
grown by one more reach, whose inner part reads only pixels of it, so the map inside the box
is the whole frame's bit for bit and 0 outside (``tests/test_flip.py``). The reference's
exposures are prepared on the whole frame once and kept.
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .srgb import from_srgb

__all__ = ["PPD", "FILTER_REACH", "TONEMAP_XMAX", "grown", "ldr", "hdr"]

_F = np.float32

#: Pixels per degree: flip_evaluator's default, computed as it does (in float32).
PPD = float(_F(0.7) * (_F(3840.0) / _F(0.7)) * (_F(3.14159265358979) / _F(180.0)))

# linear RGB <-> XYZ (D65) and the D65 white, as FLIP states them
_RGB_TO_XYZ = np.array(
    [
        [10135552 / 24577794, 8788810 / 24577794, 4435075 / 24577794],
        [2613072 / 12288897, 8788810 / 12288897, 887015 / 12288897],
        [1425312 / 73733382, 8788810 / 73733382, 70074185 / 73733382],
    ],
    dtype=_F,
)
_XYZ_TO_RGB = np.array(
    [
        [3.241003275, -1.537398934, -0.498615861],
        [-0.969224334, 1.875930071, 0.041554224],
        [0.055639423, -0.204011202, 1.057148933],
    ],
    dtype=_F,
)
_WHITE = np.array([0.950428545, 1.0, 1.088900371], dtype=_F)
_INV_WHITE = np.array([1.052156925, 1.0, 0.918357670], dtype=_F)

# the contrast-sensitivity functions: a sum of Gaussians a * sqrt(pi / b) * exp(-pi^2 x^2 / b)
# per channel (achromatic, red-green, blue-yellow), x in degrees
_CSF_A1, _CSF_B1 = (1.0, 1.0, 34.1), (0.0047, 0.0053, 0.04)
_CSF_A2, _CSF_B2 = (0.0, 0.0, 13.5), (1.0e-5, 1.0e-5, 0.025)
_QC, _PC, _PT, _GW, _QF = 0.7, 0.4, 0.95, 0.082, 0.5
# FLIP's ACES fit, (a x^2 + b x + c) / (d x^2 + e x + f), with its 0.6 pre-exposure folded in
_ACES = (0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.0, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14)


def _csf_filters(ppd: float) -> tuple[int, tuple[np.ndarray, ...]]:
    """The separable CSF filters: (radius, (Y, Cx, Cz first Gaussian, Cz second Gaussian)).

    Y and Cx are normalized to sum to 1; the blue-yellow pair is split as square roots of its
    two Gaussians and normalized together (so its two separable passes sum to the 2-D sum of
    Gaussians of unit weight)."""
    radius = int(math.ceil(3.0 * math.sqrt(max(*_CSF_B1, *_CSF_B2) / (2.0 * math.pi**2)) * ppd))
    x2 = (np.arange(-radius, radius + 1, dtype=np.float64) / ppd) ** 2

    def gauss(a: float, b: float) -> np.ndarray:
        return a * np.sqrt(np.pi / b) * np.exp(-(np.pi**2) * x2 / b)

    y, cx = gauss(_CSF_A1[0], _CSF_B1[0]), gauss(_CSF_A1[1], _CSF_B1[1])
    # the blue-yellow pair: sqrt(a sqrt(pi / b)) exp(-pi^2 x^2 / b), the square root of the weight only
    cz1 = np.sqrt(_CSF_A1[2] * np.sqrt(np.pi / _CSF_B1[2])) * np.exp(-(np.pi**2) * x2 / _CSF_B1[2])
    cz2 = np.sqrt(_CSF_A2[2] * np.sqrt(np.pi / _CSF_B2[2])) * np.exp(-(np.pi**2) * x2 / _CSF_B2[2])
    cz_norm = 1.0 / math.hypot(cz1.sum(), cz2.sum())
    return radius, tuple(k.astype(_F) for k in (y / y.sum(), cx / cx.sum(), cz1 * cz_norm, cz2 * cz_norm))


def _feature_filters(ppd: float) -> tuple[int, tuple[np.ndarray, ...]]:
    """The edge and point detectors' separable filters: (radius, (Gaussian, 1st, 2nd derivative)).

    The Gaussian sums to 1; each derivative's positive weights sum to 1 and its negative ones
    to -1."""
    sd = 0.5 * _GW * ppd
    radius = int(math.ceil(3.0 * sd))
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    g = np.exp(-(x * x) / (2.0 * sd * sd))
    dg, ddg = -x * g, (x * x / (sd * sd) - 1.0) * g

    def signed_unit(k: np.ndarray) -> np.ndarray:
        return np.where(k > 0, k / k[k > 0].sum(), k / -k[k <= 0].sum())

    return radius, tuple(k.astype(_F) for k in (g / g.sum(), signed_unit(dg), signed_unit(ddg)))


_CSF_RADIUS, (_K_Y, _K_CX, _K_CZ1, _K_CZ2) = _csf_filters(PPD)
_FEATURE_RADIUS, (_K_G, _K_DG, _K_DDG) = _feature_filters(PPD)

#: How far, in pixels, a pixel's error reads both images: the larger of the CSF filter's
#: radius (10 at 67.02 ppd) and the feature filters' (9). A pixel's error is exactly 0 where
#: the two images are the same within that reach.
FILTER_REACH = max(_CSF_RADIUS, _FEATURE_RADIUS)


def _hunt_lab(rgb: np.ndarray) -> np.ndarray:
    """Linear RGB (..., 3) -> CIELab (D65) with the Hunt adjustment on a and b, float32."""
    t = (rgb @ _RGB_TO_XYZ.T) * _INV_WHITE
    d3 = _F((6.0 / 29.0) ** 3)
    f = np.where(t > d3, np.cbrt(t), t * _F(1.0 / (3.0 * (6.0 / 29.0) ** 2)) + _F(4.0 / 29.0))
    lum = _F(116.0) * f[..., 1] - _F(16.0)
    a = _F(500.0) * (f[..., 0] - f[..., 1])
    b = _F(200.0) * (f[..., 1] - f[..., 2])
    return np.stack([lum, _F(0.01) * lum * a, _F(0.01) * lum * b], axis=-1)


def _max_distance() -> tuple[np.float32, np.float32]:
    """(cmax, 0.4 cmax): the Hunt-adjusted HyAB distance of green to blue, to the power 0.7."""
    green, blue = _hunt_lab(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], dtype=_F))
    d = green.astype(np.float64) - blue.astype(np.float64)
    cmax = _F((abs(d[0]) + math.hypot(d[1], d[2])) ** _QC)
    return cmax, _F(_PC) * cmax


_CMAX, _PCCMAX = _max_distance()


def _solve_xmax() -> float:
    """The input FLIP's ACES fit maps to 0.85 (the larger root of its quadratic): about 2.12."""
    t = 0.85
    a, b, c = (float(_F(_ACES[i]) - _F(t) * _F(_ACES[i + 3])) for i in range(3))
    d1 = -0.5 * (b / a)
    return float(_F(d1 + math.sqrt(d1 * d1 - c / a)))


#: The linear input the tone mapper maps to 0.85: HDR-FLIP's exposure range starts where the
#: reference's brightest pixel lands there.
TONEMAP_XMAX = _solve_xmax()


@dataclass(frozen=True)
class _Prepared:
    """One image's half of FLIP at E exposures: (E, H, W, 3) Hunt-adjusted Lab after the CSF,
    and (E, H, W) edge and point magnitudes."""

    lab: np.ndarray
    edge: np.ndarray
    point: np.ndarray

    @property
    def nbytes(self) -> int:
        return self.lab.nbytes + self.edge.nbytes + self.point.nbytes

    def crop(self, box: tuple[slice, ...], exposures: slice = slice(None)) -> _Prepared:
        """The exposures ``exposures`` over the pixels ``box`` (views)."""
        rows, cols = box
        return _Prepared(*(a[exposures, rows, cols] for a in (self.lab, self.edge, self.point)))


def _filter2(image: np.ndarray, along_x: np.ndarray, along_y: np.ndarray) -> np.ndarray:
    """``image`` (..., H, W) correlated with ``along_x`` over W, then ``along_y`` over H,
    borders clamped to the edge pixel."""
    from scipy.ndimage import correlate1d  # here: importing lightcheck.scenes stays light

    out = correlate1d(image, along_x, axis=-1, mode="nearest")
    return correlate1d(out, along_y, axis=-2, mode="nearest")


def _prepare(linear: np.ndarray) -> _Prepared:
    """The half of FLIP that depends on one image: ``linear`` (E, H, W, 3) in [0, 1]."""
    from scipy.ndimage import correlate1d

    t = (linear @ _RGB_TO_XYZ.T) * _INV_WHITE
    y = _F(116.0) * t[..., 1] - _F(16.0)
    cx = _F(500.0) * (t[..., 0] - t[..., 1])
    cz = _F(200.0) * (t[..., 1] - t[..., 2])
    y_f, cx_f = _filter2(y, _K_Y, _K_Y), _filter2(cx, _K_CX, _K_CX)
    cz_f = _filter2(cz, _K_CZ1, _K_CZ1) + _filter2(cz, _K_CZ2, _K_CZ2)
    yy = (y_f + _F(16.0)) / _F(116.0)
    xyz = np.stack([yy + cx_f / _F(500.0), yy, yy - cz_f / _F(200.0)], axis=-1) * _WHITE
    lab = _hunt_lab(np.clip(xyz @ _XYZ_TO_RGB.T, 0.0, 1.0))
    gray = y * _F(1.0 / 116.0) + _F(16.0 / 116.0)
    dx, ddx = _filter2(gray, _K_DG, _K_G), _filter2(gray, _K_DDG, _K_G)
    # the y derivatives share the Gaussian along x
    smooth_x = correlate1d(gray, _K_G, axis=-1, mode="nearest")
    dy = correlate1d(smooth_x, _K_DG, axis=-2, mode="nearest")
    ddy = correlate1d(smooth_x, _K_DDG, axis=-2, mode="nearest")
    return _Prepared(lab, np.sqrt(dx * dx + dy * dy), np.sqrt(ddx * ddx + ddy * ddy))


def _error(ref: _Prepared, test: _Prepared) -> np.ndarray:
    """FLIP's per-pixel error at each exposure, (E, H, W) float32."""
    d = ref.lab - test.lab
    hyab = np.abs(d[..., 0]) + np.sqrt(d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2])
    c = hyab ** _F(_QC)
    c = np.where(
        c < _PCCMAX, c * (_F(_PT) / _PCCMAX), _F(_PT) + (c - _PCCMAX) / (_CMAX - _PCCMAX) * _F(1.0 - _PT)
    )
    feature = np.maximum(np.abs(ref.edge - test.edge), np.abs(ref.point - test.point))
    f = (_F(1.0 / math.sqrt(2.0)) * feature) ** _F(_QF)
    return (c ** (_F(1.0) - f)).astype(_F, copy=False)


def _tonemapped(linear: np.ndarray, exposures: np.ndarray) -> np.ndarray:
    """``linear`` (H, W, 3) at each exposure (E,) through FLIP's ACES fit, clamped: (E, H, W, 3)."""
    x = linear[None] * (_F(2.0) ** exposures)[:, None, None, None]
    a, b, c, d, e, f = (_F(k) for k in _ACES)
    return np.clip((x * x * a + x * b + c) / (x * x * d + x * e + f), 0.0, 1.0)


def _srgb_decoded(srgb: np.ndarray) -> np.ndarray:
    """sRGB-encoded values clamped to [0, 1], decoded to linear (``srgb.from_srgb``): (1, H, W, 3)."""
    return from_srgb(np.clip(srgb, 0.0, 1.0))[None]


#: The reference's prepared exposures are kept up to this many bytes in all (least recently
#: used first out; a 384x216 reference at 10 exposures is 16.6 MB): the report's rungs of one
#: scene follow each other, so a few suffice. A reference that needs more is prepared each call.
KEEP_BYTES = 128 * 2**20
#: The pixels (exposures x H x W) filtered in one batch: bounds the temporaries (a few dozen
#: float32 arrays of that size) on large frames.
_BATCH_PIXELS = 2**21

_kept: OrderedDict[tuple, _Prepared] = OrderedDict()
_kept_lock = threading.Lock()

#: ``stack(image, exposures)``: an (H, W, 3) image's (E, H, W, 3) linear [0, 1] inputs at the
#: exposures selected by the slice (one input, ignoring the slice, for LDR-FLIP)
Stack = Callable[[np.ndarray, slice], np.ndarray]


def _batches(count: int, pixels: int) -> list[slice]:
    """The ``count`` exposures in batches of at most :data:`_BATCH_PIXELS` filtered pixels."""
    per = max(1, _BATCH_PIXELS // max(pixels, 1))
    return [slice(start, min(count, start + per)) for start in range(0, count, per)]


def _prepared(key: tuple, image: np.ndarray, stack: Stack, count: int) -> _Prepared:
    """The reference's prepared exposures, kept by its content and ``key`` (the exposures)."""
    full = (key, image.shape, hashlib.blake2b(np.ascontiguousarray(image).data, digest_size=16).digest())
    with _kept_lock:
        hit = _kept.get(full)
        if hit is not None:
            _kept.move_to_end(full)
            return hit
    parts = [_prepare(stack(image, batch)) for batch in _batches(count, image.shape[0] * image.shape[1])]
    prepared = (
        parts[0] if len(parts) == 1 else _Prepared(*(np.concatenate(k) for k in zip(*map(_fields, parts))))
    )
    if prepared.nbytes <= KEEP_BYTES:
        with _kept_lock:
            _kept[full] = prepared
            while sum(p.nbytes for p in _kept.values()) > KEEP_BYTES:
                _kept.popitem(last=False)
    return prepared


def _fields(p: _Prepared) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return p.lab, p.edge, p.point


def _map(
    reference: np.ndarray,
    test: np.ndarray,
    key: tuple,
    stack: Stack,
    count: int,
    box: tuple[slice, slice] | None,
) -> np.ndarray:
    """The (H, W) error map, each pixel's largest error over ``count`` exposures, 0 outside ``box``."""
    height, width = reference.shape[:2]
    if box is None:
        box = (slice(0, height), slice(0, width))
    ref = _prepared(key, reference, stack, count)
    # the test is filtered on the box grown by the filters' reach; the box's part of that reads
    # only pixels of it, so it is the whole frame's filtering there
    region = grown(box, FILTER_REACH, (height, width))
    inner = tuple(slice(b.start - g.start, b.stop - g.start) for b, g in zip(box, region))
    sub = np.ascontiguousarray(test[region])
    out = np.zeros((height, width), dtype=_F)
    for batch in _batches(count, sub.shape[0] * sub.shape[1]):
        errors = _error(ref.crop(box, batch), _prepare(stack(sub, batch)).crop(inner))
        np.maximum(out[box], errors.max(axis=0), out=out[box])
    return out


def grown(box: tuple[slice, slice], margin: int, shape: tuple[int, ...]) -> tuple[slice, slice]:
    """``box`` (rows, columns) grown by ``margin`` pixels on every side, clipped to a frame of
    ``shape`` (H, W, ...)."""
    (rows, cols), (height, width) = box, shape[:2]
    return (
        slice(max(0, rows.start - margin), min(height, rows.stop + margin)),
        slice(max(0, cols.start - margin), min(width, cols.stop + margin)),
    )


def _result(errmap: np.ndarray) -> tuple[float, np.ndarray]:
    return float(np.sum(errmap, dtype=np.float64) / errmap.size), errmap


def ldr(
    reference_srgb: np.ndarray, test_srgb: np.ndarray, box: tuple[slice, slice] | None = None
) -> tuple[float, np.ndarray]:
    """LDR-FLIP of ``test_srgb`` against ``reference_srgb`` ((H, W, 3) sRGB-encoded, clamped to
    [0, 1]): ``(mean, map)``, the (H, W) float32 error map and its float64 mean. ``box``: the region outside
    which the error is 0 (module docstring, "The box")."""
    ref = np.asarray(reference_srgb, dtype=_F)
    test = np.asarray(test_srgb, dtype=_F)
    return _result(_map(ref, test, ("ldr",), lambda image, _: _srgb_decoded(image), 1, box))


def hdr(
    reference: np.ndarray,
    test: np.ndarray,
    start: float,
    stop: float,
    count: int,
    box: tuple[slice, slice] | None = None,
) -> tuple[float, np.ndarray]:
    """HDR-FLIP of linear ``test`` against ``reference`` ((H, W, 3), non-negative) at ``count``
    (at least 2) exposures evenly from ``start`` to ``stop`` stops: ``(mean, map)``, the (H, W)
    float32 map of each pixel's largest LDR-FLIP error over the exposures and its mean.
    ``box``: the region outside which the error is 0 (module docstring, "The box")."""
    if count < 2 or not start <= stop:
        raise ValueError(
            f"HDR-FLIP needs at least 2 exposures with start <= stop; got {count}, {start}..{stop}"
        )
    ref = np.asarray(reference, dtype=_F)
    test = np.asarray(test, dtype=_F)
    step = _F((stop - start) / (count - 1))
    exposures = _F(start) + np.arange(count, dtype=_F) * step

    def stack(image: np.ndarray, batch: slice) -> np.ndarray:
        return _tonemapped(image, exposures[batch])

    return _result(_map(ref, test, ("hdr", float(start), float(stop), int(count)), stack, count, box))
