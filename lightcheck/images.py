"""Writing images: linear EXR, sRGB PNG, always atomically (temp file + rename)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import tempfiles


def _atomic_bitmap_write(bitmap, path: Path) -> None:
    """Write to a ``.lightcheck-tmp-*`` file beside ``path``, then rename it over ``path``
    (mode as the umask allows; see ``tempfiles``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfiles.writing(path) as tmp:
        bitmap.write(str(tmp))


def srgb8(linear: np.ndarray) -> np.ndarray:
    """Linear RGB -> sRGB-encoded, clipped, uint8 (the display pipeline of metrics.to_srgb)."""
    from .metrics import to_srgb

    return np.round(to_srgb(linear) * 255.0).astype(np.uint8)


def write_exr(path, linear: np.ndarray) -> None:
    """Linear float32 RGB as OpenEXR."""
    import mitsuba as mi

    _atomic_bitmap_write(mi.Bitmap(np.array(linear, dtype=np.float32, order="C")), path)


def write_png(path, rgb8: np.ndarray) -> None:
    """An 8-bit RGB image (already display-encoded) as PNG."""
    import mitsuba as mi

    bitmap = mi.Bitmap(np.array(rgb8, dtype=np.uint8, order="C"))  # a writable copy
    _atomic_bitmap_write(bitmap, path)


def write_image(path, linear: np.ndarray) -> None:
    """``.exr``: linear; ``.png``: sRGB-encoded and clipped."""
    suffix = Path(path).suffix.lower()
    if suffix == ".exr":
        write_exr(path, linear)
    elif suffix == ".png":
        write_png(path, srgb8(linear))
    else:
        raise ValueError(f"{path}: unsupported image type {suffix!r} (use .exr or .png)")


def read_exr(path) -> np.ndarray:
    """A linear RGB EXR as float32 (H, W, 3)."""
    import mitsuba as mi

    bitmap = mi.Bitmap(str(path))
    return np.array(bitmap, dtype=np.float32)[..., :3]
