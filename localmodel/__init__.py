"""The classic local lighting model (ambient, diffuse, specular; flat, Gouraud, Phong), in Dr.Jit.

One module per idea, as in the lecture:

- ``lights``        directional, point, spot: direction to the light, attenuation, spot falloff
- ``terms``         ambient, Lambert, Phong, Blinn-Phong; classic and normalized specular
- ``illumination``  the sum over lights at one point
- ``normals``       the normal matrix (A^T)^-1 in cofactor form, and the wrong ``model`` variant
- ``flat``, ``gouraud``, ``phong``   the three shading pipelines
- ``shadows``       optional shadow rays (an extension)
- ``config``        the ``physical``, ``classic`` and ``naive`` presets
- ``traced``        what a scene's kernels trace (a frozen spec of plain values)
- ``arrays``        the scene's meshes, matrices and materials uploaded as Dr.Jit arrays
- ``frame``         one frame: the vertex stage, then the pixel stage
- ``integrator``    the Mitsuba ``SamplingIntegrator`` that runs it on the shared stage

Importing the package sets nothing up; rendering needs a Mitsuba variant
(``lightcheck.session.start()``), and ``register()`` makes ``{"type": "localmodel"}``
loadable by ``mi.load_dict``.
"""

from . import integrator as _integrator
from .config import PRESETS, LocalConfig, resolve
from .integrator import register
from .renderer import Renderer, render


def __getattr__(name: str):
    if name == "LocalModelIntegrator":  # defined once a variant is set
        return _integrator.integrator_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["LocalConfig", "PRESETS", "resolve", "Renderer", "render", "register"]
