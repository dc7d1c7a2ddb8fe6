"""The renderers lightcheck knows, behind one small protocol, and the one registry of them.

A renderer is set up for one scene at construction (stage loaded, data
uploaded) and then renders frames:

- ``render() -> np.ndarray``: one frame, linear float32 RGB ``(H, W, 3)``;
- ``spp``: the samples per pixel it really takes;
- ``describe() -> dict`` (optional): what it is and how it was configured;
- ``shade_rays(o, d)`` (optional, for tests): the colour seen along rays
  with origins ``o`` and directions ``d``.

:data:`RENDERERS` maps each name to its :class:`Entry`, registered once
(:func:`register`): how to make it, and, for a renderer *under test* (one
that is put against the reference), how to time it, when a scene puts it
under test without being asked (:meth:`Entry.gates`), and what must be set
up first. ``lightcheck render --renderer`` offers every name; ``compare``,
``report`` and the pytest plugin read the renderers under test from here
(:func:`under_test_names`, :func:`gated`). Adding a renderer is one
:func:`register` call; see docs/architecture.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from lightcheck import glsl, localmodel, reference

from ..figures.timing import cold_and_warm, kernel_operations
from ..store.result import RenderInfo


class Renderer(Protocol):
    spp: int

    def render(self) -> np.ndarray: ...


@dataclass(frozen=True)
class Entry:
    """One renderer of the registry.

    ``make(scene, spp=None, config=None) -> Renderer`` (``spp`` is the reference's; the
    local model and GLSL take the scene's ``camera.spp``; ``config`` is the renderer's
    own). A renderer under test also has ``timed(scene, config, repeats, renders) ->
    (image, RenderInfo)`` (timed cold and warm; ``renders``: a
    :class:`lightcheck.local_renders.LocalRenders` it may reuse) and ``gates(scene)``:
    whether a scene puts it under test when no renderer is named (the local model:
    always; GLSL: a scene with a ``[glsl]`` table). ``setup()`` raises a
    :class:`~lightcheck.scenes.runtime.RuntimeSetupError` (exit 3, one line) if it cannot
    run here; ``lines(details)`` are what ``compare`` prints about it beyond its times;
    ``label`` is what a progress bar shows while it renders.
    """

    name: str
    label: str
    make: Callable
    timed: Callable | None = None
    gates: Callable = lambda scene: False
    setup: Callable = lambda: None
    lines: Callable = lambda details: []

    @property
    def under_test(self) -> bool:
        return self.timed is not None


#: name -> :class:`Entry`, in registration order (the local model first).
RENDERERS: dict[str, Entry] = {}


def register(entry: Entry) -> Entry:
    """Add ``entry`` to :data:`RENDERERS` (a name is registered once)."""
    if entry.name in RENDERERS:
        raise ValueError(f"renderer {entry.name!r} is registered already")
    RENDERERS[entry.name] = entry
    return entry


# -- the local model ---------------------------------------------------------------


def _local_timed(scene, config=None, repeats: int = 3, renders=None):
    """cold: the first ``render()`` (Dr.Jit's JIT compilation included), warm the median of
    ``repeats`` more; with ``renders``, the render it already made of (scene, config)."""
    if renders is not None:
        image, timing = renders.render(scene, config or localmodel.resolve(scene.local))
        return image, RenderInfo("local", scene.camera.spp, timing)
    r = localmodel.Renderer(scene, config=config)
    image, timing = cold_and_warm(r.render, repeats)
    return image, RenderInfo("local", r.spp, timing)


register(
    Entry(
        "local",
        "local model",
        make=lambda scene, spp=None, config=None: localmodel.Renderer(scene, config=config, spp=spp),
        timed=_local_timed,
        gates=lambda scene: True,
    )
)


# -- the reference (the yardstick, never under test) -----------------------------------

register(
    Entry(
        "reference", "reference", make=lambda scene, spp=None, config=None: reference.Renderer(scene, spp=spp)
    )
)


# -- GLSL --------------------------------------------------------------------------


def _glsl_timed(scene, config=None, repeats: int = 3, renders=None):
    """A frame is drawn and box-filtered up to ``ctx.finish()`` (no read-back); cold is the
    first frame after set-up, and the set-up (shaders compiled and linked, meshes uploaded)
    is ``details["setup_ms"]``."""
    start = time.perf_counter()
    r = glsl.Renderer(scene, config=config)
    setup_ms = (time.perf_counter() - start) * 1e3
    _, timing = cold_and_warm(r.frame, repeats)
    details = {
        "renderer": "glsl",
        **r.describe(),
        "setup_ms": setup_ms,
        "timed": "draw + box filter to ctx.finish()",
    }
    unlike = glsl.unsupported(scene) if r.files is None else []
    if unlike:
        details["unlike_local"] = unlike
    return r.render(), RenderInfo("glsl", r.spp, timing, details=details)


def _glsl_lines(d) -> list[str]:
    return [
        f"           {d.get('shaders')} shaders on {d.get('gl_renderer')}, "
        f"{d.get('supersampling')}x supersampled, set-up {d.get('setup_ms', 0):.0f} ms"
    ] + [f"           unlike the local model: {u}" for u in d.get("unlike_local", ())]


register(
    Entry(
        "glsl",
        "glsl",
        # the scene's [glsl] shaders, else the built-in ones
        make=lambda scene, spp=None, config=None: glsl.Renderer(scene, config=config),
        timed=_glsl_timed,
        gates=lambda scene: getattr(scene, "glsl", None) is not None,
        setup=glsl.check_context,
        lines=_glsl_lines,
    )
)


# -- reading the registry ------------------------------------------------------------


def entry(name: str, *, under_test: bool = False) -> Entry:
    """The entry of ``name``; a ValueError naming the known ones if there is none."""
    known = under_test_names() if under_test else tuple(RENDERERS)
    if name not in known:
        what = "renderer under test" if under_test else "renderer"
        raise ValueError(f"unknown {what} {name!r}; known: {', '.join(known)}")
    return RENDERERS[name]


def under_test_names() -> tuple[str, ...]:
    """The renderers that can be put against the reference (``--renderer`` of compare, report)."""
    return tuple(name for name, e in RENDERERS.items() if e.under_test)


def gated(scene, only: str | None = None) -> tuple[str, ...]:
    """The renderers a run checks ``scene`` with: ``only`` if given (``--renderer``), else
    every renderer under test the scene puts under test (:meth:`Entry.gates`): the local
    model, and GLSL where the scene has a ``[glsl]`` table."""
    if only is not None:
        return (entry(only, under_test=True).name,)
    return tuple(name for name, e in RENDERERS.items() if e.under_test and e.gates(scene))


def case_name(name: str, renderer: str) -> str:
    """The name of a comparison of ``renderer``: ``name`` for the local model, else
    ``"name [renderer]"``, so every list of cases tells the renderers apart."""
    return name if renderer == "local" else f"{name} [{renderer}]"


def check_setup(name: str) -> None:
    """Raise a :class:`~lightcheck.scenes.runtime.RuntimeSetupError` (exit 3, one line saying
    how to fix it) if renderer ``name`` cannot run on this machine; call it before rendering.

    glsl: an OpenGL 3.3 context over EGL (:func:`lightcheck.glsl.check_context`). The
    Dr.Jit renderers' LLVM check is ``session.start``'s.
    """
    entry(name).setup()


def make(name: str, scene, spp: int | None = None, config=None) -> Renderer:
    """The renderer ``name`` set up for ``scene``."""
    return entry(name).make(scene, spp=spp, config=config)


def timed(name: str, scene, config=None, repeats: int = 3, renders=None):
    """(image, :class:`~lightcheck.result.RenderInfo`): ``scene`` rendered by the renderer under
    test ``name``, timed cold and warm (:class:`Entry`)."""
    return entry(name, under_test=True).timed(scene, config, repeats, renders)


@dataclass(frozen=True)
class RenderResult:
    image: np.ndarray  # linear float32 RGB (H, W, 3)
    stats: dict | None = None


def render(
    scene, renderer: str = "local", spp: int | None = None, stats: bool = False, repeats: int = 5, config=None
) -> RenderResult:
    """Render ``scene``; with ``stats`` also time it cold and warm and count kernel operations."""
    r = make(renderer, scene, spp if renderer == "reference" else None, config)
    if not stats:
        return RenderResult(r.render())
    image, timing = cold_and_warm(r.render, repeats)
    _, kernels = kernel_operations(r.render)
    width, height = scene.camera.resolution
    info = {
        "renderer": renderer,
        "scene": scene.title,
        "resolution": [width, height],
        "spp": r.spp,
        "cold_ms": round(timing.cold_ms, 3),
        "warm_ms": round(timing.warm_ms, 3),
        "warm_runs_ms": [round(t, 3) for t in timing.warm_runs],
        "kernels": kernels,
        "operation_count": sum(k["operation_count"] for k in kernels),
    }
    info.update(getattr(r, "describe", lambda: {})())
    return RenderResult(image, info)
