"""The normal transform: why normals need (M^T)^-1, and a form of it that never divides by zero.

A tangent t of the surface maps like a point difference, t' = A t (A the
3x3 part of the model matrix M). A normal must stay perpendicular to every
tangent: n'.t' = 0 for all t with n.t = 0, which gives n' = (A^T)^-1 n.
Using A itself (the ``model`` variant) is wrong under non-uniform scale.

We use the cofactor matrix cof(A) = det(A) (A^T)^-1, whose rows are cross
products of A's rows. Multiplied by sign(det A) it points every normal the
way (A^T)^-1 does (mirrors included) and stays finite when A is singular
(a zero or 1e-7 scale): only the renormalization divides, and it is guarded.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .numerics import TINY, safe_normalize


def cofactor(a):
    """cof(A) = det(A) * (A^T)^-1, row i = row_{i+1} x row_{i+2} of A."""
    r0 = mi.Vector3f(a[0][0], a[0][1], a[0][2])
    r1 = mi.Vector3f(a[1][0], a[1][1], a[1][2])
    r2 = mi.Vector3f(a[2][0], a[2][1], a[2][2])
    c0, c1, c2 = dr.cross(r1, r2), dr.cross(r2, r0), dr.cross(r0, r1)
    return mi.Matrix3f(c0.x, c0.y, c0.z, c1.x, c1.y, c1.z, c2.x, c2.y, c2.z)


def determinant(a):
    """det(A) = row0 . (row1 x row2)."""
    r0 = mi.Vector3f(a[0][0], a[0][1], a[0][2])
    r1 = mi.Vector3f(a[1][0], a[1][1], a[1][2])
    r2 = mi.Vector3f(a[2][0], a[2][1], a[2][2])
    return dr.dot(r0, dr.cross(r1, r2))


def normal_matrix(a, kind: str = "inverse-transpose", renormalize: bool = True):
    """The matrix that maps object-space normals to world space.

    ``inverse-transpose``: sign(det A) * cof(A) when the result is renormalized
    (its scale does not matter), else the
    true (A^T)^-1 = cof(A) / det(A) (det clamped away from 0).
    ``model``: A itself, the classic mistake.
    """
    if kind == "model":
        return a
    det = determinant(a)
    sign = dr.select(det < 0, -1.0, 1.0)
    if renormalize:
        return cofactor(a) * sign
    return cofactor(a) * dr.rcp(sign * dr.maximum(dr.abs(det), TINY))


def transform_normal(matrix, a, n, renormalize: bool = True):
    """World-space normal ``matrix @ n``, renormalized to unit length if ``renormalize``.

    Where the transformed normal vanishes (a singular A flattening the
    surface along n) it falls back to normalize(A n), then to n.
    """
    m = matrix @ n
    if not renormalize:
        return m
    return safe_normalize(m, safe_normalize(a @ n, n))
