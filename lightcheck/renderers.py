"""The renderers lightcheck compares, behind one small protocol, and one registry of them.

A renderer is set up for one scene at construction (stage loaded, data
uploaded) and then renders frames:

- ``render() -> np.ndarray``: one frame, linear float32 RGB ``(H, W, 3)``;
- ``spp``: the samples per pixel it really takes;
- ``describe() -> dict`` (optional): what it is and how it was configured;
- ``shade_rays(o, d)`` (optional, for tests): the colour seen along rays
  with origins ``o`` and directions ``d``.

:data:`RENDERERS` maps the names ``--renderer`` accepts to factories
``factory(scene, spp=None, config=None)``. Adding a renderer (the GLSL one,
say) is one entry here; see docs/architecture.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from lightcheck import glsl, localmodel, reference

from .timing import cold_and_warm, kernel_operations


class Renderer(Protocol):
    spp: int

    def render(self) -> np.ndarray: ...


def _local(scene, spp=None, config=None):
    return localmodel.Renderer(scene, config=config, spp=spp)


def _reference(scene, spp=None, config=None):
    return reference.Renderer(scene, spp=spp)


def _glsl(scene, spp=None, config=None):
    return glsl.Renderer(scene, config=config)  # the scene's [glsl] shaders, else the built-in ones


#: name -> factory(scene, spp=None, config=None) -> Renderer. ``spp`` is the reference's
#: (the local model and GLSL take the scene's ``camera.spp``); ``config`` is the renderer's own.
RENDERERS: dict[str, Callable] = {
    "local": _local,
    "reference": _reference,
    "glsl": _glsl,
}


def check_setup(name: str) -> None:
    """Raise a :class:`~lightcheck.scenes.runtime.RuntimeSetupError` (exit 3, one line saying
    how to fix it) if renderer ``name`` cannot run on this machine; call it before rendering.

    glsl: an OpenGL 3.3 context over EGL (:func:`lightcheck.glsl.check_context`). The
    Dr.Jit renderers' LLVM check is ``session.start``'s.
    """
    if name == "glsl":
        glsl.check_context()


def make(name: str, scene, spp: int | None = None, config=None) -> Renderer:
    """The renderer ``name`` set up for ``scene``."""
    try:
        factory = RENDERERS[name]
    except KeyError:
        raise ValueError(f"unknown renderer {name!r}; known: {', '.join(RENDERERS)}") from None
    return factory(scene, spp=spp, config=config)


@dataclass(frozen=True)
class RenderResult:
    image: np.ndarray          # linear float32 RGB (H, W, 3)
    stats: dict | None = None


def render(scene, renderer: str = "local", spp: int | None = None, stats: bool = False,
           repeats: int = 5, config=None) -> RenderResult:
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
