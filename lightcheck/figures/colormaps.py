"""Turning (H, W) metric maps into displayable images.

Every function returns a :class:`MapImage`: an ``(H, W, 3)`` uint8 RGB image
and the scale it was drawn with (``vmin`` and ``vmax`` map to the first and
last colour of ``cmap``), so a report can draw the legend.

Colours follow FLIP's own convention, used for every map here: a value is
normalized to ``t = clip((v - vmin) / (vmax - vmin), 0, 1)`` and drawn with
entry ``round(t * (N - 1))`` of the colormap's N-entry table (N = 256 for
"magma"). With "magma" on [0, 1] this is the image flip_evaluator draws with
``applyMagma=True``. Dark means no error in all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .metrics import to_srgb

__all__ = [
    "MapImage",
    "srgb8",
    "ROBUST_PERCENTILE",
    "VMAX_FLOOR",
    "error_map",
    "flip_map_image",
    "ssim_map_image",
]


def srgb8(linear: npt.ArrayLike) -> np.ndarray:
    """Linear RGB -> sRGB-encoded, clipped, uint8: the display pipeline of :func:`metrics.to_srgb`."""
    return np.round(to_srgb(linear) * 255.0).astype(np.uint8)


#: Percentile of the values :func:`error_map` uses as its default ``vmax``.
ROBUST_PERCENTILE = 99.5

#: Smallest default ``vmax`` of :func:`error_map` (an all-zero map draws as all first colour).
VMAX_FLOOR = 1e-12


@dataclass(frozen=True)
class MapImage:
    """A map drawn for display: ``image`` (H, W, 3) uint8 RGB, and its scale.

    ``vmin`` maps to the first colour of ``cmap``, ``vmax`` to the last;
    values outside were clipped.
    """

    image: np.ndarray
    vmin: float
    vmax: float
    cmap: str


def _as_map(values: npt.ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D (H, W) map; got shape {arr.shape}")
    if np.isnan(arr).any():
        raise ValueError(f"{name} contains NaN")
    return arr


def _draw(values: np.ndarray, vmin: float, vmax: float, cmap: str) -> MapImage:
    # imported here: a passing pytest case (which draws no map) should not pay for matplotlib
    import matplotlib

    colormap = matplotlib.colormaps[cmap]
    table = colormap(np.arange(colormap.N), bytes=True)[:, :3]  # (N, 3) uint8
    t = np.clip((values - vmin) / (vmax - vmin), 0.0, 1.0)
    index = np.rint(t * (colormap.N - 1)).astype(np.intp)
    image = table[index]
    image.setflags(write=False)
    return MapImage(image=image, vmin=float(vmin), vmax=float(vmax), cmap=cmap)


def error_map(values: npt.ArrayLike, vmax: float | None = None, cmap: str = "magma") -> MapImage:
    """Draw a non-negative error map (e.g. ``Metrics.abs_diff``) on ``[0, vmax]``.

    ``vmax`` defaults to a robust maximum: the 99.5th percentile of the
    values (:data:`ROBUST_PERCENTILE`), at least :data:`VMAX_FLOOR`, so a few
    hot pixels do not wash out the rest. Values above ``vmax`` (and ``inf``)
    take the last colour; values below 0 the first. NaN raises ValueError.
    """
    arr = _as_map(values, "values")
    if vmax is None:
        finite = arr[np.isfinite(arr)]
        robust = float(np.percentile(finite, ROBUST_PERCENTILE)) if finite.size else 0.0
        vmax = max(robust, VMAX_FLOOR)
    elif not (np.isfinite(vmax) and vmax > 0):
        raise ValueError(f"vmax must be a positive finite number; got {vmax!r}")
    return _draw(arr, 0.0, float(vmax), cmap)


def ssim_map_image(ssim_map: npt.ArrayLike) -> MapImage:
    """Draw an SSIM map as its error ``1 - SSIM`` on ``[0, 1]`` with "magma".

    0 (SSIM 1, identical) is black; SSIM 0 or below (``1 - SSIM >= 1``) is the
    last colour. The returned scale is that of ``1 - SSIM``.
    """
    arr = _as_map(ssim_map, "ssim_map")
    return _draw(1.0 - arr, 0.0, 1.0, "magma")


def flip_map_image(flip_map: npt.ArrayLike) -> MapImage:
    """Draw a FLIP (or HDR-FLIP) error map on ``[0, 1]`` with "magma", as FLIP does.

    The same image flip_evaluator returns with ``applyMagma=True``, as uint8.
    """
    arr = _as_map(flip_map, "flip_map")
    return _draw(arr, 0.0, 1.0, "magma")


def png_data_url(rgb8: np.ndarray) -> str:
    """An 8-bit RGB image as a ``data:image/png;base64,...`` URL (the lab, notebooks)."""
    import base64
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb8)).save(buf, format="PNG", compress_level=1)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")
