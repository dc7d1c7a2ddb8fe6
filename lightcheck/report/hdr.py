"""Linear HDR pixels beside the page, compactly: IEEE float16 in an 8-bit RGB PNG, in a script.

The report's viewer tone-maps in the browser (exposure ``2^stops``, then the
sRGB OETF, clipped), so it needs the linear pixels, not the sRGB PNGs.

Encoding of an ``H x W x 3`` linear float32 image:

1. to IEEE 754 half precision (float16: 10-bit mantissa, relative error at
   most ``2^-11``, about 0.05%); NaN becomes 0, negatives 0 (no renderer here
   makes them), values above 65504 become 65504;
2. each 16-bit word split into its high byte (sign, exponent, 2 mantissa
   bits: smooth, compresses well) and its low byte;
3. one 8-bit RGB PNG, ``W`` wide and ``2H`` tall: rows ``0..H-1`` hold the
   high bytes of R, G, B, rows ``H..2H-1`` the low bytes. No alpha channel
   (browsers premultiply alpha, which would destroy the bytes) and no colour
   chunk (gAMA, sRGB, iCCP), so a decoder returns the bytes as stored.
   zlib level :data:`COMPRESS_LEVEL` (6, zlib's default): Pillow's ``optimize``
   (level 9) made the files 3% smaller for six times the encoding time, most of
   the report's image time (measured on the library's rung images);
4. the PNG, base64-encoded, as the argument of one call in a small script:
   ``lcHdr("<key>", W, H, "<base64>");``.

Why a script: a page opened from ``file://`` may load ``<script src>`` files
beside it, but Chromium refuses ``fetch`` of local files, and a canvas that
draws an image loaded from ``file://`` is tainted (``getImageData`` throws).
The page decodes the PNG from a Blob of its own making
(``createImageBitmap``), which taints nothing. ``report.js`` defines
``lcHdr`` and loads these scripts when a viewer needs them.
"""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import numpy as np

from ..store import storage

#: Largest finite float16.
HALF_MAX = 65504.0
#: zlib level of the PNG (lossless at any level: only the size and the time change).
COMPRESS_LEVEL = 6


def to_half_words(linear: np.ndarray) -> np.ndarray:
    """float32 ``H x W x 3`` -> uint16 words of its float16 values (NaN, negatives -> 0)."""
    img = np.asarray(linear, dtype=np.float32)[..., :3]
    img = np.clip(np.nan_to_num(img, nan=0.0, posinf=HALF_MAX, neginf=0.0), 0.0, HALF_MAX)
    return img.astype(np.float16).view(np.uint16)


def encode_png(linear: np.ndarray) -> bytes:
    """The PNG bytes of ``linear`` in the layout of this module (high bytes on top, low below)."""
    from PIL import Image  # a dependency of matplotlib

    words = to_half_words(linear)
    planes = np.concatenate([(words >> 8).astype(np.uint8), (words & 0xFF).astype(np.uint8)], axis=0)
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(planes), mode="RGB").save(
        buf, format="PNG", compress_level=COMPRESS_LEVEL
    )
    return buf.getvalue()


def decode_png(data: bytes) -> np.ndarray:
    """Inverse of :func:`encode_png`: float32 ``H x W x 3`` (the float16 values, exactly)."""
    from PIL import Image

    planes = np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=np.uint16)
    height = planes.shape[0] // 2
    words = (planes[:height] << 8) | planes[height:]
    return words.astype(np.uint16).view(np.float16).astype(np.float32)


def script_text(key: str, linear: np.ndarray) -> str:
    """The one-line script that hands ``linear`` to the page under ``key``."""
    height, width = np.asarray(linear).shape[:2]
    payload = base64.b64encode(encode_png(linear)).decode("ascii")
    return f'lcHdr({json.dumps(key)}, {int(width)}, {int(height)}, "{payload}");\n'


def write(folder: Path, rel_folder: str, name: str, linear: np.ndarray) -> str:
    """Write ``<folder>/<name>.hdr.js`` and return its path relative to the page (also its key).

    ``folder`` is the card's folder on disk and ``rel_folder`` the same folder
    relative to the page (``scenes/<id>``).
    """
    rel = f"{rel_folder}/{name}.hdr.js"
    storage.write_text(Path(folder) / f"{name}.hdr.js", script_text(rel, linear))
    return rel
