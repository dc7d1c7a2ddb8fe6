"""The on-disk reference cache.

Key: SHA-256 of the canonical scene (everything that changes the reference
image: camera, ambient, materials, objects with their mesh files' contents,
lights, effects; not ``[local]``, ``[expect]`` or the texts), the spp (or
``"converged"`` for a reference converged by measurement: its spp is measured,
not chosen), the variant, the Mitsuba version and this cache's format version.

Each entry is ``KEY.exr`` plus ``KEY.json`` (shape, size and SHA-256 of the
EXR bytes, plan, render time, and ``noise``: the measured noise figure of a
Monte Carlo reference, see ``converge.Noise``). Both are written to temp files
(``.lightcheck-tmp-*``, see ``lightcheck.scenes.tempfiles``) and renamed into place,
EXR first. Any damaged entry (see :func:`load`: wrong JSON, missing keys, a
folder or a device in a file's place, a size or hash that does not match) is
treated as absent and rendered again; a cache that cannot be written is one
warning line and the render goes on.

Location: ``reference/`` under the cache root (``lightcheck.scenes.cachedir``:
``$LIGHTCHECK_CACHE``, else the user's cache folder).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from lightcheck.scenes import diskcache, tempfiles, textures

FORMAT_VERSION = 6  # 2: multijitter sampler for Monte Carlo references; 3: stress guards (issue 6);
#                    4: Monte Carlo references converged by measurement, noise figure in the JSON;
#                    5: the noise figure carries the halves' FLIP and time (the noise floor);
#                    6: the noise figure names the caps it hit (Noise.caps)


def cache_dir() -> Path:
    return diskcache.cache_root() / "reference"


def canonical(scene) -> dict:
    """The parts of ``scene`` that determine the reference image, JSON-ready.

    Unset optional keys (``None``) are left out, so a key the format gains later (a texture, say)
    does not change the key, nor the goldens' fingerprints, of scenes that do not use it."""
    data = scene.model_dump(
        mode="json",
        exclude={"format", "title", "description", "local", "expect", "glsl"},
        exclude_none=True,
    )
    for obj, raw in zip(data["objects"], scene.objects):
        if raw.file is not None:
            obj["file"] = {"name": Path(raw.file).name, "sha256": diskcache.file_sha256(raw.file)}
        obj.pop("shading", None)
    textures.hash_paths(scene, data["materials"])
    data.pop("reference", None)
    return data


def key(scene, spp: int | str, variant: str) -> str:
    import mitsuba as mi

    payload = {
        "scene": canonical(scene),
        "spp": spp,
        "variant": variant,
        "mitsuba": mi.__version__,
        "format": FORMAT_VERSION,
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def key_for(scene, variant: str, spp: int | None = None) -> str:
    """The key under which ``render_cached(scene, spp)`` keeps the reference of ``scene``.

    Its spp part is the planned count, or ``"converged"`` for a Monte Carlo reference
    converged by measurement (its spp is measured, not chosen).
    """
    from .plan import plan

    p = plan(scene, spp)
    return key(scene, "converged" if p.converge else p.spp, variant)


def image_sha256(k: str) -> str | None:
    """The SHA-256 of entry ``k``'s image as its JSON records it; None if there is no valid JSON."""
    meta = diskcache.load_json(
        cache_dir() / f"{k}.json", lambda m: m if _valid_meta(m, k) else None, MAX_META_BYTES
    )
    return None if meta is None else meta["sha256"]


#: An entry's metadata: key -> the types its value may have (anything else is damage).
META_KEYS = {
    "integrator": (str,),
    "spp": (int,),
    "spp_planned": (int,),
    "reason": (str,),
    "sampler": (str,),
    "render_ms": (int, float),
    "key": (str,),
    "sha256": (str,),
    "bytes": (int,),
    "shape": (list,),
}
#: A JSON file of an entry is a few hundred bytes; more than this is damage.
MAX_META_BYTES = 1 << 16


def _valid_meta(meta, k: str) -> bool:
    """``meta`` is a dict holding every key of ``META_KEYS`` with a value of its type."""
    if not isinstance(meta, dict):
        return False
    for name, types in META_KEYS.items():
        value = meta.get(name)
        if not isinstance(value, types) or isinstance(value, bool):
            return False
    shape = meta["shape"]
    return (
        meta["key"] == k
        and len(shape) == 3
        and shape[2] == 3
        and all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in shape)
        and 0 < meta["bytes"]
        and len(meta["sha256"]) == 64
    )


def load(k: str):
    """(image, metadata) for cache key ``k``, or None if absent or damaged in any way.

    Damage is anything but a regular ``KEY.json`` holding a dict with every
    key of ``META_KEYS`` and a regular ``KEY.exr`` of exactly the recorded
    size and SHA-256 that decodes to the recorded shape, all finite. At most
    the recorded size is read.
    """
    import mitsuba as mi

    directory = cache_dir()
    exr, meta_path = directory / f"{k}.exr", directory / f"{k}.json"
    meta = diskcache.load_json(meta_path, lambda m: m if _valid_meta(m, k) else None, MAX_META_BYTES)
    if meta is None:
        return None
    data = diskcache.read_regular(exr, meta["bytes"])
    if data is None or len(data) != meta["bytes"] or hashlib.sha256(data).hexdigest() != meta["sha256"]:
        return None
    try:
        stream = mi.MemoryStream()
        stream.write(data)
        stream.seek(0)
        image = np.array(mi.Bitmap(stream), dtype=np.float32)[..., :3]
    except (RuntimeError, ValueError, TypeError):
        return None
    if list(image.shape) != meta["shape"] or not np.isfinite(image).all():
        return None
    return image, meta


def store(k: str, image: np.ndarray, meta: dict) -> dict | None:
    """Write entry ``k`` atomically (EXR, then its JSON with the EXR's size and hash).

    Returns the metadata as stored (what a later :func:`load` returns), or None,
    after one warning line on stderr, where the cache cannot be written (a
    read-only folder, a file in its place): the render goes on.
    """
    import mitsuba as mi

    directory = cache_dir()
    tmp = None
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tmp = tempfiles.new_file(directory, ".exr")
        mi.Bitmap(np.ascontiguousarray(image, dtype=np.float32)).write(str(tmp))
        data = tmp.read_bytes()  # what was just written, read by its size
        diskcache.replace(tmp, directory / f"{k}.exr")
        meta = dict(
            meta, key=k, shape=list(image.shape), bytes=len(data), sha256=hashlib.sha256(data).hexdigest()
        )
        tmp = None
        diskcache.write_json_file(directory / f"{k}.json", meta)
    except (OSError, RuntimeError, ValueError) as exc:
        if tmp is not None:
            tempfiles.discard(tmp)
        diskcache.warn_once(
            f"cannot write the reference cache {directory} ({diskcache.reason(exc)}); "
            "rendering goes on without it"
        )
        return None
    return json.loads(json.dumps(meta))  # as load() will read it back
