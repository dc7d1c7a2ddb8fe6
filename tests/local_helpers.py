"""Helpers for the local-model tests: the render's own camera rays, ray casting, and an
independent float64 NumPy implementation of the local lighting model.

The NumPy model (``NumpyLocal``, ``cast``) is ``benchmarks/numpy_local.py``, re-exported
here; nothing in it imports ``localmodel``'s lighting code, so agreeing with it is
evidence, not a tautology. ``render_recorded`` keeps the rays ``mi.render`` traced
(``localmodel.Renderer.render_samples``: the *exact* rays of every sample, so no
tolerance for the random sample position in a pixel is needed).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace
from pathlib import Path

import mitsuba as mi
import numpy as np

from lightcheck import localmodel
from lightcheck.localmodel.config import PRESETS

# the NumPy float64 model lives in benchmarks/ (bench_local.py times it; nothing outside
# tests/ may import tests/): re-exported here for the tests
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks.numpy_local import Hits, NumpyLocal, _dot, _unit, cast, spot_falloff  # noqa: E402,F401

PHYSICAL = PRESETS["physical"]
CLASSIC = PRESETS["classic"]


def physical(**changes):
    """The physical preset with only ``changes`` different."""
    return replace(PHYSICAL, **changes)


# --- the render's own rays ---------------------------------------------------------------


@dataclass
class Recording:
    image: np.ndarray  # (H, W, 3) the render
    o: np.ndarray  # (N, 3) float32 ray origins, N = H * W * spp, sample i in pixel i // spp
    d: np.ndarray  # (N, 3) float32 ray directions
    maxt: np.ndarray  # (N,)
    colors: np.ndarray  # (N, 3) what the integrator returned per sample
    spp: int

    @property
    def shape(self):
        return self.image.shape[:2]

    def per_pixel(self, values):
        """Mean over each pixel's samples (the box-filtered film): (N, ...) -> (H, W, ...)."""
        h, w = self.shape
        values = np.asarray(values, dtype=np.float64)
        return values.reshape(h, w, self.spp, *values.shape[1:]).mean(axis=2)

    def all_samples(self, mask):
        """(H, W) True where every sample of the pixel satisfies ``mask`` (N,)."""
        h, w = self.shape
        return np.asarray(mask).reshape(h, w, self.spp).all(axis=2)


def render_recorded(scene, config=None, spp=None) -> tuple[Recording, localmodel.Renderer]:
    """Render ``scene`` with the local model and return the image with the rays it used."""
    renderer = localmodel.Renderer(scene, config=config, spp=spp)
    samples = renderer.render_samples()
    rec = Recording(
        image=samples.image,
        o=samples.o,
        d=samples.d,
        maxt=samples.maxt,
        colors=samples.colors,
        spp=renderer.spp,
    )
    return rec, renderer


def ray_plane_y(o, d, height=0.0):
    """Hit points of rays with the plane y = height (float64), and t."""
    o = np.asarray(o, np.float64)
    d = np.asarray(d, np.float64)
    t = (height - o[:, 1]) / d[:, 1]
    return o + t[:, None] * d, t


def ray_sphere(o, d, centre, radius):
    """First hit of rays with an analytic sphere: (valid, points) in float64."""
    o = np.asarray(o, np.float64) - np.asarray(centre, np.float64)
    d = np.asarray(d, np.float64)
    a = np.einsum("ij,ij->i", d, d)
    b = np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - radius**2
    disc = b * b - a * c
    valid = disc > 0
    t = (-b - np.sqrt(np.where(valid, disc, 0.0))) / a
    return valid & (t > 0), o + t[:, None] * d + np.asarray(centre, np.float64)


def camera_ray_toward(scene, points):
    """Rays (o, d) from the scene's eye towards world ``points`` (N, 3)."""
    eye = np.asarray(scene.camera.eye, np.float64)
    d = np.asarray(points, np.float64) - eye
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.broadcast_to(eye, d.shape).copy(), d


def to_rays(o, d):
    """NumPy rays as an ``mi.Ray3f``."""
    return mi.Ray3f(
        mi.Point3f(np.ascontiguousarray(np.asarray(o, np.float32).T)),
        mi.Vector3f(np.ascontiguousarray(np.asarray(d, np.float32).T)),
    )


def luminance(img):
    return img[..., 0] * 0.2126 + img[..., 1] * 0.7152 + img[..., 2] * 0.0722
