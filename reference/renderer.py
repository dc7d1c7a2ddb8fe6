"""Rendering the Mitsuba reference of a scene."""

from __future__ import annotations

import time

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.scenes import limits, stage as stage_module

from . import bsdfs, cache, emitter_sum, emitters
from .plan import plan as make_plan


class Renderer:
    """The reference for one scene: the shared stage plus BSDFs, emitters and the planned integrator.

    ``render()`` returns linear float32 RGB (H, W, 3), uncached (for timing);
    :func:`reference.render` goes through the cache.
    """

    def __init__(self, scene, spp: int | None = None, sampler: str | None = None):
        bsdfs.register()
        emitter_sum.register()
        self.scene = scene
        self.plan = make_plan(scene, spp)
        self.spp = self.plan.spp
        width, height = scene.camera.resolution  # before anything is allocated
        limits.check_samples(f"{scene._source}: ", width, height, self.spp, "reference spp")
        materials = [mi.load_dict(bsdfs.bsdf_dict(m.model, m.kd, m.ks, m.shininess))
                     for m in (scene.material_of(o) for o in scene.objects)]
        self.stage = stage_module.load(scene, self.spp, bsdfs=materials,
                                       extra=emitters.emitters(scene),
                                       sampler=sampler or self.plan.sampler)
        self.sampler = sampler or self.plan.sampler
        # multijitter rounds its count (e.g. 32 -> 35): report what is rendered
        self.spp = int(self.stage.sensors()[0].sampler().sample_count())
        self.integrator = emitter_sum.finite(mi.load_dict(self.plan.integrator_dict(scene)))

    def render(self, seed: int = 0, spp: int | None = None) -> np.ndarray:
        """One render (``spp`` overrides the planned count, e.g. for accuracy sweeps)."""
        image = mi.render(self.stage, integrator=self.integrator, spp=spp or self.spp, seed=seed)
        dr.sync_thread()
        return np.array(image, dtype=np.float32)[..., :3]

    def describe(self) -> dict:
        return {"reference": dict(self.plan.as_dict(), spp=self.spp, spp_planned=self.plan.spp,
                                  sampler=self.sampler)}


def effective_spp(sampler: str, spp: int) -> int:
    """The sample count Mitsuba's ``sampler`` really takes for ``spp`` (multijitter rounds up)."""
    if sampler != "multijitter":
        return spp
    level = mi.logger().log_level()
    mi.set_log_level(mi.LogLevel.Error)  # the rounding is recorded by the caller, no warning needed
    try:
        return int(mi.load_dict({"type": sampler, "sample_count": spp}).sample_count())
    finally:
        mi.set_log_level(level)


def render(scene, spp: int | None = None) -> np.ndarray:
    """The reference image of ``scene``: linear float32 RGB (H, W, 3), from the cache when present."""
    return render_cached(scene, spp)[0]


def render_cached(scene, spp: int | None = None, use_cache: bool = True) -> tuple[np.ndarray, dict]:
    """The reference image of ``scene`` (from the cache when present) and its metadata.

    Metadata: the plan (integrator, spp, reason), ``render_ms``, ``cached``.
    """
    p = make_plan(scene, spp)
    k = cache.key(scene, p.spp, mi.variant())
    if use_cache:
        hit = cache.load(k)
        if hit is not None:
            image, meta = hit
            return image, dict(meta, cached=True)
    renderer = Renderer(scene, p.spp)
    start = time.perf_counter()
    image = renderer.render()
    meta = dict(p.as_dict(), spp=renderer.spp, spp_planned=p.spp, sampler=renderer.sampler,
                render_ms=(time.perf_counter() - start) * 1e3, key=k)
    if use_cache:
        cache.store(k, image, meta)
    return image, dict(meta, cached=False)
