"""The accuracy sweep's Monte Carlo points, cached beside the references.

The points (:func:`lightcheck.accuracy.monte_carlo_points`: the powers-of-two
ladder, each count rendered with several seeds and compared with the cached
reference over the covered pixels, up to where the report has what it reads;
the noise floor; and their times) are deterministic but for the times, and
slow: they are cached under ``<cache root>/sweeps/``, keyed by the
reference's cache key and the source of :mod:`lightcheck.accuracy`, with the
date they were measured and the local error the ladder stopped at.
"""

from __future__ import annotations

import datetime
from pathlib import Path

from ..scenes import diskcache
from ..store import storage
from . import accuracy


def cache_path(reference_key: str) -> Path:
    code = diskcache.code_fingerprint([accuracy])[:12]
    return storage.cache_root() / "sweeps" / f"{reference_key}-{code}.json"


def _complete(points: list, local_error: float | None, top: int) -> bool:
    """Does a cached ladder reach what this run reads from it (the match for this local error,
    the flat part, or its top count)? A ladder stopped for a larger local error does not."""
    mc = [p for p in points if p.family == "monte carlo"]
    floor = next((p for p in points if p.family == "noise floor"), None)
    return bool(mc) and (mc[-1].spp >= top or accuracy.ladder_done(mc, local_error, floor))


def monte_carlo(
    scene,
    ref,
    meta: dict,
    use_cache: bool,
    progress=None,
    local_error: float | None = None,
    mask=None,
) -> tuple[list, dict]:
    """The Monte Carlo half of the accuracy sweep, from the sweep cache where present.

    ``meta``: the reference's metadata (its ``spp`` the ladder's top count unless
    its ``noise`` has the halves, which are then the floor; its ``key`` the cache
    key). ``local_error``: the best local model's 1 - SSIM, where the ladder may stop
    (:func:`lightcheck.accuracy.ladder_done`); a cached ladder that stopped short of
    it is measured again. ``mask``: the scene's covered pixels where the caller has them.
    Returns the points and ``{"cached": bool, "measured": ISO
    date}``; ``use_cache=False`` measures again.
    """
    max_spp = int(meta["spp"])
    noise = meta.get("noise")
    top = accuracy.ladder_top(noise, max_spp)
    path = cache_path(meta["key"]) if meta.get("key") else None
    if use_cache and path is not None:
        data = diskcache.load_json(
            path, lambda d: (d.get("measured"), [accuracy.Point(**p) for p in d["points"]])
        )
        if data is not None and _complete(
            data[1], local_error, accuracy.spp_ladder(meta.get("sampler", "independent"), top)[-1]
        ):
            return data[1], {"cached": True, "measured": data[0]}  # else damaged or short: measure
    points = accuracy.monte_carlo_points(
        scene, ref, max_spp, progress=progress, local_error=local_error, noise=noise, mask=mask
    )
    measured = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    if path is not None:
        diskcache.store_json(
            path,
            {"measured": measured, "local_error": local_error, "points": [p.as_dict() for p in points]},
            "the sweep cache",
        )
    return points, {"cached": False, "measured": measured}
