"""The lab's rendering: one page's state, the render thread of the local image, and the
background processes of everything else.

Dr.Jit and Mitsuba are not safe to drive from two threads at once, and the OpenGL
context of the GLSL renderer belongs to the thread that made it: the local image (and
the GLSL image) of every page is rendered on :class:`Worker`'s single render thread, one
at a time, off the event loop. Nothing else runs there: the reference's passes (and the
ladder) run in a reference process, the figures and the reference's noise in a figures
process (``lab.background``), each one job at a time, at a lower priority. So the local
image of a new change never waits for reference work: not for a pass in flight, not for
HDR-FLIP (which, on a thread, held the interpreter lock, and so the render and the event
loop, for the whole of its 0.6 s).

A :class:`Page` is one browser tab's state (its own scene: two tabs never see
each other's changes). A change bumps its generation; the page's loop renders
the newest generation only, and checks between steps (the local image, the
GLSL image, each pass of the reference, the figures) whether a newer change
arrived; a wait for a pass or for figures ends at once when one does. A superseded
step's result is dropped, nothing queues: a background job not yet started is not
started. The reference is rendered again only when the physics changed
(:func:`physics_key`: every key but ``[local]``, the texts and ``[expect]``); a
Monte Carlo reference is refined pass by pass (independent seeds), each pass shown as
it arrives (its noise and the figures against it after 1, 2, 4, 8, ... passes), until
:data:`REFERENCE_PASSES`. A reference belongs to its physics key, not to a tab: the
worker keeps the last few (:meth:`Worker.reference`), so two tabs on the same physics
share one, each pass rendered once, and a tab that comes back to a state finds its
reference as far as it got (a pass in flight when its tab moved on is kept).
"""

from __future__ import annotations

import asyncio
import copy
import json
import multiprocessing
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lightcheck import glsl, localmodel, scenes
from lightcheck.scenes import geometry, limits
from lightcheck.scenes import stage as stage_module

from ..figures import colormaps
from . import background, controls

#: The frame the lab renders (the scene file's own resolution is kept for "save scene").
RESOLUTION = (256, 192)
#: A Monte Carlo reference: this many passes of PASS_SPP samples each, independent seeds (short
#: passes: each shown as it arrives, and a newer change drops what is left of the reference
#: after at most one pass of the reference process's time).
REFERENCE_PASSES, PASS_SPP = 64, 4
#: After a physics change the reference starts only once no newer change came for this long
#: (seconds): a slider being dragged starts no reference for the values it passes (each would
#: take the CPU from the local images of the drag).
REFERENCE_DELAY = 0.15
#: Scene keys that do not change the reference (the local model's table, texts, thresholds).
_NOT_PHYSICS = {"local", "title", "description", "expect", "format", "glsl"}


def physics_key(scene) -> str:
    """What the reference depends on: materials, lights, camera, geometry, effects."""
    return scene.model_dump_json(exclude=_NOT_PHYSICS)


def _stage_key(scene) -> str:
    return scene.model_dump_json(include={"camera", "objects"})


class Superseded(Exception):
    """A newer change arrived: the step's result is dropped."""


class Stopped(Exception):
    """A background process died (killed, out of memory): one message; a new one takes the next job."""


class Worker:
    """The render thread (the local and GLSL images: Dr.Jit, Mitsuba and OpenGL, serialized) and
    two background processes (``lab.background``): the reference's passes and the ladder in one,
    the figures in the other, each one job at a time.

    Stages and covered masks (which depend on the camera and the objects only) are kept for
    the last few frames, on the render thread alone. ``hold`` (tests): an Event made by
    :meth:`event`; while it is clear, a reference pass does not return (the pass is in flight).
    """

    CACHE = 4
    #: references kept, by physics key (the newest used)
    REFERENCES = background.KEEP

    def __init__(self, *, hold=None):
        import mitsuba as mi

        self.render_pool = ThreadPoolExecutor(1, thread_name_prefix="lightcheck-lab-render")
        self._setup = {
            "reference": ("reference", mi.variant(), limits.lifted(), hold, background.NICE),
            "figures": ("figures", None, limits.lifted(), None, background.NICE),
        }
        self._pools = {kind: self._pool(kind) for kind in self._setup}
        for pool in self._pools.values():  # start (and import) now, not at the first reference
            pool.submit(background.ready)
        self._slots = {kind: asyncio.Lock() for kind in self._setup}  # one job in each at a time
        self._stages: dict[str, tuple] = {}
        self._references: dict[tuple, ReferenceState] = {}  # on the event loop alone
        self._kept: set[asyncio.Task] = set()
        self.started = Counter()  # renders and jobs begun, by what they do (tests read it)
        self._rendering = 0  # on the render thread now (counted there)
        self._jobs = 0  # in the background processes now (counted on the event loop)

    @property
    def running(self) -> int:
        """Renders on the thread and jobs in the background processes now."""
        return self._rendering + self._jobs

    @staticmethod
    def event():
        """An Event the background processes can be given (``hold``), set."""
        hold = multiprocessing.get_context("spawn").Event()
        hold.set()
        return hold

    def _pool(self, kind: str) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            1,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=background.start,
            initargs=self._setup[kind],
        )

    def _counted(self, fn, *args):
        self.started[getattr(fn, "__name__", "render")] += 1
        self._rendering += 1
        try:
            return fn(*args)
        finally:
            self._rendering -= 1

    async def render(self, fn, *args):
        """``fn(*args)`` on the render thread."""
        return await asyncio.get_running_loop().run_in_executor(self.render_pool, self._counted, fn, *args)

    async def _job(self, kind: str, wanted, fn, *args):
        """``fn(*args)`` in the ``kind`` process, once the job before it there has ended; None
        (nothing started) if by then ``wanted()`` is false. Cancelling the wait drops a job not yet
        started; a job started runs to its end (the process takes no other meanwhile), its
        result is read by nobody."""
        slot = self._slots[kind]
        await slot.acquire()
        try:
            if not wanted():
                slot.release()
                return None
            job = asyncio.wrap_future(self._pools[kind].submit(fn, *args))
        except BrokenProcessPool:
            slot.release()
            self._pools[kind] = self._pool(kind)
            raise Stopped(f"the {kind} process stopped; a new one is started") from None
        except BaseException:
            slot.release()
            raise
        self.started[fn.__name__] += 1
        self._jobs += 1

        def ended(j):
            self._jobs -= 1
            slot.release()
            if not j.cancelled():
                j.exception()  # read here, so a dropped job's error is no warning

        job.add_done_callback(ended)
        try:
            return await asyncio.shield(job)
        except BrokenProcessPool:
            self._pools[kind] = self._pool(kind)
            raise Stopped(f"the {kind} process stopped; a new one is started") from None

    async def reference_setup(self, key: str, scene) -> tuple[bool, int]:
        return await self._job("reference", lambda: True, background.reference_setup, key, scene, PASS_SPP)

    async def reference_pass(self, key: str, scene, seed: int, wanted) -> np.ndarray | None:
        return await self._job("reference", wanted, background.render, key, scene, PASS_SPP, seed)

    async def ladder(self, scene, ref):
        return await self._job("reference", lambda: True, background.ladder_lines, scene, ref)

    async def figures(self, fn, *args):
        """``fn(*args)`` (one of ``lab.background``'s figures) in the figures process."""
        return await self._job("figures", lambda: True, fn, *args)

    def keep(self, coro) -> asyncio.Task:
        """``coro`` as a task the worker keeps until it ends (one no tab cancels)."""
        task = asyncio.get_running_loop().create_task(coro)
        self._kept.add(task)
        task.add_done_callback(self._kept.discard)
        return task

    def reference(self, key: str, passes: int) -> ReferenceState:
        """The reference of physics ``key`` (refined to ``passes``), one for every tab on it:
        kept for the :data:`REFERENCES` newest keys used."""
        state = self._references.pop((key, passes), None) or ReferenceState(key, limit=passes)
        self._references[(key, passes)] = state
        while len(self._references) > self.REFERENCES:
            self._references.pop(next(iter(self._references)))
        return state

    def close(self) -> None:
        self.render_pool.shutdown(wait=True, cancel_futures=True)
        for pool in self._pools.values():
            pool.shutdown(wait=True, cancel_futures=True)

    # -- on the render thread ------------------------------------------------------------
    def _stage(self, scene):
        key = _stage_key(scene)
        if key not in self._stages:
            if len(self._stages) >= self.CACHE:
                self._stages.pop(next(iter(self._stages)))
            stage = stage_module.load(scene)
            self._stages[key] = (stage, stage_module.covered_mask(scene, stage))
        return self._stages[key]

    def local(self, scene) -> tuple[np.ndarray, np.ndarray]:
        """(the local model's image, the covered mask) of ``scene``."""
        stage, mask = self._stage(scene)
        image = localmodel.Renderer(scene, config=localmodel.resolve(scene.local), stage=stage).render()
        return image, mask

    def glsl(self, scene) -> np.ndarray:
        return glsl.Renderer(scene).render()


@dataclass
class ReferenceState:
    """The reference of one physics key, refined pass by pass; shared by the tabs on that key."""

    key: str
    spp: int = 0  # per pass; 0: not set up yet
    monte_carlo: bool = False
    limit: int = REFERENCE_PASSES
    sums: list = field(default_factory=lambda: [None, None])  # even and odd passes
    passes: int = 0
    #: one pass at a time for every tab on this reference (and its set-up once)
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)

    async def refine(self, worker: Worker, scene, wanted=lambda: True) -> None:
        """Render the next pass in the reference process (the renderer set up first, once). A
        tab that finds another's pass in flight waits for it and then renders the one after,
        so no pass is rendered twice; a pass is kept even if the tab that asked for it has
        moved on meanwhile (it belongs to the key: run this as a task no tab cancels,
        :meth:`Worker.keep`). Nothing is started once ``wanted()`` is false (the tab that
        waited has moved on, or closed)."""
        async with self.lock:
            if not wanted():
                return
            if not self.spp:
                self.monte_carlo, self.spp = await worker.reference_setup(self.key, scene)
            if not self.done:
                image = await worker.reference_pass(self.key, scene, self.passes, wanted)  # seed: the pass
                if image is not None:
                    self.add(image)

    @property
    def done(self) -> bool:
        return self.passes >= (self.limit if self.monte_carlo else 1)

    def add(self, image: np.ndarray) -> None:
        i = self.passes % 2
        self.sums[i] = image if self.sums[i] is None else self.sums[i] + image
        self.passes += 1

    def image(self) -> np.ndarray:
        total = sum(s for s in self.sums if s is not None)
        return (total / self.passes).astype(np.float32)

    def halves(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(the mean of the even passes, of the odd ones), whose difference is the reference's
        own noise figure (``background.noise``); None before two passes or for a delta-light
        reference."""
        if not self.monte_carlo or self.passes < 2:
            return None
        half = self.passes // 2
        return self.sums[0] / (self.passes - half), self.sums[1] / half


#: "save scene" copies the files a scene names from outside the saved file's folder (an asset's
#: meshes in lightcheck's cache, a library scene's meshes) into the folder STEM + this beside it.
FILES_SUFFIX = "_files"


def portable(data: dict, save_to: Path) -> tuple[dict, dict[Path, Path]]:
    """``data`` (a loaded scene's ``model_dump``: its paths absolute) with every file it names (mesh
    files, base-colour textures, GLSL shaders) relative to ``save_to``'s folder, as a scene file
    must name them; a file outside that folder goes to ``STEM_files/`` beside ``save_to``.
    Returns the new data and {file: its copy} (names made unique)."""
    folder = save_to.parent
    copies: dict[Path, Path] = {}

    def relative(given: str) -> str:
        path = Path(given)
        if not path.is_relative_to(folder):
            if path not in copies:
                taken = {c.name for c in copies.values()}
                name = path.name
                for n in range(1, len(copies) + 2):
                    if name not in taken:
                        break
                    name = f"{n}_{path.name}"
                copies[path] = folder / f"{save_to.stem}{FILES_SUFFIX}" / name
            path = copies[path]
        return path.relative_to(folder).as_posix()

    data = copy.deepcopy(data)
    for obj in data["objects"]:
        if obj.get("file"):
            obj["file"] = relative(obj["file"])
    for material in data["materials"].values():
        for key in geometry.TEXTURE_KEYS:
            if material.get(key):
                material[key] = relative(material[key])
    if data.get("glsl"):
        data["glsl"] = {k: relative(v) if k in ("vertex", "fragment") else v for k, v in data["glsl"].items()}
    return data, copies


png_data_url = colormaps.png_data_url  # one definition, beside the colour maps


def exposed(linear: np.ndarray, stops: float) -> str:
    """The linear image at ``stops`` of exposure, sRGB-encoded and clipped, as a PNG data URL."""
    return png_data_url(colormaps.srgb8(linear * np.float32(2.0**stops)))


def _json_number(v):
    return None if isinstance(v, float) and not np.isfinite(v) else v


class Page:
    """One tab: its scene, the images it was last shown, its reference, its render loop.

    ``send(message)`` is an async callable taking a JSON-able dict (the websocket).
    """

    def __init__(
        self,
        scene,
        worker: Worker,
        send,
        *,
        resolution=RESOLUTION,
        glsl_on: bool = False,
        save_to=None,
        passes: int = REFERENCE_PASSES,
    ):
        self.scene = scene  # at the file's own resolution (what "save scene" writes)
        self.passes = passes  # of a Monte Carlo reference
        self.worker = worker
        self.send = send
        self.resolution = list(resolution)
        self.glsl_on = glsl_on or scene.glsl is not None
        self.save_to = save_to
        self.stops = 0.0
        self.gen = 0
        self.images: dict[str, np.ndarray] = {}
        self.mask = None
        self.ref: ReferenceState | None = None
        self._shown: tuple[str, int] | None = None  # the reference this tab showed last: (key, passes)
        self._wake = asyncio.Event()
        self._wake.set()  # the first frame
        self._tasks: set[asyncio.Task] = set()
        self.closed = False

    def _spawn(self, coro) -> None:
        task = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    def close(self) -> None:
        """The tab is gone: cancel what it started (a render already on the thread, or a job
        already in a background process, ends; nothing is started after it)."""
        self.closed = True
        for task in list(self._tasks):
            task.cancel()

    # -- what the page asks --------------------------------------------------------------
    def view(self):
        """The scene as the lab renders it: the lab's resolution."""
        return scenes.with_overrides(self.scene, {"camera.resolution": self.resolution}, name="lab")

    async def hello(self) -> None:
        await self.send(
            {
                "type": "hello",
                "title": self.scene.title,
                "controls": controls.controls(self.scene),
                "glsl": self.glsl_on,
                "resolution": self.resolution,
                "save_to": str(self.save_to) if self.save_to else None,
                "gen": self.gen,
            }
        )

    async def handle(self, message: dict) -> None:
        op = message.get("op")
        if op == "set":
            await self.apply(message.get("changes"))
        elif op == "exposure":
            try:
                self.stops = float(message.get("value", 0.0))
            except (TypeError, ValueError):
                return await self.error("exposure: not a number")
            for name, image in self.images.items():
                await self.send(
                    {"type": "image", "image": name, "src": exposed(image, self.stops), "gen": self.gen}
                )
        elif op == "save":
            await self.save()
        elif op == "ladder":
            self._spawn(self.ladder())
        else:
            await self.error(f"unknown request {str(op)[:40]!r}")

    async def error(self, text: str) -> None:
        await self.send({"type": "error", "message": text})

    async def apply(self, changes) -> None:
        """Apply ``{key: value}`` through ``scenes.with_overrides`` (validated, limits
        included); a change the scene refuses is one message, the state stays as it was."""
        if not isinstance(changes, dict) or not all(isinstance(k, str) for k in changes):
            return await self.error("set: expected {key: value}")
        try:
            new = scenes.with_overrides(self.scene, changes, name="lab")
            scenes.with_overrides(new, {"camera.resolution": self.resolution}, name="lab")
        except (scenes.SceneError, ValueError, TypeError) as exc:
            await self.error(str(exc))
            await self.send(
                {"type": "values", "values": controls.values(self.scene), "gen": self.gen, "revert": True}
            )
            return
        self.scene = new
        self.gen += 1
        self._wake.set()
        await self.send({"type": "values", "values": controls.values(self.scene), "gen": self.gen})

    def toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.scene.model_dump(exclude_none=True, mode="json"))

    async def save(self) -> None:
        if self.save_to is None:
            return await self.error("save: this lab was started without a file to save to")
        import tomli_w

        from ..store import storage

        scenes.loads(self.toml(), name=str(self.save_to))  # the state loads (its paths absolute)
        data, copies = portable(self.scene.model_dump(exclude_none=True, mode="json"), self.save_to)
        text = tomli_w.dumps(data)
        try:
            for source, target in copies.items():  # the files first: the scene never names a missing one
                target.parent.mkdir(parents=True, exist_ok=True)
                storage.write_bytes(target, source.read_bytes())
            where = self.save_to.parent
            scenes.loads(text, name=str(self.save_to), base_dir=where, roots=scenes.roots_of(self.save_to))
            storage.write_text(self.save_to, text)
        except OSError as exc:
            return await self.error(f"save: {self.save_to}: {exc.strerror or exc}")
        await self.send({"type": "saved", "path": str(self.save_to)})

    async def ladder(self) -> None:
        """The ladder's cost of the current state (``lightcheck.ablate.ladder``: each
        approximation switched on in turn from ``physical``, each mistake from ``classic``),
        against the converged reference; dropped if the state changes meanwhile."""
        gen, ref = self.gen, self.ref
        if ref is None or not ref.done or ref.key != physics_key(self.view()):
            return await self.error("ladder: wait until the reference has converged")
        await self.send({"type": "ladder", "lines": None, "gen": gen})
        try:
            lines = await self.worker.ladder(self.view(), ref.image())
        except (scenes.SceneError, ValueError, Stopped) as exc:
            return await self.error(f"ladder: {exc}")
        if gen == self.gen:
            await self.send({"type": "ladder", "lines": lines, "gen": gen})

    # -- the render loop -----------------------------------------------------------------
    async def run(self) -> None:
        """Render the newest state whenever it changes; cancelled when the tab goes away."""
        while True:
            await self._wake.wait()
            self._wake.clear()
            try:
                await self._update(self.gen)
            except Superseded:
                continue
            except (scenes.SceneError, ValueError, Stopped) as exc:  # a limit a renderer checks
                await self.error(str(exc))

    def _check(self, gen: int) -> None:
        if gen != self.gen:
            raise Superseded

    def _wanted(self, gen: int) -> bool:
        return gen == self.gen and not self.closed

    async def _show(self, name: str, image: np.ndarray, gen: int) -> None:
        self.images[name] = image
        await self.send({"type": "image", "image": name, "src": exposed(image, self.stops), "gen": gen})

    async def _update(self, gen: int) -> None:
        view = self.view()
        local, self.mask = await self.worker.render(self.worker.local, view)
        self._check(gen)
        await self._show("local", local, gen)
        if self.glsl_on:
            image = await self.worker.render(self.worker.glsl, view)
            self._check(gen)
            await self._show("glsl", image, gen)
        key = physics_key(view)
        if self.ref is None or self.ref.key != key:  # the physics changed: its reference
            if self.ref is not None:
                await self._pause()  # a drag goes on: wait for where it stops
            self.ref = self.worker.reference(key, self.passes)
            if self.ref.passes:  # rendered (some passes of it) already, by another tab or this one
                await self._show_reference(self.ref, local, gen, measured=True)
        elif not self.ref.done and self.ref.passes:  # a [local] switch mid-refinement
            await self._figures(local, gen)
        ref = self.ref
        while not ref.done:
            # the pass is the key's, not this tab's: a newer change stops the wait, not the pass
            await self._race(self.worker.keep(ref.refine(self.worker, view, lambda: self._wanted(gen))))
            self._check(gen)
            measured = ref.done or ref.passes & (ref.passes - 1) == 0  # figures at 1, 2, 4, 8 ... passes
            await self._show_reference(ref, local, gen, measured)
        if self._shown != (ref.key, ref.passes):  # another tab rendered the last passes meanwhile
            await self._show_reference(ref, local, gen, measured=True)
        await self._figures(local, gen, hdr=True)

    async def _pause(self) -> None:
        """Wait :data:`REFERENCE_DELAY`; a newer change ends the wait at once (Superseded)."""
        try:
            await asyncio.wait_for(self._wake.wait(), REFERENCE_DELAY)
        except asyncio.TimeoutError:
            return
        raise Superseded

    async def _show_reference(self, ref: ReferenceState, local, gen: int, measured: bool) -> None:
        """The reference as far as it got, its noise (when ``measured``) and, while it is
        still refining, the figures against it."""
        await self._show("reference", ref.image(), gen)
        self._shown = (ref.key, ref.passes)
        halves = ref.halves() if measured else None
        noise = await self._figure(background.noise, *halves, self.mask) if halves else None
        self._check(gen)
        await self.send(
            {
                "type": "reference",
                "passes": ref.passes,
                "monte_carlo": ref.monte_carlo,
                "spp": ref.passes * ref.spp,
                "noise": noise,
                "done": ref.done,
                "gen": gen,
            }
        )
        if measured and not ref.done:
            await self._figures(local, gen)

    async def _race(self, job: asyncio.Future, drop: bool = False):
        """``job``'s result; a newer change stops the wait at once (Superseded), and ``drop``
        cancels the job then (a background job not started yet is not started)."""
        woken = asyncio.ensure_future(self._wake.wait())
        try:
            await asyncio.wait({job, woken}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            woken.cancel()
            if not job.done():
                if drop:
                    job.cancel()
                job.add_done_callback(lambda j: j.cancelled() or j.exception())  # read by nobody
        if not job.done():
            raise Superseded
        return job.result()

    async def _figure(self, fn, *args):
        """``fn(*args)`` in the figures process; a newer change stops the wait at once (Superseded:
        its local image need not wait for HDR-FLIP), the result is then dropped."""
        return await self._race(asyncio.ensure_future(self.worker.figures(fn, *args)), drop=True)

    async def _figures(self, local, gen: int, hdr: bool = False) -> None:
        """The figures of ``local`` against the current reference (HDR-FLIP, which costs more
        than the rest together, once the reference is done)."""
        for with_hdr in (False, True) if hdr else (False,):
            out = await self._figure(
                background.figures, local, self.ref.image(), self.mask, self.scene.expected, with_hdr
            )
            self._check(gen)
            out["figures"] = {k: _json_number(v) for k, v in out["figures"].items()}
            await self.send({"type": "figures", "gen": gen, "final": with_hdr, **out})


def dumps(message: dict) -> str:
    return json.dumps(message, allow_nan=False)
