"""Phong shading: interpolate the normal, light every pixel.

    N = renormalize((1 - b1 - b2) N_0 + b1 N_1 + b2 N_2),  P = the hit point,
    L = normalize(x_light - P),  V = normalize(eye - P) = -d (the camera ray)   (interpolate = "normal")

This is the lecture's pipeline exactly: it passes x_light - P and eye - P from
the vertex stage unnormalized, and since both are affine in P their
interpolation *is* x_light - P and eye - P at the pixel, normalized there.

``renormalize_fragment = false`` skips the renormalization of the interpolated N
(and, with ``interpolate = "all"``, of L and V): between vertices |N| < 1 and
every term darkens, highlights shrink.

With ``interpolate = "all"`` (a mistake) the *unit* L and V (and each light's
weight) are computed per vertex and interpolated, as a per-vertex pipeline
that normalizes too early would pass them on: wrong near a point light,
where L turns fast.
"""

from __future__ import annotations

import mitsuba as mi

from .illumination import shade
from .lights import Incidence
from .numerics import param, safe_normalize, unit
from .shadows import terminator_offset


def vertex_vectors(frame, p: mi.Point3f, n: mi.Vector3f) -> tuple[mi.Vector3f, list[Incidence]]:
    """Per-vertex unit V and each light's unit L and weight (for ``interpolate = "all"``)."""
    view = safe_normalize(param(mi.Point3f, frame.traced.eye) - p, n)
    incidences = [Incidence(mi.Vector3f(l), mi.Float(weight)) for l, weight in frame.incidences(p, n)]
    return view, incidences


def shade_pixels(frame, hit, active: mi.Bool) -> mi.Color3f:
    """The lit colour at each pixel's hit point with the interpolated normal."""
    vertices = frame.vertices
    normals = hit.corners(vertices.normals, active)
    n = sum((c * w for c, w in zip(normals, hit.weights)), mi.Vector3f(0.0))
    if frame.config.renormalize_fragment:
        # unit vertex normals give |N| <= 1; un-renormalized ones may be as long as 1e30
        n = unit(n, normals[0]) if frame.config.renormalize_vertex else safe_normalize(n, normals[0])
    # the hit point on its triangle: o + t d is off the surface by the camera distance's rounding
    positions = hit.corners(vertices.positions, active)
    p = hit.surface_point(positions)
    material = frame.material(hit.obj, active, frame.hit_uv(hit, active))

    if frame.config.interpolate == "all":
        renorm = (lambda x: unit(x, n)) if frame.config.renormalize_fragment else (lambda x: x)
        v = renorm(hit.interpolate(vertices.view, active))
        incidences = [
            Incidence(renorm(hit.interpolate(i.to_light, active)), hit.interpolate(i.weight, active))
            for i in vertices.incidences
        ]
    else:
        v = hit.view  # = normalize(eye - P) for the pinhole camera, without its rounding
        incidences = frame.incidences(p, n)

    occlusion = None
    if frame.config.shadows:
        lifted = terminator_offset(p, positions, normals, hit.weights)
        occlusion = frame.occlusion(lifted, n, active)
    return shade(frame.traced, material, n, v, incidences, occlusion)
