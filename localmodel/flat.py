"""Flat shading: one colour per face, lit once at its centroid with the face normal.

    c_f = (P_0 + P_1 + P_2) / 3,   n_f = normalize(normal_matrix(A) * normalize((p_1 - p_0) x (p_2 - p_0)))

(p_i object space, so the normal-matrix, vertex-renormalization and spaces
switches act here as on vertex normals: ``Frame.to_world_normal``). A degenerate
face (zero area) takes the mean of its vertex normals instead.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .illumination import shade
from .normals import normal_matrix, transform_normal  # noqa: F401 (fault injection patches these)
from .numerics import param, safe_normalize


def face_colors(frame, positions: mi.Point3f, normals: mi.Vector3f) -> mi.Color3f:
    """The lit colour of every face (a kernel over faces), from the world-space vertices."""
    data = frame.arrays
    faces = dr.arange(mi.UInt32, dr.width(data.face_object))
    obj = data.face_object
    idx = [dr.gather(mi.UInt32, data.faces, 3 * faces + k) for k in range(3)]
    p_obj = [dr.gather(mi.Point3f, data.positions, i) for i in idx]
    p_world = [dr.gather(mi.Point3f, positions, i) for i in idx]
    n_world = [dr.gather(mi.Vector3f, normals, i) for i in idx]
    centroid = (p_world[0] + p_world[1] + p_world[2]) * (1.0 / 3.0)

    mean_normal = safe_normalize(n_world[0] + n_world[1] + n_world[2], n_world[0])
    a = frame.model_3x3(obj)
    n_face = safe_normalize(dr.cross(p_obj[1] - p_obj[0], p_obj[2] - p_obj[0]), mi.Vector3f(0))
    degenerate = dr.all(n_face == 0)
    n = dr.select(degenerate, mean_normal, frame.to_world_normal(a, n_face))

    v = safe_normalize(param(mi.Point3f, frame.traced.eye) - centroid, n)
    material = frame.material(obj)  # a texture modulates per pixel (shade_pixels)
    return shade(frame.traced, material, n, v, frame.incidences(centroid, n), frame.occlusion(centroid, n))


def shade_pixels(frame, hit, active: mi.Bool) -> mi.Color3f:
    """A pixel takes its face's colour (times its texel, GL_MODULATE, with textures)."""
    color = dr.gather(mi.Color3f, frame.vertices.face_colors, hit.face, active)
    if frame.traced.textures:
        color *= frame.texel(hit.obj, frame.hit_uv(hit, active), active)
    return color
