"""Triangle meshes for the built-in shapes, and loading .ply / .obj files.

Conventions (see docs/scene-format.md, "Built-in shapes"):

* object space, y is up;
* every triangle is wound counter-clockwise seen from the side its vertex
  normals point to, so ``cross(p1 - p0, p2 - p0)`` points outwards;
* normals are unit length; vertices are duplicated where a shape has a sharp
  edge (cube edges, cylinder rims, the corners of the pawn's profile), so each
  copy carries the normal of its own side.

All geometry is computed in float64 and stored as float32 positions/normals
and uint32 faces. Everything except :func:`load_file` is plain numpy.

The round shapes (sphere, cylinder, torus, pawn) are *lathes*: a 2D profile
curve in the (r, y) half-plane is swept around the y axis. The profile is
walked so that the outside lies to its right; the 2D normal is then the
tangent turned clockwise, ``(t_y, -t_r)``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEFAULT_DETAIL = 32


@dataclass(frozen=True)
class MeshData:
    """Triangle mesh in object space."""

    positions: np.ndarray  # (V, 3) float32
    normals: np.ndarray  # (V, 3) float32, unit length
    faces: np.ndarray  # (F, 3) uint32, counter-clockwise seen from the side the normal points to
    #: (V, 2) float32 texture coordinates (glTF's: v = 0 is the image's top row), or None
    uvs: np.ndarray | None = None


#: The built-in shapes with texture coordinates (a texture on another one is refused):
#: the plane (u = (x + 1)/2, v = (z + 1)/2) and the cube (each face the whole image, see cube()).
#: The lathes (sphere, cylinder, torus, pawn) have none: their seam and poles would need
#: duplicated vertices, which changes their meshes for every scene.
TEXTURED_SHAPES = ("plane", "cube")


def _mesh(positions, normals, faces, uvs=None) -> MeshData:
    """Pack float64 arrays into a MeshData, re-normalising the normals."""
    normals = np.asarray(normals, np.float64)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    return MeshData(
        np.ascontiguousarray(positions, np.float32),
        np.ascontiguousarray(normals, np.float32),
        np.ascontiguousarray(faces, np.uint32).reshape(-1, 3),
        None if uvs is None else np.ascontiguousarray(uvs, np.float32).reshape(-1, 2),
    )


def face_normals(mesh: MeshData) -> np.ndarray:
    """Unit geometric normals (F, 3) float64 from the winding: cross(p1 - p0, p2 - p0)."""
    p = mesh.positions.astype(np.float64)[mesh.faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def smooth_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted smooth vertex normals (V, 3) float64.

    Each face adds cross(p1 - p0, p2 - p0), whose length is twice its area, to
    its three vertices; the sums are normalised. Vertices used by no face get
    (0, 1, 0).
    """
    p = np.asarray(positions, np.float64)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    n = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    acc = np.zeros_like(p)
    for k in range(3):
        np.add.at(acc, f[:, k], n)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.where(length > 0, acc / np.where(length > 0, length, 1), [0.0, 1.0, 0.0])


# --- profile curves and the lathe ----------------------------------------------


def _curve(f, steps: int) -> np.ndarray:
    """Sample a 2D curve f(t) -> (r, y), t in [0, 1], at steps + 1 points.

    Returns rows (r, y, n_r, n_y); the normal is the tangent (central
    difference of f) turned clockwise, i.e. pointing to the right of the
    direction of travel.
    """
    t, h = np.linspace(0.0, 1.0, steps + 1), 1e-6
    r, y = f(t)
    tr, ty = np.subtract(f(t + h), f(t - h))
    length = np.hypot(tr, ty)
    return np.stack([r, y, ty / length, -tr / length], axis=1)


def _line(p0, p1):
    """Straight segment from p0 to p1 in the (r, y) plane, as f(t)."""
    return lambda t: (p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1]))


def _arc(center, radius, a0, a1):
    """Circular arc from angle a0 to a1 (radians, 0 = +r, pi/2 = +y), as f(t).

    Increasing angles run counter-clockwise in the (r, y) plane (outside = the
    convex side); decreasing angles give a concave arc.
    """
    return lambda t: (
        center[0] + radius * np.cos(a0 + t * (a1 - a0)),
        center[1] + radius * np.sin(a0 + t * (a1 - a0)),
    )


def _on_circle(center, radius, a):
    """The point of a circle at angle a."""
    return (center[0] + radius * math.cos(a), center[1] + radius * math.sin(a))


def _lathe(pieces: list[np.ndarray], segments: int) -> MeshData:
    """Sweep profile pieces (rows r, y, n_r, n_y) around the y axis.

    A profile row becomes a ring of ``segments`` vertices (r cos phi, y,
    r sin phi), phi = 2 pi k / segments (the seam wraps around, no duplicate).
    Consecutive rings of a piece are joined by quads (a, b = next ring, c =
    next angle, d = both) split into (a, b, c) and (b, d, c); with the profile
    walked so the outside lies to its right this winds them counter-clockwise
    seen from outside. Pieces share no triangles: where one ends and the next
    begins, the ring is duplicated (a sharp corner with two normals). A ring
    at r = 0 is a pole: its triangles that would have zero area are left out.
    """
    if segments < 3:
        raise ValueError(f"a lathe needs at least 3 segments around, got {segments}")
    phi = 2.0 * np.pi * np.arange(segments) / segments
    cos, sin = np.cos(phi), np.sin(phi)
    positions, normals, faces, base = [], [], [], 0
    j = np.arange(segments)
    for rows in pieces:
        r = np.where(np.abs(rows[:, 0]) < 1e-9, 0.0, rows[:, 0])
        for ri, yi, nr, ny in zip(r, rows[:, 1], rows[:, 2], rows[:, 3]):
            positions.append(np.stack([ri * cos, np.full(segments, yi), ri * sin], axis=1))
            normals.append(np.stack([nr * cos, np.full(segments, ny), nr * sin], axis=1))
        for i in range(len(rows) - 1):
            a = base + i * segments + j
            b, c = a + segments, base + i * segments + (j + 1) % segments
            d = c + segments
            if r[i] > 0:
                faces.append(np.stack([a, b, c], axis=1))
            if r[i + 1] > 0:
                faces.append(np.stack([b, d, c], axis=1))
        base += len(rows) * segments
    return _mesh(np.concatenate(positions), np.concatenate(normals), np.concatenate(faces))


# --- built-in shapes ---------------------------------------------------------


def sphere(detail: int = DEFAULT_DETAIL) -> MeshData:
    """Unit sphere at the origin, UV-tessellated; smooth normals (normal = position).

    ``detail`` segments around y, ``max(detail // 2, 2)`` rings from pole to
    pole. Each pole is a ring of ``detail`` coincident vertices (one per
    segment) joined by triangles only, so no triangle has zero area.
    """
    rings = max(detail // 2, 2)
    return _lathe([_curve(_arc((0.0, 0.0), 1.0, -np.pi / 2, np.pi / 2), rings)], detail)


def cube() -> MeshData:
    """The cube [-1, 1]^3: 6 faces x 4 vertices (duplicated at the edges), 12 triangles.

    Face with outward normal n has tangents u, v with cross(u, v) = n; its
    corners n + s u + t v for (s, t) = (-1,-1), (1,-1), (1,1), (-1,1) run
    counter-clockwise seen from outside. Its texture coordinates are ((s + 1)/2, (t + 1)/2):
    every face shows the whole image.
    """
    axes = np.eye(3)
    positions: list[np.ndarray] = []
    normals: list[np.ndarray] = []
    uvs: list[tuple[float, float]] = []
    faces: list[tuple[int, int, int]] = []
    for k in range(3):
        for sign in (1.0, -1.0):
            n, u, v = sign * axes[k], axes[(k + 1) % 3], sign * axes[(k + 2) % 3]
            for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                positions.append(n + s * u + t * v)
                normals.append(n)
                uvs.append(((s + 1) / 2, (t + 1) / 2))
            o = len(faces) * 2
            faces += [(o, o + 1, o + 2), (o, o + 2, o + 3)]
    return _mesh(positions, normals, faces, uvs)


def plane(detail: int = 1) -> MeshData:
    """The square [-1, 1]^2 in the xz-plane at y = 0, normal +y.

    A grid of (detail + 1)^2 vertices, 2 detail^2 triangles. Vertex (i, k) sits
    at x = -1 + 2 i / detail, z = -1 + 2 k / detail; cross(+z, +x) = +y, so
    the triangles (i,k), (i,k+1), (i+1,k) wind counter-clockwise seen from +y. Its texture
    coordinates are u = (x + 1)/2, v = (z + 1)/2 (the image's top row at z = -1).
    """
    if detail < 1:
        raise ValueError(f"plane detail must be >= 1, got {detail}")
    s = np.linspace(-1.0, 1.0, detail + 1)
    x, z = np.meshgrid(s, s, indexing="ij")
    positions = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    normals = np.tile([0.0, 1.0, 0.0], (x.size, 1))
    i, k = np.meshgrid(np.arange(detail), np.arange(detail), indexing="ij")
    a = (i * (detail + 1) + k).ravel()
    b, c, d = a + 1, a + detail + 1, a + detail + 2  # (i,k+1), (i+1,k), (i+1,k+1)
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)])
    uvs = (positions[:, [0, 2]] + 1.0) / 2.0
    return _mesh(positions, normals, faces, uvs)


def cylinder(detail: int = DEFAULT_DETAIL) -> MeshData:
    """Capped cylinder, radius 1, y in [-1, 1], axis y, ``detail`` segments around.

    Three lathe pieces: bottom cap (normal -y), side (smooth radial normals),
    top cap (normal +y); the rims are duplicated so caps shade flat.
    """
    lo, hi = (0.0, -1.0), (0.0, 1.0)
    corners = [lo, (1.0, -1.0), (1.0, 1.0), hi]
    pieces = [_curve(_line(p0, p1), 1) for p0, p1 in zip(corners, corners[1:])]
    return _lathe(pieces, detail)


def torus(detail: int = DEFAULT_DETAIL) -> MeshData:
    """Torus in the xz-plane (axis y), major radius 1, minor radius 0.25.

    ``detail`` segments around the major circle, ``max(detail // 2, 3)``
    around the tube; smooth analytic normals (from the tube centre). The tube
    seam is a duplicated ring of vertices.
    """
    tube = max(detail // 2, 3)
    return _lathe([_curve(_arc((1.0, 0.0), 0.25, -np.pi, np.pi), tube)], detail)


def _pawn_profile(detail: int, curve=_curve) -> list:
    """Profile of the pawn, bottom to top, as lathe pieces (see :func:`pawn`).

    ``curve(f, steps)`` makes each piece; ``curve=lambda f, steps: steps``
    gives the pieces' step counts without sampling them.
    """
    step = 2.0 * np.pi / detail  # arcs as fine as the sweep

    def arc(c, rad, a0, a1):
        return curve(_arc(c, rad, a0, a1), max(1, math.ceil(abs(a1 - a0) / step - 1e-9)))

    def line(p0, p1):
        return curve(_line(p0, p1), 1)

    base_r, rim, fillet, taper = 0.6, 0.12, 0.20, math.radians(7.0)
    rim_c = (base_r - rim, 0.08)  # rounded rim of the base
    fil_c = (rim_c[0], rim_c[1] + rim + fillet)  # concave fillet up to the stem
    fil_end = _on_circle(fil_c, fillet, -np.pi + taper)
    stem_y = 1.2  # stem tapers by `taper` up to here
    stem_top = (fil_end[0] - (stem_y - fil_end[1]) * math.tan(taper), stem_y)
    col_r, col_h, neck_r = 0.34, 0.05, 0.15  # collar: disc with round edge
    head_rad = 0.32
    head_c = (0.0, 2.0 - head_rad)  # head ball, top at y = 2
    head_a0 = -math.acos(neck_r / head_rad)
    head_start = _on_circle(head_c, head_rad, head_a0)
    return [
        line((0.0, 0.0), (base_r, 0.0)),  # bottom disc
        line((base_r, 0.0), (base_r, rim_c[1])),  # base side
        arc(rim_c, rim, 0.0, np.pi / 2),  # rounded rim
        arc(fil_c, fillet, -np.pi / 2, -np.pi + taper),  # fillet
        line(fil_end, stem_top),  # stem
        line(stem_top, (col_r, stem_y)),  # collar underside
        arc((col_r, stem_y + col_h), col_h, -np.pi / 2, np.pi / 2),  # collar edge
        line((col_r, stem_y + 2 * col_h), (neck_r, stem_y + 2 * col_h)),  # collar top
        line((neck_r, stem_y + 2 * col_h), head_start),  # neck
        arc(head_c, head_rad, head_a0, np.pi / 2),  # head
    ]


def pawn(detail: int = DEFAULT_DETAIL) -> MeshData:
    """A chess pawn standing on y = 0, height 2 (top of the head at y = 2).

    A lathe of a profile (bottom to top): a flat bottom disc of radius 0.6
    (normal -y, closed at the axis), a short vertical side, a rounded rim, a
    concave fillet into a stem tapering from r ~ 0.28 to r ~ 0.18, a collar
    (r 0.34, rounded edge), a short neck and a ball head of radius 0.32
    closing at a pole on the axis. Normals are the profile tangent turned
    outwards; vertices are duplicated at every join of two profile pieces, so
    the sharp corners (bottom edge, stem/collar, collar/neck, neck/head) shade
    with two normals while the smooth joins get two equal normals. Arcs are
    split as finely as the ``detail`` segments around.
    """
    return _lathe(_pawn_profile(detail), detail)


BUILTIN_SHAPES: dict[str, Callable[..., MeshData]] = {
    "sphere": sphere,
    "cube": cube,
    "plane": plane,
    "cylinder": cylinder,
    "torus": torus,
    "pawn": pawn,
}


def triangle_count(shape: str, detail: int | None = None) -> int:
    """How many triangles :func:`builtin` makes, computed without building the mesh.

    A lathe piece of k steps joins k + 1 rings of ``detail`` vertices by 2 k
    ``detail`` triangles, less ``detail`` at each pole (a ring at r = 0).
    """
    if shape == "cube":
        return 12
    if shape == "plane":
        d = 1 if detail is None else detail
        return 2 * d * d
    d = DEFAULT_DETAIL if detail is None else detail
    if shape == "sphere":
        return d * (2 * max(d // 2, 2) - 2)  # two poles
    if shape == "cylinder":
        return 4 * d  # cap (one pole), side, cap (one pole)
    if shape == "torus":
        return 2 * d * max(d // 2, 3)
    if shape == "pawn":
        steps = _pawn_profile(d, curve=lambda f, k: k)
        return d * (2 * sum(steps) - 2)  # the bottom disc's and the head's poles
    raise ValueError(f"unknown shape {shape!r}; expected one of {', '.join(BUILTIN_SHAPES)}")


def builtin(shape: str, detail: int | None = None) -> MeshData:
    """The built-in shape called ``shape``; ``detail=None`` means its default
    (32 segments around; 1 subdivision for the plane; ignored for the cube)."""
    if shape not in BUILTIN_SHAPES:
        raise ValueError(f"unknown shape {shape!r}; expected one of {', '.join(BUILTIN_SHAPES)}")
    if shape == "cube":
        return cube()
    return BUILTIN_SHAPES[shape]() if detail is None else BUILTIN_SHAPES[shape](detail)


# --- files -------------------------------------------------------------------


def _short_reason(error: Exception) -> str:
    """Mitsuba's message without its "[file.cpp:123] ..." context chain and the file name."""
    text = (str(error).strip().splitlines() or [type(error).__name__])[0]
    tail = text.rsplit("]", 1)[-1].strip(" :")
    return re.sub(r'^(Error while loading \w+ file )?"[^"]*":\s*', "", tail) or text


def load_file(path) -> MeshData:
    """Load a .ply or .obj mesh through Mitsuba's own loaders, as stored.

    The Mitsuba variant must already be set. Normals are the file's; where
    the file has none Mitsuba computes smooth ones itself on loading (the
    ones its renderer uses), and if it still reports none they are computed
    here with :func:`smooth_normals`. Raises ValueError with a short reason
    for a missing, unsupported or unreadable file.
    """
    import mitsuba as mi

    path = Path(path)
    kind = path.suffix.lower().lstrip(".")
    if kind not in ("ply", "obj"):
        raise ValueError(f"unsupported mesh file {path.name!r}: expected .ply or .obj")
    if not path.is_file():
        raise ValueError(f"mesh file not found: {path}")
    if mi.variant() is None:
        raise RuntimeError("load_file needs a Mitsuba variant: call mi.set_variant() first")
    from . import meshcheck

    try:  # Mitsuba's loaders trust counts and indices: a bad index is a SIGSEGV there
        info = meshcheck.inspect(path)
    except OSError as error:
        raise ValueError(f"cannot read mesh {path.name!r}: {error.strerror or error}") from None
    except ValueError as error:
        raise ValueError(f"cannot read mesh {path.name!r}: {error}") from None
    try:
        mesh = mi.load_dict({"type": kind, "filename": str(path)})
    except Exception as error:  # Mitsuba raises RuntimeError with a long context chain
        raise ValueError(f"cannot read mesh {path.name!r}: {_short_reason(error)}") from None
    params = mi.traverse(mesh)
    positions = np.array(params["vertex_positions"], np.float64).reshape(-1, 3)
    faces = np.array(params["faces"], np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise ValueError(f"cannot read mesh {path.name!r}: it has no triangles")
    if faces.max() >= len(positions) or faces.min() < 0 or not np.isfinite(positions).all():
        raise ValueError(
            f"cannot read mesh {path.name!r}: Mitsuba read indices or positions "
            f"that are not valid ({info.vertices} vertices in the file)"
        )
    normals = np.array(params["vertex_normals"], np.float64).reshape(-1, 3)
    if not mesh.has_vertex_normals() or len(normals) != len(positions):
        normals = smooth_normals(positions, faces)
    uvs = None
    if mesh.has_vertex_texcoords():  # .ply u/v as stored; Mitsuba gives an .obj's vt as 1 - v
        uvs = np.array(params["vertex_texcoords"], np.float64).reshape(-1, 2)
        if len(uvs) != len(positions) or not np.isfinite(uvs).all():
            uvs = None
    return _mesh(positions, normals, faces, uvs)
