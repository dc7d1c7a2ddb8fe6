"""Direct illumination summed over every emitter: the reference for delta lights.

    L_o(x, wo) = sum_k  V(x, y_k) f(x, wi_k, wo) cos(theta_k) L_k / pdf_k    (one sample per emitter)

Mitsuba's ``direct`` integrator picks *one* emitter at random per sample
(weight n for n emitters), so with several delta lights its image is noisy
however well each light is sampled; and ``emitter_samples > 1`` multiplies
delta lights (mitsuba3 issue #1861). This integrator samples each emitter
once with ``Emitter.sample_direction`` (exact for delta lights), tests
visibility with ``si.spawn_ray_to`` and ``Scene.ray_test`` (as Mitsuba's
``Scene.sample_emitter_direction`` does) unless ``shadows`` is false, and
lets Mitsuba evaluate the BSDF. With one light it is Mitsuba's ``direct``
with ``emitter_samples=1, bsdf_samples=0``. Registered as ``lc_direct``.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi


class EmitterSumIntegrator(mi.SamplingIntegrator):
    def __init__(self, props=None):
        props = props if props is not None else mi.Properties()
        super().__init__(props)
        self.shadows = props.get("shadows", True)

    def sample(self, scene, sampler, ray, medium=None, active=True):
        si = scene.ray_intersect(ray, active)
        valid = si.is_valid() & active
        bsdf = si.bsdf(ray)
        ctx = mi.BSDFContext()
        result = dr.zeros(mi.Spectrum, 1)
        for emitter in scene.emitters():
            ds, weight = emitter.sample_direction(si, sampler.next_2d(valid), valid)
            ok = valid & (ds.pdf != 0)
            if self.shadows:
                ok &= ~scene.ray_test(si.spawn_ray_to(ds.p), ok)
            value = bsdf.eval(ctx, si, si.to_local(ds.d), ok)
            result += dr.select(ok, value * weight, 0.0)
        return result, valid, []

    def aov_names(self):
        return []

    def to_string(self):
        return f"EmitterSumIntegrator[shadows={self.shadows}]"


def register() -> None:
    mi.register_integrator("lc_direct", lambda props: EmitterSumIntegrator(props))
