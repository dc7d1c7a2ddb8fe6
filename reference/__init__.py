"""The Mitsuba direct-illumination reference (the yardstick).

- ``bsdfs``       normalized Phong and Blinn-Phong BRDFs as Python ``mi.BSDF`` plugins
- ``microfacet``  the glTF metallic-roughness BRDF (GGX, Smith, Schlick) as a Python ``mi.BSDF``
- ``emitters``    scene lights -> Mitsuba emitters, per the physics contract
- ``plan``        which integrator and spp the scene's effects call for, and why
- ``converge``    Monte Carlo references in passes until two independent halves agree (the noise figure)
- ``emitter_sum`` direct light summed over emitters, with or without shadow rays
- ``cache``       the on-disk cache of reference images
- ``info``        ``ReferenceInfo``: the typed record of a reference's metadata
- ``renderer``    ``Renderer(scene).render()``, the cached ``render(scene)`` and ``render_cached``

Importing the package sets nothing up; rendering needs a Mitsuba variant, and
:func:`register` makes the BSDFs and ``lc_direct`` loadable by ``mi.load_dict``
(``Renderer`` registers them itself).
"""

from . import bsdfs, converge, emitter_sum, microfacet
from .converge import Budget, Noise
from .info import ReferenceInfo
from .plan import Plan, plan
from .renderer import Renderer, effective_spp, render, render_cached


def register() -> None:
    """Register the reference's BSDFs and the ``lc_direct`` integrator for the current variant."""
    bsdfs.register()
    microfacet.register()
    emitter_sum.register()


__all__ = [
    "Renderer",
    "effective_spp",
    "render",
    "render_cached",
    "plan",
    "Plan",
    "register",
    "Budget",
    "Noise",
    "ReferenceInfo",
    "converge",
]
