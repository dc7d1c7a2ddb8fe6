"""Rendering a scene with the local model: ``Renderer(scene).render()``."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.scenes import stage as stage_module

from . import config as config_module
from . import frame as frame_module
from .integrator import integrator_class


class Renderer:
    """The local model set up for one scene: stage loaded, meshes uploaded.

    ``render()`` runs one frame (vertex stage, then the pixel kernel inside
    ``mi.render``) and returns linear float32 RGB (H, W, 3). Construction is
    set-up, not part of a frame's time.
    """

    def __init__(self, scene, config: config_module.LocalConfig | None = None,
                 spp: int | None = None, stage=None):
        self.scene = scene
        self.config = config or config_module.resolve(scene.local)
        self.spp = spp or scene.camera.spp
        self.stage = stage if stage is not None else stage_module.load(scene, self.spp)
        self.frame = frame_module.build(scene, self.config, self.stage)
        self.integrator = integrator_class()()
        self.integrator.frame = self.frame

    def render_tensor(self):
        """One frame as a Dr.Jit tensor (not synchronized)."""
        self.frame.prepare()
        return mi.render(self.stage, integrator=self.integrator, spp=self.spp, seed=0)

    def shade_rays(self, o, d) -> np.ndarray:
        """The local model's colour along rays ``o + t d`` ((N, 3) arrays, world space, d unit):
        linear float32 RGB (N, 3), black where a ray hits nothing. Runs the frame's vertex
        stage first; the same code as a render's pixel samples, without a film."""
        self.frame.prepare()
        rays = mi.Ray3f(mi.Point3f(np.ascontiguousarray(np.asarray(o, np.float32).T)),
                        mi.Vector3f(np.ascontiguousarray(np.asarray(d, np.float32).T)))
        color = self.frame.shade_pixels(self.frame.intersect(rays))
        return np.array(color, dtype=np.float32).T.copy()

    def render(self) -> np.ndarray:
        image = self.render_tensor()
        dr.sync_thread()
        return np.array(image, dtype=np.float32)[..., :3]


def render(scene, config=None, spp: int | None = None) -> np.ndarray:
    """Render ``scene`` with the local model; linear float32 RGB (H, W, 3)."""
    return Renderer(scene, config, spp).render()
