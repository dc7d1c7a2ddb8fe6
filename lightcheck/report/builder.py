"""``lightcheck report``: the whole comparison, per scene and across the library, in one folder.

For each scene :func:`lightcheck.report.measure.measure_scene` measures the
comparison (the scene's own local model against its cached reference), the
ablation ladder and the accuracy-vs-time sweep, unless the measurement cache
(:mod:`lightcheck.report.cards_cache`) holds the scene unchanged: the cards of
``index.html``, ``report.json`` (every figure; each scene's ``comparison`` is
:meth:`lightcheck.result.Comparison.as_dict`) and ``scenes/<id>/`` with the PNGs.
The folder is built in a hidden sibling and moved into place at the end, so an
interrupted run leaves the previous report whole.

This module is the two entry points, :func:`build` and :func:`merge`; beside it:
:mod:`.measure_all` (load every scene, measure each or take it from the measurement
cache, store what was measured), :mod:`.scene_card` (one measured scene presented: its
card and its ``report.json`` entry) and :mod:`.page` (the library chart, ``index.html``
and ``report.json`` of all of them).
"""

from __future__ import annotations

import datetime
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from lightcheck import scenes

from ..runs import renderers, session
from ..store import storage
from ..store.result import json_safe
from . import atomic, shards
from .measure_all import bars, card_ids, load, measure_all
from .page import failed_renderers, previous_runs, write_page
from .shards import Shard


@dataclass(frozen=True)
class Summary:
    """What a report run produced, for the CLI to print (the same figures as ``report.json``)."""

    index: Path
    scenes: int
    failed: list
    passed: list
    no_thresholds: list
    total_ms: float
    cache: str  # "cold" | "warm" | "mixed"
    failed_renderers: dict = field(default_factory=dict)  # title -> ["local", "glsl"...]


def build(
    scene_paths=None,
    out_dir="reports/latest",
    progress: bool = True,
    resolution=None,
    *,
    variant: str | None = None,
    repeats: int = 3,
    use_cache: bool = True,
    renderer: str | None = None,
    shard: Shard | None = None,
    fits: bool = True,
    workers: int | None = 0,
) -> Summary:
    """Build the report for ``scene_paths`` (default: the whole library) into ``out_dir``.

    ``resolution``: ``(width, height)`` to render every scene at instead of
    its own (tests use a tiny one). ``repeats``: warm runs per timing
    (median). ``use_cache``: take references, sweeps and whole measured scenes
    (:mod:`.cards_cache`) from the cache (``LIGHTCHECK_CACHE``) where present, and store
    what was measured; ``False`` measures and renders everything and stores nothing. Every scene file is loaded and
    validated before anything renders. ``renderer``: which renderers are under test
    (:func:`lightcheck.renderers.gated`): by default the local model, and GLSL on the
    cards of scenes with a ``[glsl]`` table; ``"glsl"``: a GLSL column on every card;
    ``"local"``: the local model only (no GLSL column). A card's status, and
    ``Summary.failed``, fail if any of its renderers fails (``Summary.failed_renderers``
    says which); where any card has a GLSL column, the OpenGL context is checked before
    anything renders (docs/glsl.md). Returns the :class:`Summary`
    (``summary.index`` is the path of ``index.html``).

    ``shard``: measure only this shard's share of the files (:mod:`.shards`);
    report.json is then marked as a shard and ``cards.json`` is written for
    :func:`merge`.

    ``fits``: fit the costly rungs' parameters to the reference and show the fitted cost
    beside the cost as given (docs/fitting.md "In the report"; ``report --no-fit``: not).

    ``workers``: the processes that fit and present the measured scenes beside the renders
    (:mod:`.measure_all`). 0 (the default): none, everything in this process; None: the
    pool where the run has at least ``measure_all.POOL_MIN_SCENES`` scenes (``lightcheck
    report``'s choice); N: N workers. The workers are spawned, so they import the caller's
    main module (Python's multiprocessing rule): a script that asks for a pool runs its own
    code under ``if __name__ == "__main__":``.

    ``out_dir`` is replaced only at the end; if anything fails or the run is
    interrupted, the previous report stays as it was.
    """
    run_start = time.perf_counter()
    started = datetime.datetime.now().astimezone()
    out_dir = Path(out_dir)
    atomic.check_replaceable(out_dir)  # before anything renders: never replace a user's files
    variant = session.start(variant)
    paths = [Path(p) for p in (scene_paths or scenes.library())]
    if not paths:
        raise ValueError("no scene files to report on")
    ids = card_ids(paths)
    marks = {}
    if shard is not None:
        mine = shard.positions(paths)
        marks["shard"] = {
            **shard.as_dict(),
            "positions": mine,
            "from_library": not scene_paths,
            "all_scenes": [p.name for p in paths],
        }
        marks["timing_run"] = {"shard": str(shard)}
        paths, ids = [paths[i] for i in mine], [ids[i] for i in mine]
    loaded = load(paths, resolution)
    if renderer is not None:
        renderers.entry(renderer, under_test=True)  # an unknown name: ValueError, nothing written
    wants_glsl = [
        renderer == "glsl" or (renderer is None and "glsl" in renderers.gated(scene)) for _, scene in loaded
    ]
    if any(wants_glsl):
        renderers.check_setup("glsl")  # a missing driver: GlslSetupError (exit 3), nothing written
    previous = previous_runs(out_dir)
    with atomic.report_folder(out_dir) as folder:
        card_list, entries, phase_totals = measure_all(
            loaded,
            ids,
            folder,
            bars(progress),
            repeats=repeats,
            use_cache=use_cache,
            wants_glsl=wants_glsl,
            variant=variant,
            resolution=resolution,
            fits=fits,
            workers=workers,
        )
        by_status, total_ms, cache_state = write_page(
            folder,
            card_list,
            entries,
            phase_totals,
            started=started,
            run_start=run_start,
            variant=variant,
            resolution=resolution,
            from_library=not scene_paths,
            previous=previous,
            marks=marks,
        )
        if shard is not None:
            storage.write_text(
                folder / shards.CARDS_FILE, json.dumps(json_safe(card_list), allow_nan=False) + "\n"
            )
    return Summary(
        out_dir / "index.html",
        len(entries),
        by_status["fail"],
        by_status["pass"],
        by_status["none"],
        total_ms,
        cache_state,
        failed_renderers(entries),
    )


def merge(shard_dirs, out_dir="reports/latest") -> Summary:
    """One report from shard folders (``build(..., shard=...)`` of 1..N), without rendering.

    The scenes come in the order of one run over all the files; report.json's
    ``merged_from`` lists the shards, and this run's timing adds the shards'
    phases (``shards_ms``: each shard's own total).
    """
    run_start = time.perf_counter()
    started = datetime.datetime.now().astimezone()
    out_dir = Path(out_dir)
    atomic.check_replaceable(out_dir)
    parts = [shards.read(d) for d in shard_dirs]
    shards.check_complete(parts)
    placed = []  # (position in the whole list, card, entry)
    for part in parts:
        positions = part.report["shard"]["positions"]
        entries = part.report["scenes"]
        if not (len(positions) == len(entries) == len(part.cards)):
            raise shards.ShardError(
                f"--merge {part.folder}: report.json and {shards.CARDS_FILE} do not hold the same scenes"
            )
        placed += zip(positions, part.cards, entries)
    placed.sort(key=lambda t: t[0])
    phase_totals: dict[str, float] = {}
    for part in parts:
        for k, v in part.report["timing"]["this_run"].get("phases_ms", {}).items():
            if k != "html_ms":
                phase_totals[k] = phase_totals.get(k, 0.0) + v
    first = parts[0].report
    resolution = first.get("resolution_override")
    marks = {
        "merged_from": [
            {"folder": str(p.folder), **{k: p.report["shard"][k] for k in ("index", "count")}}
            for p in sorted(parts, key=lambda p: p.report["shard"]["index"])
        ],
        "timing_run": {
            "merged": True,
            "shards_ms": [
                p.report["timing"]["this_run"]["total_ms"]
                for p in sorted(parts, key=lambda p: p.report["shard"]["index"])
            ],
        },
    }
    previous = previous_runs(out_dir)
    with atomic.report_folder(out_dir) as folder:
        shards.copy_scene_folders(parts, folder)
        by_status, total_ms, cache_state = write_page(
            folder,
            [c for _, c, _ in placed],
            [e for _, _, e in placed],
            phase_totals,
            started=started,
            run_start=run_start,
            variant=first.get("variant"),
            resolution=resolution,
            from_library=bool(first["shard"].get("from_library")),
            previous=previous,
            marks=marks,
        )
    return Summary(
        out_dir / "index.html",
        len(placed),
        by_status["fail"],
        by_status["pass"],
        by_status["none"],
        total_ms,
        cache_state,
        failed_renderers([e for _, _, e in placed]),
    )
