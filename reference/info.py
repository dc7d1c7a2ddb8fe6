"""What a reference render was: the typed record of ``render_cached``'s metadata.

``render_cached`` returns its metadata as a dict (the JSON of the cache entry, plus
``cached``); whoever reads it (the report, ``compare``'s text) reads it through
:meth:`ReferenceInfo.of`, not by string keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from .converge import Noise


@dataclass(frozen=True)
class ReferenceInfo:
    """The reference of a comparison: its plan, what it cost, where it came from, its noise."""

    integrator: str  # "direct", "lc_direct" or "path" (reference.plan)
    spp: int | None  # samples per pixel actually rendered
    reason: str  # why this integrator and spp, in words
    sampler: str = "independent"
    spp_planned: int | None = None
    render_ms: float | None = None  # the render's time (the run that rendered it)
    key: str | None = None  # its reference-cache key (None: not cached)
    cached: bool = False  # taken from the cache in this run
    noise: Noise | None = None  # a Monte Carlo reference's measured noise; None: delta lights

    @classmethod
    def of(cls, meta: Mapping | None) -> "ReferenceInfo | None":
        """The record of ``render_cached``'s metadata ``meta``; None for none (an image given)."""
        if not meta:
            return None
        noise = meta.get("noise")
        return cls(
            integrator=str(meta.get("integrator", "?")),
            spp=meta.get("spp"),
            reason=str(meta.get("reason", "")),
            sampler=str(meta.get("sampler", "independent")),
            spp_planned=meta.get("spp_planned"),
            render_ms=meta.get("render_ms"),
            key=meta.get("key"),
            cached=bool(meta.get("cached")),
            noise=Noise.from_dict(noise) if isinstance(noise, Mapping) else None,
        )
