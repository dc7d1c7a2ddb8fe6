"""Gouraud shading: light every vertex, interpolate the colours across the triangle.

    I_v = shade(P_v, N_v, V_v),   I(pixel) = (1 - b1 - b2) I_0 + b1 I_1 + b2 I_2

Highlights that fall inside a triangle, between its vertices, are lost.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .illumination import shade
from .numerics import safe_normalize


def vertex_colors(frame):
    """The lit colour of every vertex (a kernel over vertices)."""
    p, n = frame.world_positions, frame.world_normals
    v = safe_normalize(mi.Point3f(frame.eye) - p, n)
    material = frame.material(frame.vertex_object)
    return shade(frame, material, p, n, v, frame.incidences(p, n), frame.occlusion(p, n))


def shade_pixels(frame, hit, active):
    """Barycentric interpolation of the three vertex colours."""
    return hit.interpolate(frame.per_vertex["vertex_colors"], active)
