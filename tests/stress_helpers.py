"""Helpers for the stress tests (tests/test_stress_*.py, tests/test_properties.py).

- shading chosen rays with either renderer (no film, no pixel sampling): ``local_rays``,
  ``reference_rays``, and the exact hit point each renderer computes (``local_hit_points``,
  ``reference_hit_points``) so that a light can be put *exactly* on a shaded point;
- the local model's analytic upper bound (``local_bound``);
- small scenes built from dictionaries (``scene_of``) and reduced copies of scene files.
"""

from __future__ import annotations

from pathlib import Path

import drjit as dr
import numpy as np

from lightcheck import localmodel, reference, scenes
from lightcheck.scenes import geometry
from local_helpers import to_rays

#: The specular lobes' albedo A(s, mu) never exceeds this (Blinn-Phong's normalization: 1.075)
ALBEDO_MAX = 1.075

STRESS_DIR = Path(scenes.LIBRARY_DIR) / "stress"
STRESS_SCENES = sorted(STRESS_DIR.glob("*.toml"))


def scene_of(data: dict) -> scenes.Scene:
    """A validated scene from a dictionary in the file format's layout (built-in shapes only)."""
    return scenes.from_dict(data, "scene_of")


def reduced(scene, width=32, height=24, spp=1, **overrides):
    """``scene`` at a small resolution (and any other dotted-key overrides)."""
    return scenes.with_overrides(
        scene, {"camera.resolution": [width, height], "camera.spp": spp, **overrides}
    )


def finite_nonnegative(image) -> bool:
    return bool(np.all(np.isfinite(image)) and np.all(image >= 0))


# --- shading chosen rays ------------------------------------------------------------------


def local_rays(scene, config, o, d):
    """The local model's colours (N, 3) for rays from ``o`` along ``d`` (0 where nothing is hit)."""
    return localmodel.Renderer(scene, config=config, spp=1).shade_rays(o, d).astype(np.float64)


def local_hit_points(scene, config, o, d):
    """The world-space points (N, 3, float32 values) the local model shades for these rays."""
    return localmodel.Renderer(scene, config=config, spp=1).surface_points(o, d)


def reference_rays(scene, o, d, seed=0):
    """The reference integrator's radiance (N, 3) for rays from ``o`` along ``d`` (one sample)."""
    return reference.Renderer(scene, spp=1).shade_rays(o, d, seed=seed).astype(np.float64)


def reference_hit_points(scene, o, d):
    """Mitsuba's ``si.p`` (N, 3) for these rays (cast against the shared stage)."""
    si = reference.Renderer(scene, spp=1).stage.ray_intersect(to_rays(o, d))
    dr.eval(si.p)
    return np.array(si.p).T


# --- the local model's analytic bound -------------------------------------------------------


def nearest_distance(scene, position) -> float:
    """A lower bound on the distance from ``position`` to any surface of ``scene``.

    Per triangle: |x - c| - r, with c its centroid and r its largest centroid-vertex
    distance (the triangle lies in that ball), in float64; never below 0.
    """
    x = np.asarray(position, np.float64)
    best = np.inf
    for obj in scene.objects:
        mesh = geometry.object_mesh(obj)
        p = geometry.transform_points(mesh.positions, geometry.model_matrix(obj))
        tri = p[mesh.faces.astype(np.int64)]
        c = tri.mean(axis=1)
        r = np.linalg.norm(tri - c[:, None], axis=2).max(axis=1)
        best = min(best, float((np.linalg.norm(x - c, axis=1) - r).min()))
    return max(best, 0.0)


def lobe_maximum(material, config) -> float:
    """The largest value of the specular factor multiplying Ks: 1 (classic), (s+2)/2 or (s+8)/8."""
    if config.specular == "classic":
        return 1.0
    s = material.shininess
    return (s + 2.0) / 2.0 if material.model == "phong" else (s + 8.0) / 8.0


def local_bound(scene, config) -> np.ndarray:
    """Per channel, the most any pixel of the local model can be (docs/physics.md's equation, maximized).

        max over materials m of  A_m + sum_j C_j * w_j * (Kd_m + Ks_m * lobe_max_m)

    A_m the ambient term (Ka*Ia, or Ia*(Kd + Ks*A) with A <= ALBEDO_MAX), w_j the largest weight
    of light j:
    1 without attenuation, else 1/d_min^2 with d_min the nearest distance from the light
    to any surface (infinite where it touches one); spot falloff <= 1, every cosine <= 1.
    With the clamp the bound is also at most 1.
    """
    ia = np.asarray(scene.ambient.color, np.float64)
    weights = []
    for light in scene.lights:
        w = 1.0
        if light.type != "directional" and config.attenuation == "inverse-square":
            d = nearest_distance(scene, light.position)
            w = np.inf if d <= 0 else 1.0 / d**2
        weights.append((np.asarray(light.color, np.float64), w))
    bound = np.zeros(3)
    for obj in scene.objects:
        m = scene.material_of(obj)
        kd, ks = np.asarray(m.kd, np.float64), np.asarray(m.ks, np.float64)
        if config.ambient == "constant":
            per = np.asarray(m.ambient_reflectance, np.float64) * ia
        else:
            per = (kd + ALBEDO_MAX * ks) * ia
        for color, w in weights:
            reflect = kd + ks * lobe_maximum(m, config)
            with np.errstate(invalid="ignore"):
                per = per + np.where(color * reflect > 0, color * w * reflect, 0.0)
        bound = np.maximum(bound, per)
    if not (config.renormalize_vertex or config.spaces == "mixed"):
        bound[:] = np.inf  # un-normalized vertex normals: |N| (hence N.L) is not bounded by 1
    if config.clamp:
        bound = np.minimum(bound, 1.0)
    return bound
