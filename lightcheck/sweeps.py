"""The accuracy sweep's Monte Carlo points, cached beside the references.

The points (:func:`lightcheck.accuracy.monte_carlo_points`: the powers-of-two
ladder, each count rendered with several seeds and compared with the cached
reference over the covered pixels, the noise floor, and their times) are
deterministic but for the times, and slow: they are cached under ``<cache root>/sweeps/``, keyed by the
reference's cache key and the source of :mod:`lightcheck.accuracy`, with the
date they were measured.
"""

from __future__ import annotations

import datetime
import hashlib
import inspect
import json
from pathlib import Path

from . import accuracy, storage


def cache_path(reference_key: str) -> Path:
    code = hashlib.sha256(inspect.getsource(accuracy).encode()).hexdigest()[:12]
    return storage.cache_root() / "sweeps" / f"{reference_key}-{code}.json"


def monte_carlo(scene, ref, meta: dict, use_cache: bool, progress=None) -> tuple[list, dict]:
    """The Monte Carlo half of the accuracy sweep, from the sweep cache where present.

    ``meta``: the reference's metadata (its ``spp`` is the sweep's last
    count, its ``key`` the cache key). Returns the points and
    ``{"cached": bool, "measured": ISO date}``; ``use_cache=False`` measures again.
    """
    max_spp = int(meta["spp"])
    path = cache_path(meta["key"]) if meta.get("key") else None
    if use_cache and path is not None and path.is_file():
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            points = [accuracy.Point(**p) for p in data["points"]]
            return points, {"cached": True, "measured": data.get("measured")}
        except (OSError, ValueError, TypeError, KeyError):
            pass  # unreadable: measure again
    points = accuracy.monte_carlo_points(scene, ref, max_spp, progress=progress)
    measured = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    if path is not None:
        storage.write_text(path, json.dumps({"measured": measured,
                                             "points": [p.as_dict() for p in points]}))
    return points, {"cached": False, "measured": measured}
