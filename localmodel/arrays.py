"""The scene's data uploaded for the local model's kernels: Dr.Jit arrays, once per scene.

Object-space meshes concatenated over objects (positions, normals, faces as
global vertex indices), per-vertex and per-face object indices, each object's
model matrix and material parameters, and the albedo tables of the ambient
term. Which of these a kernel reads is decided by ``traced.Traced``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.scenes import geometry, textures
from lightcheck.scenes.stage import object_key

from . import albedo, microfacet
from .traced import MaterialConstants, Traced

SHADING_IDS = {"flat": 0, "gouraud": 1, "phong": 2}


@dataclass(frozen=True)
class SceneArrays:
    """Per-vertex, per-face and per-object arrays (object space, concatenated over objects)."""

    positions: mi.Point3f  # p, object space
    normals: mi.Vector3f  # n, object space
    faces: mi.UInt32  # 3 global vertex indices per face
    vertex_object: mi.UInt32  # the object of each vertex
    face_object: mi.UInt32  # the object of each face
    face_offset: mi.UInt32  # per object: the index of its first face
    object_of_shape: mi.UInt32  # object index by Mitsuba shape registry id
    models_matrix: mi.Matrix4f  # per object: M
    kd: mi.Color3f
    ks: mi.Color3f
    ka: mi.Color3f
    shininess: mi.Float
    blinn: mi.Bool
    albedo_row: mi.UInt32  # per object: its row in albedo_tables (0 without specular)
    albedo_tables: mi.Float  # A(s, mu) of each distinct specular (model, s), concatenated
    base: mi.Color3f  # gltf materials (neutral for the others): base colour,
    metallic: mi.Float  # metallic, alpha, f0d, whether it is one, its alpha's row
    alpha: mi.Float
    f0d: mi.Float
    gltf: mi.Bool
    gltf_row: mi.UInt32
    gltf_tables: mi.Float  # Ed, then (A, B) per alpha (microfacet.py); 0 when unused
    shading_id: mi.UInt32  # per object: SHADING_IDS of its pipeline
    material_index: mi.UInt32  # per object: index into Traced.distinct_materials
    #: base-colour textures (``traced.textures``; placeholders without): per-vertex texture
    #: coordinates (0 on untextured objects), per object 1 + its index in ``textures`` (0: none),
    #: and each texture's linear texels, filtered as the reference's ``bitmap`` (textures.py)
    uvs: mi.Point2f = None
    texture_id: mi.UInt32 = None
    textures: tuple = ()
    #: metallic-roughness textures (``traced.mr_textures``; placeholders without): per object
    #: 1 + its index (0: none), its roughness factor, and each texture's texels (textures.data)
    mr_texture_id: mi.UInt32 = None
    mr_roughness: mi.Float = None
    mr_textures: tuple = ()


def _shape_table(stage, count: int) -> mi.UInt32:
    """object index for each Mitsuba shape registry id (``dr.reinterpret_array`` of a ShapePtr)."""
    keys = {object_key(i): i for i in range(count)}
    pairs = []
    for shape in stage.shapes():
        shape_id = dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0]
        pairs.append((shape_id, keys[shape.id()]))
    table = np.zeros(max(i for i, _ in pairs) + 1, dtype=np.uint32)
    for shape_id, index in pairs:
        table[shape_id] = index
    return mi.UInt32(table)


def _columns(rows) -> mi.Color3f:
    return mi.Color3f(np.ascontiguousarray(np.asarray(rows, np.float32).T))


def upload(scene, traced: Traced, stage) -> SceneArrays:
    """Upload ``scene``'s object-space meshes, matrices and materials."""
    objs = scene.objects
    meshes = [geometry.object_mesh(o) for o in objs]
    counts_v = [len(m.positions) for m in meshes]
    counts_f = [len(m.faces) for m in meshes]
    v_off = np.concatenate([[0], np.cumsum(counts_v)[:-1]]).astype(np.uint32)
    f_off = np.concatenate([[0], np.cumsum(counts_f)[:-1]]).astype(np.uint32)
    positions = np.concatenate([m.positions for m in meshes]).astype(np.float32)
    normals = np.concatenate([m.normals for m in meshes]).astype(np.float32)
    faces = np.concatenate([m.faces.astype(np.uint32) + o for m, o in zip(meshes, v_off)])
    matrices = np.stack([geometry.model_matrix(o) for o in objs]).astype(np.float32)

    uvs, texture_id, texture_arrays = _textures(scene, traced, meshes)
    mr_id, mr_roughness, mr_arrays = _mr_textures(scene, traced)
    mats = [MaterialConstants.of(scene.material_of(o), traced.config) for o in objs]
    index_of = {replace(m, albedo_row=0, gltf_row=0): i for i, m in enumerate(traced.distinct_materials)}
    material_index = [index_of[m] for m in mats]
    rows = [traced.distinct_materials[i] for i in material_index]
    return SceneArrays(
        positions=mi.Point3f(np.ascontiguousarray(positions.T)),
        normals=mi.Vector3f(np.ascontiguousarray(normals.T)),
        faces=mi.UInt32(faces.ravel()),
        vertex_object=mi.UInt32(np.repeat(np.arange(len(objs), dtype=np.uint32), counts_v)),
        face_object=mi.UInt32(np.repeat(np.arange(len(objs), dtype=np.uint32), counts_f)),
        face_offset=mi.UInt32(f_off),
        object_of_shape=_shape_table(stage, len(objs)),
        models_matrix=mi.Matrix4f(np.ascontiguousarray(matrices.transpose(1, 2, 0))),
        kd=_columns([m.kd for m in mats]),
        ks=_columns([m.ks for m in mats]),
        ka=_columns([m.ka for m in mats]),
        shininess=mi.Float(np.asarray([m.shininess for m in mats], np.float32)),
        blinn=mi.Bool(np.asarray([m.blinn for m in mats])),
        albedo_row=mi.UInt32(
            np.asarray([traced.distinct_materials[i].albedo_row for i in material_index], np.uint32)
        ),
        albedo_tables=albedo.upload(list(traced.albedo_keys)) if traced.uses_albedo else mi.Float(0.0),
        base=_columns([m.base for m in mats]),
        metallic=mi.Float(np.asarray([m.metallic for m in mats], np.float32)),
        alpha=mi.Float(np.asarray([m.alpha for m in mats], np.float32)),
        f0d=mi.Float(np.asarray([m.f0d for m in mats], np.float32)),
        gltf=mi.Bool(np.asarray([m.gltf for m in mats])),
        gltf_row=mi.UInt32(np.asarray([m.gltf_row for m in rows], np.uint32)),
        gltf_tables=microfacet.upload(traced.table_alphas, traced.config.microfacet)
        if traced.gltf and traced.uses_albedo
        else mi.Float(0.0),
        shading_id=mi.UInt32(np.asarray([SHADING_IDS[s] for s in traced.shadings], np.uint32)),
        material_index=mi.UInt32(np.asarray(material_index, np.uint32)),
        uvs=uvs,
        texture_id=texture_id,
        textures=texture_arrays,
        mr_texture_id=mr_id,
        mr_roughness=mr_roughness,
        mr_textures=mr_arrays,
    )


def _texture2f(texels) -> mi.Texture2f:
    """Texels (H, W, 3) as a ``Texture2f`` filtered as the reference's ``bitmap`` (textures.py)."""
    filter_mode = {"bilinear": dr.FilterMode.Linear, "nearest": dr.FilterMode.Nearest}
    wrap_mode = {"repeat": dr.WrapMode.Repeat, "clamp": dr.WrapMode.Clamp, "mirror": dr.WrapMode.Mirror}
    return mi.Texture2f(
        mi.TensorXf(np.array(texels, np.float32)),
        use_accel=False,
        filter_mode=filter_mode[textures.FILTER],
        wrap_mode=wrap_mode[textures.WRAP],
    )


def _textures(scene, traced: Traced, meshes) -> tuple:
    """(uvs, texture_id, textures) of ``SceneArrays``; placeholders without textures."""
    if not traced.uv_textured:
        return mi.Point2f(0.0), mi.UInt32(0), ()
    uvs, ids = [], []
    for i, (obj, mesh) in enumerate(zip(scene.objects, meshes)):
        path = geometry.texture_of(scene.material_of(obj))
        coords = geometry.object_texcoords(scene, i)
        uvs.append(coords if coords is not None else np.zeros((len(mesh.positions), 2), np.float32))
        ids.append(0 if path is None else 1 + traced.textures.index(path))
    arrays = tuple(_texture2f(textures.linear(path)) for path in traced.textures)
    coords = np.concatenate(uvs).astype(np.float32)
    return (mi.Point2f(np.ascontiguousarray(coords.T)), mi.UInt32(np.asarray(ids, np.uint32)), arrays)


def _mr_textures(scene, traced: Traced) -> tuple:
    """(mr_texture_id, mr_roughness, mr_textures) of ``SceneArrays``; placeholders without."""
    if not traced.mr_textures:
        return mi.UInt32(0), mi.Float(0.0), ()
    ids, rough = [], []
    for obj in scene.objects:
        material = scene.material_of(obj)
        path = geometry.metallic_roughness_of(material)
        ids.append(1 + traced.mr_textures.index(path) if path in traced.mr_textures else 0)
        rough.append(float(getattr(material, "roughness", 0.0)))
    arrays = tuple(_texture2f(textures.data(path)) for path in traced.mr_textures)
    return mi.UInt32(np.asarray(ids, np.uint32)), mi.Float(np.asarray(rough, np.float32)), arrays
