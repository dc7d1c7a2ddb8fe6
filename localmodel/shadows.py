"""Shadow rays for the local model (an extension: the classic model has none).

Two measures keep a surface from shadowing itself:
- the terminator: the shading point is lifted onto the tangent planes of its
  triangle's vertices (Hanika, "Hacking the Shadow Terminator", Ray Tracing
  Gems II, 2021), so smooth normals on coarse facets do not self-shadow;
- acne: the ray starts ``eps = 1e-4 * (1 + max|p|)`` off the surface, on
  the light's side, and stops the same distance short of a point light.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi


def terminator_offset(p, positions, normals, weights):
    """p' = p - sum_i w_i * min((p - p_i).n_i, 0) * n_i: p lifted above each vertex's tangent plane."""
    out = mi.Point3f(p)
    for p_i, n_i, w_i in zip(positions, normals, weights):
        below = dr.minimum(dr.dot(p - p_i, n_i), 0.0)
        out -= w_i * below * n_i
    return out


def epsilon(p):
    """Offset scale 1e-4 * (1 + max|p|) in scene units."""
    return 1e-4 * (1.0 + dr.max(dr.abs(p)))


def visibility(stage, p, side_normal, l, distance, active=True):
    """1 where the segment from p towards the light (unit l, ``distance`` away) is unblocked, else 0."""
    eps = epsilon(p)
    side = dr.select(dr.dot(side_normal, l) >= 0, 1.0, -1.0)
    origin = p + side_normal * (side * eps)
    maxt = dr.maximum(distance - 2.0 * eps, 0.0)
    ray = mi.Ray3f(origin, l, maxt, 0.0, dr.zeros(mi.Color0f))
    blocked = stage.ray_test(ray, active)
    return dr.select(blocked, 0.0, 1.0)
