"""Gouraud shading: light every vertex, interpolate the colours across the triangle.

    I_v = shade(P_v, N_v, V_v),   I(pixel) = (1 - b1 - b2) I_0 + b1 I_1 + b2 I_2

Highlights that fall inside a triangle, between its vertices, are lost.
"""

from __future__ import annotations

import mitsuba as mi

from .illumination import shade
from .numerics import param, safe_normalize


def vertex_colors(frame, p: mi.Point3f, n: mi.Vector3f) -> mi.Color3f:
    """The lit colour of every vertex (a kernel over vertices), at world-space P_v, N_v."""
    v = safe_normalize(param(mi.Point3f, frame.traced.eye) - p, n)
    material = frame.material(frame.arrays.vertex_object)  # a texture modulates per pixel
    return shade(frame.traced, material, n, v, frame.incidences(p, n), frame.occlusion(p, n))


def shade_pixels(frame, hit, active: mi.Bool) -> mi.Color3f:
    """Barycentric interpolation of the three vertex colours (times the pixel's texel,
    GL_MODULATE, with textures)."""
    color = hit.interpolate(frame.vertices.vertex_colors, active)
    if frame.traced.textures:
        color *= frame.texel(hit.obj, frame.hit_uv(hit, active), active)
    return color
