"""Everything one frame of the local model needs, uploaded once per scene.

The vertex stage runs over all vertices of all objects at once: object-space
positions p and normals n (the scene's own arrays), each vertex's model
matrix M gathered by its object, then

    P = M p,    N = normal_matrix(A) n   (A the 3x3 part of M, see normals.py)

Pixels find their triangle with Mitsuba's ray casting (the shared stage) and
gather from these arrays; flat and Gouraud shading light faces and vertices
in kernels of their own, as a rasterizer's vertex stage would.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.scenes import geometry
from lightcheck.scenes.stage import object_key

from . import albedo
from . import lights as light_models
from .config import LocalConfig
from .illumination import SurfaceMaterial
from .normals import normal_matrix, transform_normal

SHADING_IDS = {"flat": 0, "gouraud": 1, "phong": 2}
#: Up to this many distinct materials are selected as constants rather than gathered.
MAX_SELECTED_MATERIALS = 4


@dataclass
class Hit:
    """What a camera ray found: object, triangle, its three vertices and barycentric weights."""
    valid: mi.Bool
    obj: mi.UInt32
    face: mi.UInt32
    vertices: tuple  # three mi.UInt32 (global vertex indices)
    weights: tuple   # (1 - b1 - b2, b1, b2)
    view: mi.Vector3f  # V = -d: unit, from the hit point towards the eye (the camera ray's own)

    def interpolate(self, values, active=True):
        """Barycentric interpolation of a per-vertex array at the hit points."""
        kind = type(values)
        result = dr.zeros(kind, 1)
        for index, w in zip(self.vertices, self.weights):
            result += dr.gather(kind, values, index, self.valid & active) * w
        return result

    def corners(self, values, active=True):
        """The three per-vertex values at the triangle's corners."""
        return tuple(dr.gather(type(values), values, i, self.valid & active) for i in self.vertices)

    def surface_point(self, corners):
        """The hit point as P0 + b1 (P1 - P0) + b2 (P2 - P0) from the triangle's corner positions.

        It lies on the triangle up to one rounding at its own magnitude, where
        ``p`` = o + t d rounds at the camera's: 2e-7 off a floor seen from 3
        units away, which is 20% of N.L under a light 1e-6 above that floor.
        """
        p0, p1, p2 = corners
        return p0 + (p1 - p0) * self.weights[1] + (p2 - p0) * self.weights[2]


@dataclass
class Frame:
    """Uploaded scene data and the switches that decide what gets traced."""
    config: LocalConfig
    eye: tuple
    ambient: tuple
    lights: list
    models: set          # material models present: {"phong", "blinn-phong"}
    has_specular: bool
    #: the specular materials' shininesses, when they are few whole numbers (else empty):
    #: traced as constants (repeated squaring) instead of exp2(s log2 x) per pixel
    shininess_constants: tuple
    has_ambient: bool
    shadings: list       # shading mode per object
    stage: object        # the mi.Scene used for visibility (and local shadow rays)
    # object-space data, concatenated over objects
    positions: mi.Point3f
    normals: mi.Vector3f
    faces: mi.UInt32     # 3 global vertex indices per face
    vertex_object: mi.UInt32
    face_object: mi.UInt32
    face_offset: mi.UInt32
    object_of_shape: mi.UInt32
    models_matrix: mi.Matrix4f
    kd: mi.Color3f
    ks: mi.Color3f
    ka: mi.Color3f
    shininess: mi.Float
    blinn: mi.Bool
    albedo_row: mi.UInt32      # per object: its row in albedo_tables (0 without specular)
    albedo_tables: mi.Float    # A(s, mu) of each distinct specular (model, s), concatenated
    shading_id: mi.UInt32
    distinct_materials: list   # the parameters of each distinct material (_Constants)
    material_index: mi.UInt32  # index into distinct_materials, per object
    # results of the vertex stage (filled by prepare())
    world_positions: mi.Point3f = None
    world_normals: mi.Vector3f = None
    per_vertex: dict = field(default_factory=dict)

    @property
    def shading_modes(self) -> set:
        return set(self.shadings)

    def material(self, obj, active=True) -> SurfaceMaterial:
        """Material parameters of objects ``obj``, fetching only what the scene's terms use.

        A scene with few distinct materials selects among them as constants
        (one gather of the material index); otherwise each field is gathered.
        """
        spec, amb = self.has_specular, self.has_ambient
        albedo_ambient = amb and self.config.ambient == "albedo"
        need = {"kd": True, "ks": spec, "ka": amb and self.config.ambient == "constant",
                "shininess": spec, "blinn": len(self.models) == 2,
                "albedo_row": albedo_ambient and spec and len(self.albedo_keys) > 1}
        types = {"kd": mi.Color3f, "ks": mi.Color3f, "ka": mi.Color3f, "shininess": mi.Float,
                 "blinn": mi.Bool, "albedo_row": mi.UInt32}
        if len(self.distinct_materials) <= MAX_SELECTED_MATERIALS:
            index = None
            if len(self.distinct_materials) > 1:
                index = dr.gather(mi.UInt32, self.material_index, obj, active)

            def field(name):
                values = [types[name](getattr(m, name)) for m in self.distinct_materials]
                out = values[0]
                for k, value in enumerate(values[1:], start=1):
                    out = dr.select(index == k, value, out)
                return out
        else:
            def field(name):
                return dr.gather(types[name], getattr(self, name), obj, active)
        return SurfaceMaterial(**{k: field(k) if need[k] else None for k in types})

    @property
    def albedo_keys(self) -> list:
        """The distinct specular (model, shininess) pairs: one albedo table row each."""
        return list(dict.fromkeys((m.model, m.shininess) for m in self.distinct_materials
                                  if any(k > 0 for k in m.ks)))

    def model_3x3(self, obj, active=True):
        """The 3x3 part A of each object's model matrix, gathered by ``obj``."""
        return mi.Matrix3f(dr.gather(mi.Matrix4f, self.models_matrix, obj, active))

    # -- the vertex stage ---------------------------------------------------

    def vertex_stage(self):
        """World-space P = M p and N = normal_matrix(A) n for every vertex.

        N is renormalized unless ``renormalize_vertex`` is off; with ``spaces = "mixed"``
        it is the object-space n itself (the mistake: lit with world-space L and V).
        """
        m = dr.gather(mi.Matrix4f, self.models_matrix, self.vertex_object)
        a = mi.Matrix3f(m)
        p = mi.Point3f(a @ mi.Vector3f(self.positions) + mi.Vector3f(m[0][3], m[1][3], m[2][3]))
        return p, self.to_world_normal(a, self.normals)

    def to_world_normal(self, a, n):
        """An object-space normal as the config's vertex stage maps it (see vertex_stage)."""
        cfg = self.config
        if cfg.spaces == "mixed":
            return mi.Vector3f(n)
        nm = normal_matrix(a, cfg.normal_matrix, cfg.renormalize_vertex)
        return mi.Vector3f(transform_normal(nm, a, n, cfg.renormalize_vertex))

    def prepare(self):
        """Run the per-frame vertex (and, for flat / Gouraud, face and vertex lighting) kernels."""
        from . import flat, gouraud, phong

        self.world_positions, self.world_normals = self.vertex_stage()
        dr.eval(self.world_positions, self.world_normals)
        self.per_vertex = {}
        modes = self.shading_modes
        if "flat" in modes:
            self.per_vertex["face_colors"] = flat.face_colors(self)
        if "gouraud" in modes:
            self.per_vertex["vertex_colors"] = gouraud.vertex_colors(self)
        if "phong" in modes and self.config.interpolate == "all":
            self.per_vertex.update(phong.vertex_vectors(self))
        dr.eval(*self.per_vertex.values())

    # -- the pixel stage ----------------------------------------------------

    def intersect(self, ray, active=True) -> Hit:
        pi = self.stage.ray_intersect_preliminary(ray, coherent=True, active=active)
        valid = pi.is_valid() & active
        shape_id = dr.reinterpret_array(mi.UInt32, pi.shape)
        obj = dr.gather(mi.UInt32, self.object_of_shape, shape_id, valid)
        face = dr.gather(mi.UInt32, self.face_offset, obj, valid) + pi.prim_index
        vertices = tuple(dr.gather(mi.UInt32, self.faces, 3 * face + k, valid) for k in range(3))
        b1, b2 = pi.prim_uv.x, pi.prim_uv.y
        return Hit(valid, obj, face, vertices, (1.0 - b1 - b2, b1, b2), -ray.d)

    def shade_pixels(self, hit: Hit):
        from . import flat, gouraud, phong

        pipelines = {"flat": flat.shade_pixels, "gouraud": gouraud.shade_pixels,
                     "phong": phong.shade_pixels}
        modes = sorted(self.shading_modes, key=SHADING_IDS.get)
        if len(modes) == 1:
            color = pipelines[modes[0]](self, hit, hit.valid)
        else:
            mode = dr.gather(mi.UInt32, self.shading_id, hit.obj, hit.valid)
            color = dr.zeros(mi.Color3f, 1)
            for name in modes:
                mask = hit.valid & (mode == SHADING_IDS[name])
                color = dr.select(mask, pipelines[name](self, hit, mask), color)
        return dr.select(hit.valid, color, 0.0)

    def occlusion(self, p, side_normal, active=True):
        """A function (j, L) -> visibility of light j from points p, or None without shadow rays."""
        if not self.config.shadows:
            return None
        from .shadows import visibility
        from .numerics import safe_length

        def visible(j, l):
            light = self.lights[j]
            if isinstance(light, light_models.DirectionalLight):
                distance = mi.Float(dr.inf)
            else:
                distance = safe_length(mi.Vector3f(light.position) - p)
            return visibility(self.stage, p, side_normal, l, distance, active)
        return visible

    def incidences(self, p, n):
        """Every light's (L, weight) at points p (n is L's fallback where a light sits on p)."""
        return [light.incidence(p, n, self.config) for light in self.lights]


@dataclass(frozen=True)
class _Constants:
    kd: tuple
    ks: tuple
    ka: tuple
    shininess: float
    blinn: bool
    model: str
    albedo_row: int = 0


def _constants(m) -> _Constants:
    """A material's parameters as plain values (the fields of SurfaceMaterial)."""
    return _Constants(tuple(m.kd), tuple(m.ks), tuple(m.ambient_reflectance), float(m.shininess),
                      m.model == "blinn-phong", m.model)


def _few_constants(values: set, most: int = 4) -> tuple:
    """``values`` sorted, if one value, or up to ``most`` whole numbers; else ()."""
    from .numerics import MAX_SQUARING_EXPONENT

    whole = all(float(v).is_integer() and 0 <= v <= MAX_SQUARING_EXPONENT for v in values)
    if len(values) == 1 or (whole and len(values) <= most):
        return tuple(sorted(values))
    return ()


def _shape_table(stage, count: int):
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


def build(scene, config: LocalConfig, stage) -> Frame:
    """Upload ``scene``'s object-space meshes, matrices and materials for ``config``."""
    objs = scene.objects
    meshes = [geometry.object_mesh(o) for o in objs]
    counts_v = [len(m.positions) for m in meshes]
    counts_f = [len(m.faces) for m in meshes]
    v_off = np.concatenate([[0], np.cumsum(counts_v)[:-1]]).astype(np.uint32)
    f_off = np.concatenate([[0], np.cumsum(counts_f)[:-1]]).astype(np.uint32)
    positions = np.concatenate([m.positions for m in meshes]).astype(np.float32)
    normals = np.concatenate([m.normals for m in meshes]).astype(np.float32)
    faces = np.concatenate([m.faces.astype(np.uint32) + o for m, o in zip(meshes, v_off)])
    vertex_object = np.repeat(np.arange(len(objs), dtype=np.uint32), counts_v)
    face_object = np.repeat(np.arange(len(objs), dtype=np.uint32), counts_f)
    matrices = np.stack([geometry.model_matrix(o) for o in objs]).astype(np.float32)

    mats = [scene.material_of(o) for o in objs]
    distinct = list(dict.fromkeys(_constants(m) for m in mats))
    albedo_keys = list(dict.fromkeys((m.model, m.shininess) for m in distinct
                                     if any(k > 0 for k in m.ks)))
    row = {key: i for i, key in enumerate(albedo_keys)}
    distinct = [replace(m, albedo_row=row.get((m.model, m.shininess), 0)) for m in distinct]
    index_of = {replace(m, albedo_row=0): i for i, m in enumerate(distinct)}
    col = lambda rows: mi.Color3f(np.ascontiguousarray(np.asarray(rows, np.float32).T))  # noqa: E731
    shadings = [o.shading or config.shading for o in objs]
    lights = [light_models.from_scene(light) for light in scene.lights]
    return Frame(
        config=config,
        eye=tuple(scene.camera.eye),
        ambient=tuple(scene.ambient.color),
        lights=lights,
        models={m.model for m in mats if m.has_specular},
        has_specular=any(m.has_specular for m in mats),
        shininess_constants=_few_constants({m.shininess for m in mats if m.has_specular}),
        has_ambient=any(c > 0 for c in scene.ambient.color),
        shadings=shadings,
        stage=stage,
        positions=mi.Point3f(np.ascontiguousarray(positions.T)),
        normals=mi.Vector3f(np.ascontiguousarray(normals.T)),
        faces=mi.UInt32(faces.ravel()),
        vertex_object=mi.UInt32(vertex_object),
        face_object=mi.UInt32(face_object),
        face_offset=mi.UInt32(f_off),
        object_of_shape=_shape_table(stage, len(objs)),
        models_matrix=mi.Matrix4f(np.ascontiguousarray(matrices.transpose(1, 2, 0))),
        kd=col([m.kd for m in mats]),
        ks=col([m.ks for m in mats]),
        ka=col([m.ambient_reflectance for m in mats]),
        shininess=mi.Float(np.asarray([m.shininess for m in mats], np.float32)),
        blinn=mi.Bool(np.asarray([m.model == "blinn-phong" for m in mats])),
        albedo_row=mi.UInt32(np.asarray([distinct[index_of[_constants(m)]].albedo_row
                                         for m in mats], np.uint32)),
        albedo_tables=albedo.upload(albedo_keys) if (
            config.ambient == "albedo" and any(c > 0 for c in scene.ambient.color))
        else mi.Float(0.0),
        shading_id=mi.UInt32(np.asarray([SHADING_IDS[s] for s in shadings], np.uint32)),
        distinct_materials=distinct,
        material_index=mi.UInt32(np.asarray([index_of[_constants(m)] for m in mats],
                                            np.uint32)),
    )
