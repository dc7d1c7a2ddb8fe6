"""The lecture's shaders on a real rasterizer: GLSL on OpenGL (moderngl, headless EGL).

- ``Renderer(scene, shaders=None, config=None).render()``: linear float32 RGB (H, W, 3)
- built-in shaders (``shaders/``): flat, Gouraud, Phong; Phong and Blinn-Phong;
  directional, point, spot lights; the classic switches as ``#define``s (``config``)
- users' own shaders: the scene's ``[glsl]`` table or ``shaders=(vertex, fragment)``,
  held to the interface in ``interface`` (docs/glsl.md)
- ``check_shaders(scene)``: compile and link a scene's ``[glsl]`` shaders, check the interface
- ``check_context()``: a usable OpenGL context, or one :class:`GlslSetupError` line

Depends only on ``lightcheck.scenes``.
"""

from .config import PRESETS, GlslConfig, from_scene, unsupported
from .context import GlslSetupError, check_context
from .interface import ShaderFiles
from .program import BUILTIN_DIR, ShaderError
from .renderer import Renderer, check_shaders, render, silhouette_band

__all__ = [
    "Renderer",
    "render",
    "check_shaders",
    "GlslConfig",
    "PRESETS",
    "from_scene",
    "unsupported",
    "check_context",
    "GlslSetupError",
    "ShaderError",
    "ShaderFiles",
    "BUILTIN_DIR",
    "silhouette_band",
]
