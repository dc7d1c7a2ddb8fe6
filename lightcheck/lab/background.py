"""The lab's background work, each kind in a child process of its own (docs/lab.md, "Live").

The local image is rendered on the lab's render thread, in the server's process. What is
not the local image runs here, in processes :class:`lightcheck.lab.engine.Worker` spawns
(spawned, not forked: Dr.Jit's and LLVM's threads do not survive a fork), so it never
holds the render thread nor the server's interpreter lock:

- the *reference* process: the reference's set-up and passes (Mitsuba, the physics), and
  the ladder (:func:`ladder_lines`, many local renders);
- the *figures* process: the figures against the reference (:func:`figures`; HDR-FLIP
  holds the interpreter lock for the whole of its 0.6 s at 256x192), the reference's
  noise (:func:`noise`).

Both run at a lower priority (:data:`NICE`), so on a busy machine the local image keeps the
cores. This module imports nothing heavy at the top (the figures process needs no Mitsuba):
the reference's modules are imported by the functions that use them.
"""

from __future__ import annotations

import os

import numpy as np

from ..figures import colormaps, metrics
from ..plumbing import workers
from ..scenes import imaging, limits
from ..store import result

#: How much lower the background processes' priority is than the server's (``os.nice``): on
#: two cores the local image's render, at the server's priority, keeps most of the CPU while a
#: reference pass or HDR-FLIP runs beside it.
NICE = 10
#: Reference renderers a reference process keeps, by physics key (``Worker.REFERENCES``).
KEEP = 8

_hold = None  # tests: an Event a reference pass waits for before it returns (start's ``hold``)
_renderers: dict[str, tuple] = {}


def start(kind: str, variant: str | None, lifted: bool, hold, nice: int) -> None:
    """A background process's set-up (the pool's initializer): it ends with the server's process;
    Ctrl-C is the server's to answer (the process group gets it); the lower priority; the limits
    as the server has them (``--allow-large`` is a context variable, which a child does not
    inherit); and in the ``"reference"`` process Mitsuba's variant (the server's, None: the
    default) and both renderers' plugins."""
    global _hold
    workers.background(nice)  # ends with the server (Ctrl-C ends it through os._exit)
    if lifted:
        os.environ[limits.ENV] = "1"
    _hold = hold
    if kind == "reference":
        from ..runs import session

        session.start(variant)


def ready() -> bool:
    """A no-op: submitted once so that the process starts (and imports) before it is needed."""
    return True


# -- the reference process -------------------------------------------------------------
def _renderer(key: str, scene, spp: int) -> tuple:
    """(the reference renderer of physics ``key``, Monte Carlo or not), made once and kept for
    the :data:`KEEP` newest keys: a Monte Carlo plan renders ``spp`` per pass, a delta-light
    plan once at its own spp (exact up to antialiasing)."""
    if key in _renderers:
        _renderers[key] = _renderers.pop(key)  # the newest used
    else:
        from .. import reference
        from ..reference.plan import plan as reference_plan

        mc = reference_plan(scene, None).monte_carlo
        _renderers[key] = (reference.Renderer(scene, spp=spp if mc else None), mc)
        while len(_renderers) > KEEP:
            _renderers.pop(next(iter(_renderers)))
    return _renderers[key]


def reference_setup(key: str, scene, spp: int) -> tuple[bool, int]:
    """(Monte Carlo or not, the samples per pass) of the reference of ``key``, its renderer made."""
    renderer, mc = _renderer(key, scene, spp)
    return mc, renderer.spp


def render(key: str, scene, spp: int, seed: int) -> np.ndarray:
    """One pass of the reference of ``key`` with seed ``seed`` (its renderer made again if it was
    dropped). A test's hold (:func:`start`) keeps the pass from returning until it is set."""
    image = _renderer(key, scene, spp)[0].render(seed)
    if _hold is not None:
        _hold.wait()
    return image


def ladder_lines(scene, ref) -> list[str]:
    """The ladder's table of ``scene`` against ``ref`` (``lightcheck.ablate``)."""
    from ..runs import ablate

    return ablate.table_lines(ablate.ladder(scene, ref, repeats=1, hdr_flip=False, leftover=False))


# -- the figures process ---------------------------------------------------------------
def figures(local, ref, mask, expect, hdr: bool) -> dict:
    """The figures of ``local`` against ``ref`` over the covered pixels, ``expect``'s thresholds,
    and (without HDR-FLIP) the error map as a PNG data URL."""
    m = metrics.compare(local, ref, hdr_flip=hdr, mask=mask)
    f = m.headline
    out = {
        "figures": {
            "ssim": f.ssim,
            "flip": f.flip,
            "energy": f.energy_ratio,
            **({"hdr_flip": f.hdr_flip} if hdr else {}),
        },
        "coverage": f.coverage,
        "thresholds": [
            {"metric": t.metric, "text": t.describe(), "passed": t.passed}
            for t in result.thresholds(m, expect)
        ],
    }
    if not hdr:
        out["errormap"] = colormaps.png_data_url(colormaps.flip_map_image(m.flip_map).image)
    return out


def noise(even, odd, mask) -> float:
    """1 - SSIM between the two halves of a reference's passes over the covered pixels (the
    reference's own noise figure, as ``reference.converge`` measures it)."""
    return 1.0 - imaging.covered_ssim(even, odd, mask)
