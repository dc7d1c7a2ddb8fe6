"""Shadow rays for the local model (an extension: the classic model has none).

Two measures keep a surface from shadowing itself:
- the terminator: the shading point is lifted onto the tangent planes of its
  triangle's vertices (Hanika, "Hacking the Shadow Terminator", Ray Tracing
  Gems II, 2021), so smooth normals on coarse facets do not self-shadow;
- acne: the ray starts ``eps`` off the surface, on the light's side, and stops
  short of a point light by the rounding margin there. ``eps`` is 1e-4 scene
  units plus 16 float32 ulps of p measured along the normal: above a hit
  point's rounding error wherever it lies. (The usual 1e-4 * (1 + max|p|),
  also Mitsuba's, is 10 units in a scene 1e5 from the origin: the ray then
  starts beyond the nearby occluders and the shadows vanish.)
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

#: 16 float32 ulps, relative to a coordinate's magnitude
ULPS = 16 * 2.0**-23


def terminator_offset(p, positions, normals, weights):
    """p' = p - sum_i w_i * min((p - p_i).n_i, 0) * n_i: p lifted above each vertex's tangent plane."""
    out = mi.Point3f(p)
    for p_i, n_i, w_i in zip(positions, normals, weights):
        below = dr.minimum(dr.dot(p - p_i, n_i), 0.0)
        out -= w_i * below * n_i
    return out


def epsilon(p, n):
    """Offset 1e-4 + 16 ulps of p along n, in scene units (the rounding error of p along n is a few ulps)."""
    return 1e-4 + ULPS * dr.dot(dr.abs(p), dr.abs(n))


def visibility(stage, p, side_normal, l, distance, active=True):
    """1 where the segment from p towards the light (unit l, ``distance`` away) is unblocked, else 0."""
    eps = epsilon(p, side_normal)
    side = dr.select(dr.dot(side_normal, l) >= 0, 1.0, -1.0)
    origin = p + side_normal * (side * eps)
    # stop short of the light by the rounding margin in every direction (a light lying on a surface)
    maxt = dr.maximum(distance - eps - epsilon(p, mi.Vector3f(1.0)), 0.0)
    ray = mi.Ray3f(origin, l, maxt, 0.0, dr.zeros(mi.Color0f))
    blocked = stage.ray_test(ray, active)
    return dr.select(blocked, 0.0, 1.0)
