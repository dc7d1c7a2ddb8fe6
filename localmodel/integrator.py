"""The local model as a Mitsuba ``SamplingIntegrator`` (registered as ``localmodel``).

``mi.render(stage, integrator=...)`` then uses the very same sensor, film,
box filter, sampler and seed as the reference: pixel sample positions and
silhouettes are identical, and every difference is a difference in lighting.

``mi.SamplingIntegrator`` exists only once a Mitsuba variant is set, so the
class is defined on first use, once per variant (:func:`integrator_class`;
``integrator.LocalModelIntegrator`` also works then): importing this module
sets nothing up.
"""

from __future__ import annotations

import mitsuba as mi

from lightcheck.scenes.runtime import per_variant

_REGISTERED: set[str] = set()


def _define() -> type:
    """The integrator class for the current Mitsuba variant (which must be set)."""

    class LocalModelIntegrator(mi.SamplingIntegrator):
        """Casts one camera ray per sample and shades its hit with the local model.

        ``frame`` (a :class:`localmodel.frame.Frame`, prepared) holds the scene's
        uploaded data; pixels that see nothing are black. With ``record`` on,
        ``recorded`` keeps the rays and colours of the samples of the last
        render (``Renderer.render_samples``).
        """

        def __init__(self, props=None):
            super().__init__(props if props is not None else mi.Properties())
            self.frame = None
            self.record = False
            self.recorded = None

        def sample(
            self,
            scene: mi.Scene,
            sampler: mi.Sampler,
            ray: mi.RayDifferential3f,
            medium: mi.Medium | None = None,
            active: mi.Bool | bool = True,
        ) -> tuple[mi.Spectrum, mi.Bool, list]:
            frame = self.frame
            if frame is None:
                raise RuntimeError("lc_local renders a Frame: set integrator.frame first")
            hit = frame.intersect(ray, active)
            color = mi.Spectrum(frame.shade_pixels(hit))
            if self.record:
                self.recorded = (mi.Point3f(ray.o), mi.Vector3f(ray.d), mi.Float(ray.maxt), mi.Color3f(color))
            return color, hit.valid, []

        def aov_names(self):
            return []

        def to_string(self):
            return f"LocalModelIntegrator[{self.frame.config if self.frame else 'no frame'}]"

    return LocalModelIntegrator


integrator_class = per_variant(_define)


def __getattr__(name: str):
    if name == "LocalModelIntegrator":
        return integrator_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def register() -> None:
    """Make ``{"type": "localmodel"}`` loadable for the current variant (idempotent)."""
    if mi.variant() in _REGISTERED:
        return
    cls = integrator_class()
    mi.register_integrator("localmodel", lambda props: cls(props))
    _REGISTERED.add(mi.variant())
