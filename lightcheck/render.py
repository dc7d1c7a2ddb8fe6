"""One render of either renderer, optionally with its statistics (times, kernel sizes)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .timing import cold_and_warm, kernel_operations


@dataclass(frozen=True)
class RenderResult:
    image: np.ndarray          # linear float32 RGB (H, W, 3)
    stats: dict | None = None


def make_renderer(scene, renderer: str = "local", spp: int | None = None, config=None):
    """A set-up renderer (stage loaded, data uploaded) with ``.render() -> np.ndarray``."""
    if renderer == "local":
        from lightcheck import localmodel

        return localmodel.Renderer(scene, config=config)
    from lightcheck import reference

    return reference.Renderer(scene, spp=spp)


def render(scene, renderer: str = "local", spp: int | None = None, stats: bool = False,
           repeats: int = 5, config=None) -> RenderResult:
    """Render ``scene``; with ``stats`` also time it cold and warm and count kernel operations."""
    r = make_renderer(scene, renderer, spp, config)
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
