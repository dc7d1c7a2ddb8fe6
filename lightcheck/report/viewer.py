"""What a card's viewer needs on disk: the linear pixels of each image, and a strip per ladder.

The viewer (``templates/viewer.html.j2``, ``report.js``) shows one local
image against the reference under a shared exposure, from the linear data
(:mod:`lightcheck.report.hdr`). The scene's own local model is the default;
each rung of a ladder is a thumbnail (its sRGB PNG) that opens in the viewer
against the same reference.

A ladder here is generic: a title, a sentence on how to read it, and a list
of rung-like objects with ``name``, ``image`` (linear ``H x W x 3``),
``metrics`` (:class:`lightcheck.metrics.Metrics`) and optionally ``what``.
The approximations ladder is one (:func:`lightcheck.ablate.ladder`); a
ladder of mistakes is another.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..figures.colormaps import srgb8
from ..store import storage
from ..store.storage import write_png
from . import hdr


def pair(folder: Path, rel: str, local: np.ndarray, reference: np.ndarray) -> dict:
    """Write the linear pixels of a card's local and reference images; their page paths."""
    return {
        "local": hdr.write(folder, rel, "local", local),
        "reference": hdr.write(folder, rel, "reference", reference),
    }


def _pixels(m) -> str:
    """Which pixels a rung's headline figures are over: ``covered`` or ``full-frame``."""
    return "covered" if m.covered is not None else "full-frame"


def strip(title: str, hint: str, rungs, folder: Path, rel: str, *, prefix: str, baseline=None) -> dict:
    """One ladder as thumbnails: each rung's sRGB PNG, its linear pixels and its figures.

    ``prefix`` keeps the files of two ladders apart (``approx``, ``mistake``).
    ``baseline``: the rung the others are measured against (its costs are not
    shown); ``None``: figures against the reference only.
    """
    folder = Path(folder)
    taken: set[str] = set()
    out = []
    for r in rungs:
        name = f"{prefix}-{storage.slug(r.name, taken)}"
        image = np.asarray(r.image, dtype=np.float32)
        write_png(folder / f"{name}.png", srgb8(image))
        m = r.metrics.headline  # over the covered pixels, like the card's table
        figures = [(f"{_pixels(r.metrics)} SSIM", f"{m.ssim:.3f}"), ("FLIP", f"{m.flip:.3f}")]
        if baseline is not None and r is not baseline:
            figures.append(("\u0394FLIP", f"{m.flip - baseline.metrics.headline.flip:+.3f}"))
        out.append(
            {
                "name": r.name,
                "what": getattr(r, "what", "") or "",
                "image": f"{rel}/{name}.png",
                "hdr": hdr.write(folder, rel, name, image),
                "figures": figures,
                "baseline": r is baseline,
            }
        )
    return {"title": title, "hint": hint, "rungs": out}


#: Each ladder's strip: (file prefix, title, what a rung is).
LADDER_STRIPS = {
    "physical": (
        "approx",
        "The approximations, one at a time",
        "Each rung is the physical preset with one approximation of the classic model "
        "switched on; classic is all of them.",
    ),
    "classic": (
        "mistake",
        "The mistakes the lecture warns about, one at a time",
        "Each rung is the classic preset (the lecture as taught, done right) with one "
        "mistake made; naive is all of them.",
    ),
}


def ladder_strip(lad, folder: Path, rel: str) -> dict:
    """A ladder of :mod:`lightcheck.ablate` (either one, by its ``base``) as a strip."""
    prefix, title, rung = LADDER_STRIPS[lad.base]
    hint = (
        f"{rung} Click a picture to see it in the viewer against the reference. "
        f"\u0394FLIP: against the {lad.base} rung, positive = worse."
    )
    return strip(title, hint, lad.rungs, folder, rel, prefix=prefix, baseline=lad.baseline)
