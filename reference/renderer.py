"""Rendering the Mitsuba reference of a scene."""

from __future__ import annotations

import time

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.scenes import limits
from lightcheck.scenes import stage as stage_module

from . import bsdfs, cache, converge, emitter_sum, emitters, microfacet
from .plan import plan as make_plan


class Renderer:
    """The reference for one scene: the shared stage plus BSDFs, emitters and the planned integrator.

    ``render()`` returns linear float32 RGB (H, W, 3), uncached (for timing);
    :func:`reference.render` goes through the cache.
    """

    def __init__(self, scene, spp: int | None = None, sampler: str | None = None):
        bsdfs.register()
        microfacet.register()
        emitter_sum.register()
        self.scene = scene
        self.plan = make_plan(scene, spp)
        self.spp = self.plan.spp
        width, height = scene.camera.resolution  # before anything is allocated
        limits.check_samples(f"{scene._source}: ", width, height, self.spp, "reference spp")
        materials = [
            mi.load_dict(microfacet.material_dict(m) if m.model == "gltf" else bsdfs.material_dict(m))
            for m in (scene.material_of(o) for o in scene.objects)
        ]
        self.stage = stage_module.load(
            scene,
            self.spp,
            bsdfs=materials,
            extra=emitters.emitters(scene),
            sampler=sampler or self.plan.sampler,
        )
        self.sampler = sampler or self.plan.sampler
        # multijitter rounds its count (e.g. 32 -> 35): report what is rendered
        self.spp = int(self.stage.sensors()[0].sampler().sample_count())
        self.integrator = emitter_sum.finite(mi.load_dict(self.plan.integrator_dict(scene)))

    def render(self, seed: int = 0, spp: int | None = None) -> np.ndarray:
        """One render (``spp`` overrides the planned count, e.g. for accuracy sweeps)."""
        image = mi.render(self.stage, integrator=self.integrator, spp=spp or self.spp, seed=seed)
        dr.sync_thread()
        return np.array(image, dtype=np.float32)[..., :3]

    def shade_rays(self, o, d, seed: int = 0) -> np.ndarray:
        """The reference's radiance along rays ``o + t d`` ((N, 3) arrays, world space, d unit):
        linear float32 RGB (N, 3), one sample of the planned integrator per ray (its own
        sampler, seeded with ``seed``), black where a ray hits nothing."""
        rays = mi.Ray3f(
            mi.Point3f(np.ascontiguousarray(np.asarray(o, np.float32).T)),
            mi.Vector3f(np.ascontiguousarray(np.asarray(d, np.float32).T)),
        )
        sampler = self.stage.sensors()[0].sampler().clone()
        sampler.seed(seed, dr.width(rays.o))
        value, _, _ = self.integrator.sample(self.stage, sampler, rays)
        return np.array(value, dtype=np.float32).T.copy()

    def describe(self) -> dict:
        return {
            "reference": dict(
                self.plan.as_dict(), spp=self.spp, spp_planned=self.plan.spp, sampler=self.sampler
            )
        }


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


def render_cached(
    scene,
    spp: int | None = None,
    use_cache: bool = True,
    local_error=None,
    budget: converge.Budget | None = None,
    mask: np.ndarray | None = None,
) -> tuple[np.ndarray, dict]:
    """The reference image of ``scene`` (from the cache when present) and its metadata.

    A Monte Carlo plan without a given spp is converged by measurement
    (:func:`converge.converge`, target ``max(budget.target, local_error / 10)``, where
    ``local_error`` is the local model's 1 - SSIM on the scene or a callable giving it for
    a reference image (evaluated on the estimate after each round), spend
    ``budget``, by default ``converge.BUDGETS[integrator]``);
    with a given spp its noise is measured between two halves. Delta lights only:
    one render at the camera's (or the given) spp, exact up to antialiasing.

    Metadata: the plan (integrator, spp actually rendered, reason), ``render_ms``,
    ``cached``, ``key`` and ``noise``: :class:`converge.Noise` as a dict
    (``ssim_error`` = 1 - SSIM between the halves over covered pixels, ``spp``,
    ``passes``, ``capped``, ``reason``, ...), or None for a delta-light reference.
    A cached converged entry is used when its noise meets this call's target or
    it was capped under the same budget; otherwise it is rendered again.
    ``mask``: the scene's covered pixels where the caller has them
    (:func:`lightcheck.scenes.stage.covered_mask` of ``scene`` or of a scene with its objects
    and camera: the noise is measured over them); None: found here.
    """
    p = make_plan(scene, spp)
    budget = budget or converge.BUDGETS[p.integrator]
    k = cache.key_for(scene, mi.variant(), spp)
    if use_cache:
        hit = cache.load(k)
        if hit is not None:
            image, meta = hit
            if not p.converge or converge.acceptable(meta.get("noise"), budget, local_error, image):
                return image, dict(meta, cached=True)
    renderer = Renderer(scene, p.spp)
    start = time.perf_counter()
    if p.converge:
        image, noise = converge.converge(renderer, budget, local_error, mask)
    elif p.monte_carlo:
        image, noise = converge.fixed(renderer, p.spp, mask)
    else:
        image, noise = renderer.render(), None
    rendered = noise.spp if noise is not None else renderer.spp
    meta = dict(
        p.as_dict(),
        spp=rendered,
        spp_planned=p.spp,
        sampler=renderer.sampler,
        render_ms=(time.perf_counter() - start) * 1e3,
        key=k,
        noise=noise.as_dict() if noise is not None else None,
    )
    if p.converge:
        meta["reason"] = f"{p.reason}; {noise.reason}"
    if use_cache:
        meta = cache.store(k, image, meta) or meta  # a run's metadata is the one a later hit reads
    return image, dict(meta, cached=False)
