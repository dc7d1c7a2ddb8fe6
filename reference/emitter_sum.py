"""Direct illumination summed over every emitter: the reference for delta lights.

    L_o(x, wo) = sum_k  V(x, y_k) f(x, wi_k, wo) cos(theta_k) L_k / pdf_k    (one sample per emitter)

Mitsuba's ``direct`` integrator picks *one* emitter at random per sample
(weight n for n emitters), so with several delta lights its image is noisy
however well each light is sampled; and ``emitter_samples > 1`` multiplies
delta lights (mitsuba3 issue #1861). This integrator samples each emitter
once with ``Emitter.sample_direction`` (exact for delta lights), tests
visibility with a shadow ray (below) and ``Scene.ray_test`` unless
``shadows`` is false, and lets Mitsuba evaluate the BSDF. With one light it
is Mitsuba's ``direct`` with ``emitter_samples=1, bsdf_samples=0``.
Registered as ``lc_direct``.

Two guards keep the hard cases finite and right:

- A contribution that is not a finite float32 is dropped. Mitsuba's point
  and spot emitters divide by d^2, so a light lying on the shaded point gives
  inf (d < 1e-19) or NaN (d = 0: its direction is 0/0). No finite value is
  right there; the local model drops the same contributions. Mitsuba's own
  ``direct`` and ``path`` (area lights, ambient, indirect) are wrapped by
  :func:`finite`, which drops such a *sample* whole.
- The shadow ray starts 1e-4 + 16 ulps of p (along the normal) off the
  surface. Mitsuba's ``spawn_ray_to`` offsets by 8.9e-5 * (1 + max|p|): 8.9
  units in a scene 1e5 from the origin, where every contact shadow vanishes.
  (Mitsuba's ``direct``/``path`` keep Mitsuba's offset: a known limit.)
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from lightcheck.scenes.runtime import per_variant

#: 16 float32 ulps, relative to a coordinate's magnitude
ULPS = 16 * 2.0**-23


def _epsilon(p, n):
    """1e-4 + 16 ulps of p along n (scene units): above p's rounding error along n."""
    return 1e-4 + ULPS * dr.dot(dr.abs(p), dr.abs(n))


def shadow_ray(si, target):
    """The shadow ray from the surface point ``si.p`` to ``target``, both ends pulled in."""
    n = si.n
    eps = _epsilon(si.p, n)
    origin = si.p + n * dr.mulsign(eps, dr.dot(n, target - si.p))
    d = target - origin
    dist = dr.norm(d)
    # stop short of the light by the rounding margin in every direction (a light lying on a surface)
    maxt = dr.maximum(dist - _epsilon(target, mi.Vector3f(1.0)), 0.0)
    return mi.Ray3f(origin, d / dist, maxt, si.time, si.wavelengths)


_REGISTERED: set[str] = set()


def _define() -> tuple[type, type]:
    """The two integrator classes; ``mi.SamplingIntegrator`` exists only once a variant is set."""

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
                    ok &= ~scene.ray_test(shadow_ray(si, ds.p), ok)
                value = bsdf.eval(ctx, si, si.to_local(ds.d), ok) * weight
                # drop a contribution float32 cannot hold (a light on the point: 1/d^2 = inf, 0/0 = NaN)
                ok &= dr.all(dr.isfinite(value))
                result += dr.select(ok, value, 0.0)
            return result, valid, []

        def aov_names(self):
            return []

        def to_string(self):
            return f"EmitterSumIntegrator[shadows={self.shadows}]"

    class FiniteIntegrator(mi.SamplingIntegrator):
        """Mitsuba's own integrator (``direct``, ``path``), with non-finite samples dropped."""

        def __init__(self, inner):
            super().__init__(mi.Properties())
            self.inner = inner

        def sample(self, scene, sampler, ray, medium=None, active=True):
            value, valid, aovs = self.inner.sample(scene, sampler, ray, medium, active)
            # drop a sample float32 cannot hold (a point or spot light on the shaded point)
            finite = dr.all(dr.isfinite(value))
            return dr.select(finite, value, 0.0), valid, aovs

        def aov_names(self):
            return self.inner.aov_names()

        def to_string(self):
            return f"FiniteIntegrator[{self.inner}]"

    return EmitterSumIntegrator, FiniteIntegrator


_classes = per_variant(_define)


def __getattr__(name: str):
    """``EmitterSumIntegrator`` and ``FiniteIntegrator``, defined for the current variant."""
    if name in ("EmitterSumIntegrator", "FiniteIntegrator"):
        return _classes()[name == "FiniteIntegrator"]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def finite(integrator):
    """``integrator`` with non-finite samples dropped (``lc_direct`` already drops them itself)."""
    emitter_sum, finite_cls = _classes()
    if isinstance(integrator, emitter_sum):
        return integrator
    return finite_cls(integrator)


def register() -> None:
    """Make ``{"type": "lc_direct"}`` loadable for the current variant (once per variant)."""
    if mi.variant() in _REGISTERED:
        return
    cls = _classes()[0]
    mi.register_integrator("lc_direct", lambda props: cls(props))
    _REGISTERED.add(mi.variant())
