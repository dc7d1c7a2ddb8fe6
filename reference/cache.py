"""The on-disk reference cache.

Key: SHA-256 of the canonical scene (everything that changes the reference
image: camera, ambient, materials, objects with their mesh files' contents,
lights, effects; not ``[local]``, ``[expect]`` or the texts), the spp (or
``"converged"`` for a reference converged by measurement: its spp is measured,
not chosen), the variant, the Mitsuba version and this cache's format version.

Each entry is ``KEY.exr`` plus ``KEY.json`` (shape, SHA-256 of the EXR bytes,
plan, render time, and ``noise``: the measured noise figure of a Monte Carlo
reference, see ``converge.Noise``). Both are written to temp files and renamed into place,
EXR first; an entry whose JSON is missing, unreadable or whose hash does not
match its EXR is treated as absent and rendered again.

Location: ``$LIGHTCHECK_CACHE`` or ``.cache/lightcheck`` under the working directory.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
from pathlib import Path

import mitsuba as mi
import numpy as np

FORMAT_VERSION = 4  # 2: multijitter sampler for Monte Carlo references; 3: stress guards (issue 6);
#                    4: Monte Carlo references converged by measurement, noise figure in the JSON


def cache_dir() -> Path:
    """``reference/`` under the cache root (the same root as ``lightcheck.storage.cache_root``)."""
    return Path(os.environ.get("LIGHTCHECK_CACHE", ".cache/lightcheck")) / "reference"


def _file_digest(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def canonical(scene) -> dict:
    """The parts of ``scene`` that determine the reference image, JSON-ready."""
    data = scene.model_dump(mode="json", exclude={"title", "description", "local", "expect",
                                                   "glsl"})
    for obj, raw in zip(data["objects"], scene.objects):
        if raw.file is not None:
            obj["file"] = {"name": Path(raw.file).name, "sha256": _file_digest(raw.file)}
        obj.pop("shading", None)
    data.pop("reference", None)
    return data


def key(scene, spp: int | str, variant: str) -> str:
    payload = {"scene": canonical(scene), "spp": spp, "variant": variant,
               "mitsuba": mi.__version__, "format": FORMAT_VERSION}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


# A small copy of lightcheck.storage.atomic_file: ``reference`` must not import ``lightcheck``.
# Same temp-file naming (``.lightcheck-tmp-*``, so ``storage.clear_stale_temp`` finds leftovers)
# and the same permissions (``0666 & ~umask``).
TMP_PREFIX = ".lightcheck-tmp-"


@contextlib.contextmanager
def _atomic_file(path: Path):
    tmp = path.with_name(f"{TMP_PREFIX}{path.stem}-{secrets.token_hex(4)}{path.suffix}")
    os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)  # (a failure here leaves a temp file for clear_stale_temp)


def load(k: str):
    """(image, metadata) for cache key ``k``, or None if absent or corrupt."""
    directory = cache_dir()
    exr, meta_path = directory / f"{k}.exr", directory / f"{k}.json"
    try:
        meta = json.loads(meta_path.read_text())
        data = exr.read_bytes()
        if hashlib.sha256(data).hexdigest() != meta["sha256"]:
            return None
        image = np.array(mi.Bitmap(str(exr)), dtype=np.float32)[..., :3]
        if list(image.shape) != meta["shape"] or not np.isfinite(image).all():
            return None
    except (OSError, ValueError, KeyError, RuntimeError):
        return None
    return image, meta


def store(k: str, image: np.ndarray, meta: dict) -> None:
    """Write entry ``k`` atomically (EXR, then its JSON with the EXR's hash)."""
    directory = cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    with _atomic_file(directory / f"{k}.exr") as tmp:
        mi.Bitmap(np.ascontiguousarray(image, dtype=np.float32)).write(str(tmp))
        data = tmp.read_bytes()
    meta = dict(meta, shape=list(image.shape), sha256=hashlib.sha256(data).hexdigest())
    with _atomic_file(directory / f"{k}.json") as tmp:
        tmp.write_bytes(json.dumps(meta, indent=1).encode())
