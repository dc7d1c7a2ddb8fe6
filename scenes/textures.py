"""Base-colour textures: checked when a scene loads, decoded once, shared by every renderer.

A ``gltf`` material's ``base_color_texture`` is an image file (PNG, JPEG, ... anything Pillow
decodes), sRGB-encoded as glTF says: :func:`linear` decodes it with Pillow, drops alpha (rendered
opaque), and applies the sRGB EOTF (``imaging.from_srgb``) per texel, so both renderers receive the
same linear float32 texels and filter them the same way (bilinear, repeat: glTF's defaults) in
linear space. Texture coordinates are glTF's: (u, v) = (0, 0) is the image's top-left corner, v
runs down the rows (``.ply`` u/v as stored; Mitsuba flips an ``.obj``'s ``vt``, whose v runs up).
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from . import limits
from .errors import SceneError
from .imaging import from_srgb

#: the filtering both renderers use (Mitsuba's ``bitmap`` / Dr.Jit's ``Texture2f``)
FILTER = "bilinear"
WRAP = "repeat"


def _open(path: Path):
    from PIL import Image, UnidentifiedImageError

    try:
        return Image.open(path)
    except UnidentifiedImageError:
        raise ValueError("not an image Pillow can read") from None
    except OSError as exc:
        raise ValueError(f"cannot read: {exc.strerror or exc}") from None


def check(path: Path, where: str) -> None:
    """Refuse (one line, ``where`` naming file and key) a texture over the limits or that does
    not decode. The size is read from the header before the pixels are decoded."""
    from PIL import Image

    limits.check_texture(path, None, None, where)
    try:
        with _open(path) as image:
            limits.check_texture(path, image.width, image.height, where)
            _decode(image)
    except SceneError:
        raise
    except ValueError as exc:
        raise SceneError(f"{where}: {path.name}: {exc}") from None
    except (OSError, SyntaxError, Image.DecompressionBombError) as exc:
        raise SceneError(f"{where}: {path.name}: not a readable image ({exc})") from None


def _decode(image) -> np.ndarray:
    if image.width < 1 or image.height < 1:
        raise ValueError("the image has no pixels")
    rgb = image.convert("RGB")
    return np.asarray(rgb, dtype=np.uint8)


@lru_cache(maxsize=16)
def _linear(path: str, stamp: tuple, srgb: bool = True) -> np.ndarray:
    with _open(Path(path)) as image:
        texels = _decode(image)
    values = texels.astype(np.float64) / 255.0
    out = from_srgb(values) if srgb else values.astype(np.float32)
    out.setflags(write=False)
    return out


def linear(path) -> np.ndarray:
    """The texture as linear RGB, float32 (H, W, 3), row 0 the image's top (v = 0)."""
    st = os.stat(path)
    return _linear(str(path), (st.st_size, st.st_mtime_ns, st.st_ino))


def data(path) -> np.ndarray:
    """A data texture (a ``metallic_roughness_texture``: linear, as glTF says) as its 8-bit
    values / 255, float32 (H, W, 3), row 0 the image's top; no sRGB decoding."""
    st = os.stat(path)
    return _linear(str(path), (st.st_size, st.st_mtime_ns, st.st_ino), False)


def hash_paths(scene, dumped_materials: dict) -> None:
    """In a JSON dump of ``scene.materials`` (a cache key's), each texture's path as
    ``{name, sha256}``: the key follows the image's content, not where it lies."""
    from .diskcache import file_sha256
    from .geometry import TEXTURE_KEYS

    for key, material in scene.materials.items():
        for tex_key in TEXTURE_KEYS:
            path = getattr(material, tex_key, None)
            if path is not None and key in dumped_materials:
                dumped_materials[key][tex_key] = {"name": Path(path).name, "sha256": file_sha256(path)}
