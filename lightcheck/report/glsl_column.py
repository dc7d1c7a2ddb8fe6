"""A card's GLSL column: the GLSL render beside the local one, its figures and its times.

A card gets one when the scene has a ``[glsl]`` table (the user's shaders) or the
report was asked for GLSL on every card (``lightcheck report --renderer glsl``,
``report.build(renderer="glsl")``); docs/glsl.md. The column is drawn from a second
:class:`lightcheck.result.Comparison` (the GLSL render against the same reference):

- ``glsl``: the figures (``values``, keyed as ``cards.METRIC_ROWS``), the scene's
  ``[expect]`` checks of the GLSL image (``passed`` per key, ``status``), the times
  (cold / warm to ``ctx.finish()``, set-up) and what ran (shaders, GL renderer);
- a one-rung strip (:func:`lightcheck.report.viewer.strip`): the GLSL image as a
  thumbnail that opens in the card's viewer against the reference, beside the
  scene's own local model.

The card's status stays the local model's; the GLSL checks are shown in the column.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from ..store.result import Comparison
from . import cards, viewer

HINT = (
    "The same scene on OpenGL with GLSL shaders ({shaders}). Click a picture to see it in "
    "the viewer against the reference; the GLSL figures are in the table's GLSL column."
)


def column(g: Comparison, folder: Path, rel: str) -> tuple[dict, dict]:
    """(the card's ``glsl`` entry, the strip for ``card["ladders"]``) of the GLSL comparison ``g``;
    the strip's files go in ``folder`` (the card's own), ``rel`` is its path in the page."""
    info = g.local_info
    d = dict(info.details)
    shaders = "the built-in shaders" if d.get("shaders") == "built-in" else "the scene's [glsl] shaders"
    values = g.metrics.headline.as_dict()  # covered pixels where known, like the local column
    by_metric = {t.metric: t for t in g.thresholds}
    entry = {
        "values": {key: cards.fmt(values.get(key), pattern) for key, _, _, pattern in cards.METRIC_ROWS},
        "passed": {key: by_metric[key].passed if key in by_metric else None for key, *_ in cards.METRIC_ROWS},
        "status": g.status,
        "shaders": shaders if d.get("shaders") == "built-in" else f"{shaders}: {d.get('shaders')}",
        "gl_renderer": d.get("gl_renderer"),
        "supersampling": d.get("supersampling"),
        "cold": cards.fmt_ms(info.timing.cold_ms),
        "warm": cards.fmt_ms(info.timing.warm_ms),
        "runs": len(info.timing.warm_runs),
        "setup": cards.fmt_ms(d.get("setup_ms")),
        "unlike_local": list(d.get("unlike_local", [])),
    }
    rung = SimpleNamespace(name="GLSL", what=entry["shaders"], image=g.local, metrics=g.metrics)
    strip = viewer.strip("GLSL on OpenGL", HINT.format(shaders=shaders), [rung], folder, rel, prefix="glsl")
    return entry, strip
