"""The scene's camera as OpenGL matrices (NumPy, float64, column vectors).

Mitsuba's ``perspective`` sensor with ``fov_axis = "y"``, looking from ``eye`` at
``target``, is the standard look-at view and a perspective projection with the
vertical fov and the film's aspect ratio W/H. Image row 0 is the top of the picture
(OpenGL's framebuffer row 0 is the bottom: the renderer flips rows when it reads back).

Near and far planes come from the bounding sphere (centre c, radius r) of the scene's
world-space vertices: far = |c - eye| + r, near = |c - eye| - r, kept above far * 1e-5
(the eye may be inside the sphere) and above Mitsuba's near clip, 1e-3.
"""

from __future__ import annotations

import math

import numpy as np

#: Mitsuba's ``near_clip`` in ``scenes.stage.sensor_dict``
MITSUBA_NEAR_CLIP = 1e-3


def look_at(eye, target, up) -> np.ndarray:
    """World -> camera: x right, y up, the camera looking along -z."""
    eye, target, up = (np.asarray(v, np.float64) for v in (eye, target, up))
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = right, true_up, -forward
    view[:3, 3] = -view[:3, :3] @ eye
    return view


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """Camera -> clip space (OpenGL's convention, depth in [-1, 1])."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def subpixel_shift(dx: float, dy: float, width: int, height: int) -> np.ndarray:
    """Clip-space translation moving the image by (dx, dy) pixels (x right, y up)."""
    t = np.eye(4)
    t[0, 3] = 2.0 * dx / width
    t[1, 3] = 2.0 * dy / height
    return t


def clip_planes(eye, points: np.ndarray) -> tuple[float, float]:
    """(near, far) enclosing ``points`` (world space, (N, 3)) seen from ``eye``."""
    points = np.asarray(points, np.float64)
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    distance = float(np.linalg.norm(centre - np.asarray(eye, np.float64)))
    far = (distance + radius) * 1.01 + 1e-6
    near = max(distance - radius, far * 1e-5, MITSUBA_NEAR_CLIP) * 0.99
    return near, far
