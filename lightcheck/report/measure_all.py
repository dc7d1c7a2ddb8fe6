"""Every scene of a report run measured, or taken whole from the measurement cache
(:mod:`.cards_cache`) and stored there once measured; scene files loaded and validated first."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from lightcheck import scenes
from lightcheck.reference import cache as reference_cache

from ..plumbing.progress import bar as progress_bar
from ..runs import ablate
from ..store import storage
from . import cards_cache
from .measure import clock, measure_scene
from .scene_card import display_path, present


def bars(progress: bool):
    """Progress factory (:func:`lightcheck.progress.bar`): bars on a terminal, lines in a log
    (the report's own bar a line per scene); nothing when ``progress`` is off."""

    def bar(**kwargs):
        return progress_bar(enabled=bool(progress), per_update=kwargs.get("unit") == "scene", **kwargs)

    return bar


def load(paths, resolution) -> list[tuple[Path, object]]:
    """Every scene file loaded and validated (and resized) before anything renders."""
    loaded = []
    for path in paths:
        scene = scenes.load(path)
        if resolution is not None:
            scene = scenes.with_overrides(
                scene, {"camera.resolution": [int(v) for v in resolution]}, name=path.name
            )
        loaded.append((path, scene))
    return loaded


def card_ids(paths) -> list[str]:
    """One card id per scene file, over the whole list (a shard's ids are a single run's)."""
    taken: set[str] = set()
    return [storage.slug(Path(p).stem, taken) for p in paths]


def _measure_one(
    path,
    scene,
    card_id,
    folder: Path,
    bar,
    *,
    repeats: int,
    use_cache: bool,
    with_glsl: bool,
    fits: bool = True,
) -> tuple[object, dict, dict, dict]:
    """Measure and present one scene: (its measurement, card, report.json entry, its phase
    times in ms)."""
    steps = bar(total=1 + len(ablate.SWITCHES) + 3, desc=f"  {path.stem}", leave=False, unit="step")
    try:
        measured = measure_scene(
            path, scene, repeats=repeats, use_cache=use_cache, steps=steps, glsl=with_glsl, fits=fits
        )
        steps.set_postfix_str("images")
        images: dict[str, float] = {}
        with clock(images, "images_ms"):
            card, entry, _ = present(measured, folder, card_id)
        steps.update(1)
    finally:
        steps.close()
    entry["local_renders"] = measured.renders  # moved into timing_ms by the caller
    return measured, card, entry, dict(measured.times, **images)


def _from_cache(cached: cards_cache.Cached, path: Path, k: str) -> tuple[dict, dict]:
    """A cached scene's card and entry, marked as taken from the cache in this run.

    Where the files are (``file``, ``scene_file``) is this run's; the reference and the
    Monte Carlo points count as cached (nothing was rendered); ``measured`` says when, where
    and in how long the scene was measured.
    """
    card, entry = cached.card, cached.entry
    card["file"] = entry["file"] = display_path(path)
    for comparison in (entry.get("comparison"), entry.get("glsl")):
        if comparison is not None:
            comparison["scene_file"] = str(path)
            if comparison.get("reference"):
                comparison["reference"]["cached"] = True
    entry["accuracy"]["monte_carlo"]["cached"] = True
    if card.get("reference"):
        card["reference"]["cached"] = True
    if card.get("accuracy"):
        card["accuracy"]["cached"] = True
    entry["measured"] = {**cached.measured, "from_cache": True, "key": k, "timing_ms": entry.get("timing_ms")}
    card["measured"] = _measured_line(entry["measured"])
    return card, entry


def _measured_line(measured: dict) -> dict:
    """The card's ``measured`` fact: in this run, or when (and where) the cached card was."""
    at = str(measured.get("at", ""))
    return {
        "from_cache": bool(measured.get("from_cache")),
        "at": at.replace("T", " ")[:16],
        "host": measured.get("host"),
    }


def _store(k, card_id: str, card: dict, entry: dict, folder: Path) -> float:
    """Put a presented scene into the card cache; returns the ms it took."""
    start = time.perf_counter()
    cards_cache.store(k, card_id, card, entry, entry["measured"], folder / "scenes" / card_id)
    return (time.perf_counter() - start) * 1e3


def _present_kept(kept, path: Path, card_id: str, folder: Path, mk: str) -> tuple[dict, dict, dict]:
    """A kept measurement (:func:`.cards_cache.take_measurement`) presented again: the card
    code changed, the measuring code did not. (card, entry, phase times); nothing rendered."""
    start = time.perf_counter()
    measurement, measured = kept
    measurement = dataclasses.replace(measurement, path=path)
    card, entry, images_ms = present(measurement, folder, card_id)
    card, entry = _from_cache(cards_cache.Cached(card, entry, measured), path, mk)
    entry["measured"]["card_from_cache"] = False
    return (
        card,
        entry,
        {"measurement_cache_ms": (time.perf_counter() - start) * 1e3 - images_ms, "images_ms": images_ms},
    )


def measure_all(
    loaded,
    ids,
    folder: Path,
    bar,
    *,
    repeats: int,
    use_cache: bool,
    wants_glsl,
    variant: str,
    resolution,
    fits: bool = True,
):
    """Measure and present every scene of ``loaded``: (cards, report.json entries, phase totals).

    With ``use_cache``, a scene whose measurement cache entry (:mod:`.cards_cache`) is whole
    is taken from there; every other one is measured and then stored.
    """
    card_list, entries, phase_totals = [], [], {}
    with bar(total=len(loaded), desc="report", unit="scene") as outer:
        for (path, scene), card_id, with_glsl in zip(loaded, ids, wants_glsl):
            outer.set_postfix_str(path.name)
            start, cpu = time.perf_counter(), time.process_time()
            options = cards_cache.Options(
                variant, repeats, tuple(resolution) if resolution else None, with_glsl, fits
            )
            mk = cards_cache.measurement_key(scene, path, options) if use_cache else None
            k = cards_cache.card_key(mk, card_id) if mk else None
            cached = cards_cache.take(k, card_id, folder / "scenes" / card_id) if k else None
            kept = cards_cache.take_measurement(mk) if mk and cached is None else None
            renders = {"rendered": 0, "reused": 0}
            if cached is not None:  # the card as drawn before
                card, entry = _from_cache(cached, path, k)
                entry["measured"]["card_from_cache"] = True
                times = {"card_cache_ms": (time.perf_counter() - start) * 1e3}
            elif kept is not None:  # the measurement, drawn again
                card, entry, times = _present_kept(kept, path, card_id, folder, mk)
            else:
                measurement, card, entry, times = _measure_one(
                    path,
                    scene,
                    card_id,
                    folder,
                    bar,
                    repeats=repeats,
                    use_cache=use_cache,
                    with_glsl=with_glsl,
                    fits=fits,
                )
                renders = entry.pop("local_renders")
                entry["measured"] = {
                    **cards_cache.measured_now(),
                    "from_cache": False,
                    "card_from_cache": False,
                }
                card["measured"] = _measured_line(entry["measured"])
            entry["timing_ms"] = dict(
                times,
                total_ms=(time.perf_counter() - start) * 1e3,
                total_ms_cpu=(time.process_time() - cpu) * 1e3,
                local_renders=renders,
            )
            if (
                cached is None
                and use_cache
                and entry["comparison"]["reference"].get("key") == reference_cache.key_for(scene, variant)
            ):
                if kept is None:  # the reference is cached now
                    mk = cards_cache.measurement_key(scene, path, options)
                if mk is not None:
                    store_start = time.perf_counter()
                    if kept is None:
                        measured = {
                            "at": entry["measured"]["at"],
                            "host": entry["measured"]["host"],
                            "timing_ms": dict(measurement.times),
                        }
                        cards_cache.store_measurement(mk, measurement, measured)
                    k = cards_cache.card_key(mk, card_id)
                    entry["measured"]["key"] = k
                    entry["measured"]["measurement_key"] = mk
                    _store(k, card_id, card, entry, folder)
                    times["card_store_ms"] = (time.perf_counter() - store_start) * 1e3
                    entry["timing_ms"]["card_store_ms"] = times["card_store_ms"]
            for name, v in times.items():
                phase_totals[name] = phase_totals.get(name, 0.0) + v
            card_list.append(card)
            entries.append(entry)
            outer.update(1)
    return card_list, entries, phase_totals
