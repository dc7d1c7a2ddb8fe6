"""Rendering a scene with the local model: ``Renderer(scene).render()``."""

from __future__ import annotations

from typing import NamedTuple

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.scenes import stage as stage_module

from . import config as config_module
from . import frame as frame_module
from .integrator import integrator_class


class Samples(NamedTuple):
    """One frame with the camera ray and colour of every sample (sample i lies in pixel i // spp)."""

    image: np.ndarray  # (H, W, 3) linear float32 RGB, the render
    o: np.ndarray  # (N, 3) float32 ray origins, N = H * W * spp
    d: np.ndarray  # (N, 3) float32 unit ray directions
    maxt: np.ndarray  # (N,)
    colors: np.ndarray  # (N, 3) the colour of each sample before the film's box filter


def _rays(o, d) -> mi.Ray3f:
    return mi.Ray3f(
        mi.Point3f(np.ascontiguousarray(np.asarray(o, np.float32).T)),
        mi.Vector3f(np.ascontiguousarray(np.asarray(d, np.float32).T)),
    )


class Renderer:
    """The local model set up for one scene: stage loaded, meshes uploaded.

    ``render()`` runs one frame (vertex stage, then the pixel kernel inside
    ``mi.render``) and returns linear float32 RGB (H, W, 3). Construction is
    set-up, not part of a frame's time.
    """

    def __init__(
        self, scene, config: config_module.LocalConfig | None = None, spp: int | None = None, stage=None
    ):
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

    def render(self) -> np.ndarray:
        image = self.render_tensor()
        dr.sync_thread()
        return np.array(image, dtype=np.float32)[..., :3]

    def render_samples(self) -> Samples:
        """One frame, and the exact camera rays ``mi.render`` traced for it with their colours.

        For tests: comparing against an independent model along the very rays
        of every sample needs no tolerance for a sample's position in its pixel.
        """
        self.integrator.record = True
        try:
            image = self.render()
        finally:
            self.integrator.record = False
        o, d, maxt, colors = self.integrator.recorded
        self.integrator.recorded = None
        return Samples(
            image, np.array(o).T.copy(), np.array(d).T.copy(), np.array(maxt), np.array(colors).T.copy()
        )

    def shade_rays(self, o, d) -> np.ndarray:
        """The local model's colour along rays ``o + t d`` ((N, 3) arrays, world space, d unit):
        linear float32 RGB (N, 3), black where a ray hits nothing. Runs the frame's vertex
        stage first; the same code as a render's pixel samples, without a film."""
        self.frame.prepare()
        color = self.frame.shade_pixels(self.frame.intersect(_rays(o, d)))
        return np.array(color, dtype=np.float32).T.copy()

    def surface_points(self, o, d) -> np.ndarray:
        """The world-space points (N, 3, float32) the local model shades along rays ``o + t d``
        (on the hit triangle, from its corners and barycentric weights; 0 where nothing is hit)."""
        vertices = self.frame.prepare()
        hit = self.frame.intersect(_rays(o, d))
        p = hit.surface_point(hit.corners(vertices.positions, hit.valid))
        return np.array(p, dtype=np.float32).T.copy()


def render(scene, config=None, spp: int | None = None) -> np.ndarray:
    """Render ``scene`` with the local model; linear float32 RGB (H, W, 3)."""
    return Renderer(scene, config, spp).render()
