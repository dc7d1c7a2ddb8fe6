"""Every scene of a report run measured, or taken whole from the measurement cache
(:mod:`.cards_cache`) and stored there once measured; scene files loaded and validated first.

**The schedule** (docs/benchmarks.md, "The cold report's schedule"): this process renders
(the reference, the ladders, the sweep: Dr.Jit and FLIP on every core), and each measured
scene's fits and card (:func:`finish`: the fits on one Dr.Jit thread, the charts and PNGs)
go to a pool of :data:`WORKERS` processes at the lowest priority (niceness
:data:`WORKER_NICENESS`), so they run beside the next scenes' renders on the CPU those
leave idle, and never take it from them: the renders' timings on the cards stay what they
were measured as alone (on a machine already busy with other work, :data:`BUSY_LOAD`, at
the report's own priority). Each worker takes one job at a time; once the last scene is rendered,
the jobs no worker has taken run in this process, beside the workers' last ones, and the
workers get this process's priority back where the system allows it. The cards, report.json and the caches are the same as a serial
run's (``tests/test_report_pool.py``); only the fits' and images' times are taken in the
workers.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import time
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from lightcheck import scenes
from lightcheck.reference import cache as reference_cache

from ..plumbing.progress import bar as progress_bar
from ..plumbing.workers import background
from ..runs import ablate
from ..store import storage
from ..store.result import pickled
from . import cards_cache
from .measure import SceneMeasurement, clock, fit_ladder, measure_scene
from .scene_card import display_path, present

#: Processes beside the report's own that fit and present the measured scenes (at most the
#: CPU count); a run of fewer than :data:`POOL_MIN_SCENES` scenes does it all in
#: the report's own process (a worker costs about 2 s of start-up: Mitsuba and Dr.Jit).
WORKERS = 2
POOL_MIN_SCENES = 3

#: The workers' niceness: the lowest priority, so a fit runs on the CPU the renders leave
#: idle (Python between kernels, single-threaded figures) and the renders' timed runs keep
#: the machine they had alone.
WORKER_NICENESS = 19

#: A machine whose load average is at least this many times its CPU count when the pool
#: starts is busy with other work: there a niced worker gets almost no CPU (about 1.5% of a
#: core beside each process at niceness 0), and a fit's wall-clock cap (measure.FIT_BUDGET_S)
#: comes near (a 2 s fit took 294 s at load 8 to 13), while the renders' timings are the
#: load's anyway; the workers then run at the report's own priority.
BUSY_LOAD = 2.0


def worker_niceness(load: float, cpus: int) -> int:
    """The workers' niceness increment: :data:`WORKER_NICENESS`, or 0 on a busy machine."""
    return 0 if load >= BUSY_LOAD * max(cpus, 1) else WORKER_NICENESS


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


def finish(measured: SceneMeasurement, folder: Path, card_id: str, *, use_cache: bool, fits: bool):
    """What a measured scene needs after its renders: its fits (:func:`.measure.fit_ladder`)
    and its card (:func:`.scene_card.present`: charts, PNGs). Runs in a pool worker or inline.

    Returns (the fits, card, report.json entry, phase times in ms: ``fit_ms``, ``images_ms``,
    each with ``_cpu``, and ``finish_ms`` / ``finish_ms_cpu``: the whole job, to add to the
    scene's total)."""
    times: dict[str, float] = {}
    with clock(times, "finish_ms"):
        fitted: list = []
        if fits:
            with clock(times, "fit_ms"):
                fitted = fit_ladder(measured.scene, measured.comparison, measured.ladder.as_dict(), use_cache)
        measured = dataclasses.replace(measured, fits=fitted, times={**measured.times, **times})
        with clock(times, "images_ms"):
            card, entry, _ = present(measured, folder, card_id)
    return fitted, card, entry, times


def _finish_pickled(measured: bytes, folder: Path, card_id: str, *, use_cache: bool, fits: bool):
    """:func:`finish` in a worker: the measurement comes pickled (``result.pickled``: its
    read-only mappings, which pickle refuses, as dicts that load read-only again)."""
    return finish(pickle.loads(measured), folder, card_id, use_cache=use_cache, fits=fits)


def _worker_start(variant: str, niceness: int) -> None:
    """A pool worker (``plumbing.workers.background``: it ends with the report, Ctrl-C is the
    report's to handle, the lowest priority), with the report's Mitsuba variant."""
    from ..runs import session

    background(niceness)
    session.start(variant)


class _Inline:
    """The pool's interface, run in this process (a small run, or ``workers=0``)."""

    def submit_finish(self, measured: SceneMeasurement, *args, **kwargs) -> Future:
        done: Future = Future()
        try:
            done.set_result(finish(measured, *args, **kwargs))
        except BaseException as exc:  # re-raised by result(), as a worker's would be
            done.set_exception(exc)
        return done

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        pass

    def end(self) -> None:
        pass


class _Pool(ProcessPoolExecutor):
    """``workers`` spawned processes (not forked: this process runs Dr.Jit's and FLIP's threads)."""

    def __init__(self, workers: int, variant: str):
        super().__init__(
            max_workers=workers,
            mp_context=get_context("spawn"),
            initializer=_worker_start,
            initargs=(variant, worker_niceness(os.getloadavg()[0], os.cpu_count() or 1)),
        )

    def submit_finish(self, measured: SceneMeasurement, *args, **kwargs) -> Future:
        return self.submit(_finish_pickled, pickled(measured), *args, **kwargs)

    def _workers(self) -> list:
        # ProcessPoolExecutor names its processes only privately (a public way from 3.14)
        return list((getattr(self, "_processes", None) or {}).values())

    def end(self) -> None:
        """Stop now (the report failed or was interrupted): the jobs left are not waited for."""
        for process in self._workers():
            process.terminate()
        self.shutdown(wait=True, cancel_futures=True)

    def hurry(self) -> None:
        """The renders are done: the workers' priority back to this process's where the system
        allows it (lowering a niceness needs the privilege to; else they stay niced)."""
        mine = os.getpriority(os.PRIO_PROCESS, 0)
        for process in self._workers():
            try:
                os.setpriority(os.PRIO_PROCESS, process.pid, mine)
            except OSError:
                pass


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
) -> SceneMeasurement:
    """Measure one scene here: its renders and figures, not its fits (:func:`finish`)."""
    steps = bar(total=1 + len(ablate.SWITCHES) + 3, desc=f"  {path.stem}", leave=False, unit="step")
    try:
        measured = measure_scene(
            path, scene, repeats=repeats, use_cache=use_cache, steps=steps, glsl=with_glsl, fits=False
        )
        steps.update(1)
    finally:
        steps.close()
    return measured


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
    workers: int | None = None,
):
    """Measure and present every scene of ``loaded``: (cards, report.json entries, phase totals).

    With ``use_cache``, a scene whose measurement cache entry (:mod:`.cards_cache`) is whole
    is taken from there; every other one is measured and then stored. ``workers``: the pool's
    processes for the fits and cards (the module's docstring; None: :data:`WORKERS` where at
    least :data:`POOL_MIN_SCENES` scenes are in the run, else 0; 0: all in this process).
    """
    if workers is None:
        workers = min(WORKERS, os.cpu_count() or 1) if len(loaded) >= POOL_MIN_SCENES else 0
    card_list, entries, phase_totals = [], [], {}
    pending: list[dict] = []  # in the scenes' order, each waiting for its card (or done)
    pool: _Pool | None = None

    def busy() -> int:
        return sum(1 for it in pending if it.get("job") is not None and not it["job"].done())

    def feed(final: bool) -> None:
        """Each measured scene's fits and card (:func:`finish`), in order, to an idle worker
        (at most one job per worker, so none waits in the pool's queue); with no workers, here
        at once; ``final`` (the renders are done): here, where no worker is idle."""
        nonlocal pool
        for it in pending:
            if not it.get("waiting"):
                continue
            args = (folder, it["card_id"])
            if workers > 0 and busy() < workers:
                if pool is None:
                    pool = _Pool(workers, variant)
                it["job"] = pool.submit_finish(it["measurement"], *args, use_cache=use_cache, fits=fits)
            elif workers == 0 or final:
                it["job"] = _Inline().submit_finish(it["measurement"], *args, use_cache=use_cache, fits=fits)
            else:
                return
            it["waiting"] = False

    def settle(item: dict, wait: bool) -> bool:
        """The front scene's card, entry and caches, once its job is done (``wait``: block)."""
        job = item.get("job")
        if item.get("waiting") or (job is not None and not wait and not job.done()):
            return False
        if job is not None:
            fitted, card, entry, done_times = job.result()
            measurement = item["measurement"]
            measurement = dataclasses.replace(
                measurement,
                fits=fitted,
                times={**measurement.times, **{k: v for k, v in done_times.items() if k.startswith("fit_")}},
            )
            images = {k: v for k, v in done_times.items() if k.startswith("images_")}
            item.update(
                card=card, entry=entry, measurement=measurement, times={**measurement.times, **images}
            )
            entry["measured"] = {**item["measured_at"], "from_cache": False, "card_from_cache": False}
            card["measured"] = _measured_line(entry["measured"])
            item["total_ms"] += done_times["finish_ms"]
            item["total_ms_cpu"] += done_times["finish_ms_cpu"]
        _settled(item, folder, use_cache, variant)
        for name, v in item["times"].items():
            phase_totals[name] = phase_totals.get(name, 0.0) + v
        card_list.append(item["card"])
        entries.append(item["entry"])
        return True

    try:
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
                item: dict = {
                    "path": path,
                    "scene": scene,
                    "card_id": card_id,
                    "options": options,
                    "mk": mk,
                    "cached": cached,
                    "kept": kept,
                    "renders": {"rendered": 0, "reused": 0},
                }
                if cached is not None:  # the card as drawn before
                    card, entry = _from_cache(cached, path, k)
                    entry["measured"]["card_from_cache"] = True
                    item.update(
                        card=card, entry=entry, times={"card_cache_ms": (time.perf_counter() - start) * 1e3}
                    )
                elif kept is not None:  # the measurement, drawn again
                    card, entry, times = _present_kept(kept, path, card_id, folder, mk)
                    item.update(card=card, entry=entry, times=times)
                else:
                    measurement = _measure_one(
                        path,
                        scene,
                        card_id,
                        folder,
                        bar,
                        repeats=repeats,
                        use_cache=use_cache,
                        with_glsl=with_glsl,
                    )
                    item.update(
                        measurement=measurement,
                        waiting=True,
                        measured_at=cards_cache.measured_now(),
                        renders=measurement.renders,
                    )
                item["total_ms"] = (time.perf_counter() - start) * 1e3
                item["total_ms_cpu"] = (time.process_time() - cpu) * 1e3
                pending.append(item)
                feed(final=False)
                while pending and settle(pending[0], wait=False):
                    pending.pop(0)
                outer.update(1)
            # The renders are done: the workers at this process's priority where allowed, and
            # the jobs no worker has taken run here (on a busy machine niced workers get
            # little CPU).
            if pool is not None:
                pool.hurry()
            feed(final=True)
            while pending:
                settle(pending.pop(0), wait=True)
    except BaseException:
        if pool is not None:
            pool.end()
        raise
    if pool is not None:
        pool.shutdown(wait=True)
    return card_list, entries, phase_totals


def _settled(item: dict, folder: Path, use_cache: bool, variant: str) -> None:
    """A scene whose card is drawn: its timing, and (measured with a cached reference) the
    measurement and the card stored in the cache."""
    entry, card, times, scene = item["entry"], item["card"], item["times"], item["scene"]
    entry["timing_ms"] = dict(
        times,
        total_ms=item["total_ms"],
        total_ms_cpu=item["total_ms_cpu"],
        local_renders=item["renders"],
    )
    cached, kept, mk = item["cached"], item["kept"], item["mk"]
    if (
        cached is None
        and use_cache
        and entry["comparison"]["reference"].get("key") == reference_cache.key_for(scene, variant)
    ):
        if kept is None:  # the reference is cached now
            mk = cards_cache.measurement_key(scene, item["path"], item["options"])
        if mk is not None:
            store_start = time.perf_counter()
            if kept is None:
                measurement = item["measurement"]
                measured = {
                    "at": entry["measured"]["at"],
                    "host": entry["measured"]["host"],
                    "timing_ms": dict(measurement.times),
                }
                cards_cache.store_measurement(mk, measurement, measured)
            k = cards_cache.card_key(mk, item["card_id"])
            entry["measured"]["key"] = k
            entry["measured"]["measurement_key"] = mk
            _store(k, item["card_id"], card, entry, folder)
            times["card_store_ms"] = (time.perf_counter() - store_start) * 1e3
            entry["timing_ms"]["card_store_ms"] = times["card_store_ms"]
