"""Model matrices and object-space meshes of a scene's objects (NumPy, float64)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from . import limits, meshes
from .errors import SceneError
from .schema import Object


def rotation(axis, angle_deg: float) -> np.ndarray:
    """3x3 rotation by ``angle_deg`` degrees about ``axis`` (right-handed, Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = np.radians(angle_deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * (k @ k)


def model_matrix(obj: Object) -> np.ndarray:
    """The 4x4 model matrix M = translate * rotate * scale (or the object's ``matrix``)."""
    if obj.matrix is not None:
        return np.asarray(obj.matrix, dtype=np.float64)
    m = np.eye(4)
    s = np.diag(obj.scale if obj.scale is not None else (1.0, 1.0, 1.0))
    r = rotation(obj.rotate[:3], obj.rotate[3]) if obj.rotate is not None else np.eye(3)
    m[:3, :3] = r @ s
    if obj.translate is not None:
        m[:3, 3] = obj.translate
    return m


def cofactor(a: np.ndarray) -> np.ndarray:
    """Cofactor matrix of a 3x3 matrix: cof(A) = det(A) * A^-T, defined even when det(A) = 0."""
    return np.stack(
        [np.cross(a[:, 1], a[:, 2]), np.cross(a[:, 2], a[:, 0]), np.cross(a[:, 0], a[:, 1])], axis=1
    )


def normal_matrix(m: np.ndarray) -> np.ndarray:
    """sign(det A) * cof(A) for the 3x3 part A of ``m``: the inverse transpose up to a positive scale.

    Normals transformed by it point the way (A^T)^-1 n points, need only to be
    renormalized, and stay finite for singular A (sign(0) is taken as +1).
    """
    a = np.asarray(m, dtype=np.float64)[:3, :3]
    sign = -1.0 if np.linalg.det(a) < 0 else 1.0
    return sign * cofactor(a)


def transform_normals(normals: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Unit world-space normals: normalize(N n), falling back to normalize(A n), then n, where N n ~ 0."""
    a = np.asarray(m, dtype=np.float64)[:3, :3]
    n = np.asarray(normals, dtype=np.float64)
    out = n @ normal_matrix(m).T
    for fallback in (n @ a.T, n):
        length = np.linalg.norm(out, axis=1, keepdims=True)
        bad = (length[:, 0] <= 1e-30) | ~np.isfinite(length[:, 0])
        out[bad] = fallback[bad]
    length = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.where(length > 0, length, 1.0)


def transform_points(points: np.ndarray, m: np.ndarray) -> np.ndarray:
    """World-space positions M p."""
    m = np.asarray(m, dtype=np.float64)
    return np.asarray(points, dtype=np.float64) @ m[:3, :3].T + m[:3, 3]


@lru_cache(maxsize=64)
def _cached_mesh(shape: str, detail: int | None, file: str | None) -> meshes.MeshData:
    if shape == "mesh":
        return meshes.load_file(file)
    return meshes.builtin(shape, detail)


def object_mesh(obj: Object) -> meshes.MeshData:
    """The object's mesh in object space (built-in shape, or its file through Mitsuba).

    A mesh file that cannot be read, or is over the size limits, raises a
    SceneError naming the scene file and the key: ``s.toml: objects[0].file: ...``.
    """
    if obj.file is None:
        return _cached_mesh(obj.shape, obj.detail, obj.file)
    where = f"{obj._where or 'objects[?]'}.file"
    limits.check_mesh_file(obj.file, where)
    try:
        data = _cached_mesh(obj.shape, obj.detail, obj.file)
    except ValueError as exc:
        raise SceneError(f"{where}: {exc}") from None
    limits.check_mesh_triangles(len(data.faces), Path(obj.file).name, where)
    return data


#: a material's keys naming an image file (scenes/textures.py); each needs texture coordinates
TEXTURE_KEYS = ("base_color_texture", "metallic_roughness_texture")


def texture_of(material) -> str | None:
    """The material's ``base_color_texture`` (an absolute path once the scene is loaded), or None."""
    return getattr(material, "base_color_texture", None)


def metallic_roughness_of(material) -> str | None:
    """A ``gltf`` material's ``metallic_roughness_texture`` (an absolute path once loaded), or None."""
    return getattr(material, "metallic_roughness_texture", None)


def texture_key(material) -> str | None:
    """The first of :data:`TEXTURE_KEYS` the material sets (None: it is untextured)."""
    return next((k for k in TEXTURE_KEYS if getattr(material, k, None) is not None), None)


def object_texcoords(scene, index: int) -> np.ndarray | None:
    """Object ``index``'s (V, 2) texture coordinates where its material has a texture, else None.

    A textured material on a mesh without texture coordinates raises a SceneError (one line).
    """
    obj = scene.objects[index]
    material = scene.material_of(obj)
    key = texture_key(material)
    if key is None:
        return None
    uvs = object_mesh(obj).uvs
    if uvs is None:
        where = obj._where or f"objects[{index}]"
        what = Path(obj.file).name if obj.file is not None else f"a {obj.shape}"
        raise SceneError(
            f"{where}.material: {what} has no texture coordinates, but its material "
            f"{obj.material} has a {key}"
        )
    return uvs
