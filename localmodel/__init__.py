"""The classic local lighting model (ambient, diffuse, specular; flat, Gouraud, Phong), in Dr.Jit.

One module per idea, as in the lecture:

- ``lights``        directional, point, spot: direction to the light, attenuation, spot falloff
- ``terms``         ambient, Lambert, Phong, Blinn-Phong; classic and normalized specular
- ``illumination``  the sum over lights at one point
- ``normals``       the normal matrix (A^T)^-1 in cofactor form, and the wrong ``model`` variant
- ``flat``, ``gouraud``, ``phong``   the three shading pipelines
- ``shadows``       optional shadow rays (an extension)
- ``config``        the ``classic`` and ``physical`` presets
- ``integrator``    the Mitsuba ``SamplingIntegrator`` that runs it on the shared stage

Mitsuba's variant must be set (``scenes.runtime.init()``) before importing this package.
"""

from .config import PRESETS, LocalConfig, resolve
from .integrator import LocalModelIntegrator, register
from .renderer import Renderer, render

register()

__all__ = ["LocalConfig", "PRESETS", "resolve", "Renderer", "render", "LocalModelIntegrator"]
