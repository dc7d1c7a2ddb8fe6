"""The Mitsuba direct-illumination reference (the yardstick).

- ``bsdfs``       normalized Phong and Blinn-Phong BRDFs as Python ``mi.BSDF`` plugins
- ``emitters``    scene lights -> Mitsuba emitters, per the physics contract
- ``plan``        which integrator and spp the scene's effects call for, and why
- ``converge``    Monte Carlo references in passes until two independent halves agree (the noise figure)
- ``emitter_sum`` direct light summed over emitters, with or without shadow rays
- ``cache``       the on-disk cache of reference images
- ``renderer``    ``Renderer(scene).render()``, the cached ``render(scene)`` and ``render_cached``

Mitsuba's variant must be set (``scenes.runtime.init()``) before importing this package.
"""

from . import bsdfs, converge, emitter_sum
from .converge import Budget, Noise
from .plan import Plan, plan
from .renderer import Renderer, render, render_cached

bsdfs.register()
emitter_sum.register()

__all__ = ["Renderer", "render", "render_cached", "plan", "Plan", "Budget", "Noise", "converge"]
