"""The lab's rendering: one page's state, and the one thread every render runs on.

Dr.Jit and Mitsuba are not safe to drive from two threads at once, and the
OpenGL context of the GLSL renderer belongs to the thread that made it: every
render of every page runs on :class:`Worker`'s single thread, one at a time,
off the event loop. The figures (numpy and FLIP, no Dr.Jit) run on a second
single thread, so a render need not wait for them.

A :class:`Page` is one browser tab's state (its own scene: two tabs never see
each other's changes). A change bumps its generation; the page's loop renders
the newest generation only, and checks between steps (the local image, the
GLSL image, each pass of the reference, the figures) whether a newer change
arrived: a superseded step's result is dropped, nothing queues. The reference
is rendered again only when the physics changed (:func:`physics_key`: every key
but ``[local]``, the texts and ``[expect]``); a Monte Carlo reference is
refined pass by pass (independent seeds), each pass shown as it arrives (its
noise and the figures against it after 1, 2, 4, 8, ... passes), until
:data:`REFERENCE_PASSES`. A reference belongs to its physics key, not to a tab:
the worker keeps the last few (:meth:`Worker.reference`), so two tabs on the same
physics share one, each pass rendered once, and a tab that comes back to a state
finds its reference as far as it got.
"""

from __future__ import annotations

import asyncio
import copy
import json
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lightcheck import glsl, localmodel, reference, scenes
from lightcheck.reference.plan import plan as reference_plan
from lightcheck.scenes import stage as stage_module

from ..figures import colormaps, metrics
from ..store import result
from . import controls

#: The frame the lab renders (the scene file's own resolution is kept for "save scene").
RESOLUTION = (256, 192)
#: A Monte Carlo reference: this many passes of PASS_SPP samples each, independent seeds (short
#: passes: a change waits for the pass already on the render thread).
REFERENCE_PASSES, PASS_SPP = 64, 4
#: After a physics change the reference starts only once no newer change came for this long
#: (seconds): a slider being dragged never waits behind a reference pass.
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


class Worker:
    """One thread for Dr.Jit, Mitsuba and OpenGL (every render, serialized), one for the figures.

    Stages and covered masks (which depend on the camera and the objects only) are kept for
    the last few frames, on the render thread alone.
    """

    CACHE = 4
    #: references kept, by physics key (the newest used)
    REFERENCES = 8

    def __init__(self):
        self.render_pool = ThreadPoolExecutor(1, thread_name_prefix="lightcheck-lab-render")
        self.figure_pool = ThreadPoolExecutor(1, thread_name_prefix="lightcheck-lab-figures")
        self._stages: dict[str, tuple] = {}
        self._references: dict[tuple, ReferenceState] = {}  # on the event loop alone
        self.started = Counter()  # renders begun, by what they render (tests read it)
        self.running = 0  # renders on the thread now

    def _counted(self, fn, *args):
        self.started[getattr(fn, "__name__", "render")] += 1
        self.running += 1
        try:
            return fn(*args)
        finally:
            self.running -= 1

    async def render(self, fn, *args):
        return await asyncio.get_running_loop().run_in_executor(self.render_pool, self._counted, fn, *args)

    async def figures(self, fn, *args):
        return await asyncio.get_running_loop().run_in_executor(self.figure_pool, fn, *args)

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
        self.figure_pool.shutdown(wait=True, cancel_futures=True)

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

    def reference_setup(self, scene):
        """(the reference renderer, Monte Carlo or not) for ``scene``: a Monte Carlo plan renders
        PASS_SPP per pass; a delta-light plan once at its own spp (exact up to antialiasing)."""
        mc = reference_plan(scene, None).monte_carlo
        return reference.Renderer(scene, spp=PASS_SPP if mc else None), mc


@dataclass
class ReferenceState:
    """The reference of one physics key, refined pass by pass; shared by the tabs on that key."""

    key: str
    renderer: object = None
    monte_carlo: bool = False
    limit: int = REFERENCE_PASSES
    sums: list = field(default_factory=lambda: [None, None])  # even and odd passes
    passes: int = 0
    #: one pass at a time for every tab on this reference (and its set-up once)
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)

    async def refine(self, worker: Worker, scene, wanted=lambda: True) -> None:
        """Render the next pass on the render thread (the renderer set up first, once). A tab
        that finds another's pass in flight waits for it and then renders the one after,
        so no pass is rendered twice; a pass is kept even if the tab that asked for it has
        moved on meanwhile (it belongs to the key). Nothing is started once ``wanted()`` is
        false (the tab that waited has moved on)."""
        async with self.lock:
            if not wanted():
                return
            if self.renderer is None:
                self.renderer, self.monte_carlo = await worker.render(worker.reference_setup, scene)
            if not self.done and wanted():
                self.add(await worker.render(self.renderer.render, self.passes))  # seed: the pass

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

    def noise(self, mask) -> float | None:
        """1 - SSIM between the two halves (even and odd passes) over the covered pixels, the
        reference's own noise figure (``reference.converge``); None before two passes or
        for a delta-light reference."""
        if not self.monte_carlo or self.passes < 2:
            return None
        half = self.passes // 2
        odd = self.sums[1] / half
        even = self.sums[0] / (self.passes - half)
        return 1.0 - reference.converge.covered_ssim(even, odd, mask)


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
        if material.get("base_color_texture"):
            material["base_color_texture"] = relative(material["base_color_texture"])
    if data.get("glsl"):
        data["glsl"] = {k: relative(v) if k in ("vertex", "fragment") else v for k, v in data["glsl"].items()}
    return data, copies


png_data_url = colormaps.png_data_url  # one definition, beside the colour maps


def exposed(linear: np.ndarray, stops: float) -> str:
    """The linear image at ``stops`` of exposure, sRGB-encoded and clipped, as a PNG data URL."""
    return png_data_url(colormaps.srgb8(linear * np.float32(2.0**stops)))


def _figures(local, ref, mask, expect, hdr: bool) -> dict:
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
        out["errormap"] = png_data_url(colormaps.flip_map_image(m.flip_map).image)
    return out


def _ladder_lines(scene, ref) -> list[str]:
    from ..runs import ablate

    return ablate.table_lines(ablate.ladder(scene, ref, repeats=1, hdr_flip=False, leftover=False))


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
        self._wake = asyncio.Event()
        self._wake.set()  # the first frame
        self._tasks: set[asyncio.Task] = set()

    def _spawn(self, coro) -> None:
        task = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    def close(self) -> None:
        """The tab is gone: cancel what it started (a render already on the thread ends)."""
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
            lines = await self.worker.render(_ladder_lines, self.view(), ref.image())
        except (scenes.SceneError, ValueError) as exc:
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
            except (scenes.SceneError, ValueError) as exc:  # a limit a renderer checks
                await self.error(str(exc))

    def _check(self, gen: int) -> None:
        if gen != self.gen:
            raise Superseded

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
            await ref.refine(self.worker, view, lambda: gen == self.gen)
            self._check(gen)
            measured = ref.done or ref.passes & (ref.passes - 1) == 0  # figures at 1, 2, 4, 8 ... passes
            await self._show_reference(ref, local, gen, measured)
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
        noise = await self._figure(ref.noise, self.mask) if measured else None
        self._check(gen)
        await self.send(
            {
                "type": "reference",
                "passes": ref.passes,
                "monte_carlo": ref.monte_carlo,
                "spp": ref.passes * ref.renderer.spp,
                "noise": noise,
                "done": ref.done,
                "gen": gen,
            }
        )
        if measured and not ref.done:
            await self._figures(local, gen)

    async def _figure(self, fn, *args):
        """``fn(*args)`` on the figure thread; a newer change stops the wait at once (Superseded:
        its local image need not wait for HDR-FLIP), the result is then dropped."""
        job = asyncio.ensure_future(self.worker.figures(fn, *args))
        woken = asyncio.ensure_future(self._wake.wait())
        try:
            await asyncio.wait({job, woken}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            woken.cancel()
            if not job.done():  # dropped: its end (or error) is read by nobody
                job.add_done_callback(lambda j: j.cancelled() or j.exception())
        if not job.done():
            raise Superseded
        return job.result()

    async def _figures(self, local, gen: int, hdr: bool = False) -> None:
        """The figures of ``local`` against the current reference (HDR-FLIP, which costs more
        than the rest together, once the reference is done)."""
        for with_hdr in (False, True) if hdr else (False,):
            out = await self._figure(
                _figures, local, self.ref.image(), self.mask, self.scene.expected, with_hdr
            )
            self._check(gen)
            out["figures"] = {k: _json_number(v) for k, v in out["figures"].items()}
            await self.send({"type": "figures", "gen": gen, "final": with_hdr, **out})


def dumps(message: dict) -> str:
    return json.dumps(message, allow_nan=False)
