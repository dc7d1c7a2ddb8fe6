"""One frame of the local model: the vertex stage, then the pixel stage.

A :class:`Frame` joins what is traced (``traced.Traced``, plain values), the
uploaded arrays (``arrays.SceneArrays``) and the stage (the ``mi.Scene`` the
camera rays and shadow rays are cast against).

The vertex stage runs over all vertices of all objects at once: object-space
positions p and normals n (the scene's own arrays), each vertex's model
matrix M gathered by its object, then

    P = M p,    N = normal_matrix(A) n   (A the 3x3 part of M, see normals.py)

Pixels find their triangle with Mitsuba's ray casting (the shared stage) and
gather from these arrays; flat and Gouraud shading light faces and vertices
in kernels of their own, as a rasterizer's vertex stage would.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi

from lightcheck.scenes.schema import MIN_ALPHA

from . import arrays as arrays_module
from . import flat, gouraud, microfacet, phong
from . import traced as traced_module
from .arrays import SHADING_IDS, SceneArrays
from .config import LocalConfig
from .illumination import Occlusion, SurfaceMaterial
from .lights import DirectionalLight, Incidence
from .normals import normal_matrix, transform_normal
from .numerics import param, safe_length
from .shadows import visibility
from .traced import Traced

#: Material fields that decide which code runs (a lobe, a table row): traced as they are; the
#: others are values, passed as kernel parameters.
_STRUCTURE = {"blinn", "albedo_row", "gltf", "gltf_row"}


@dataclass
class Hit:
    """What a camera ray found: object, triangle, its three vertices and barycentric weights."""

    valid: mi.Bool
    obj: mi.UInt32
    face: mi.UInt32
    vertices: tuple[mi.UInt32, mi.UInt32, mi.UInt32]  # global vertex indices
    weights: tuple[mi.Float, mi.Float, mi.Float]  # (1 - b1 - b2, b1, b2)
    view: mi.Vector3f  # V = -d: unit, from the hit point towards the eye (the camera ray's own)

    def interpolate(self, values, active: mi.Bool | bool = True):
        """Barycentric interpolation of a per-vertex array at the hit points."""
        kind = type(values)
        result = dr.zeros(kind, 1)
        for index, w in zip(self.vertices, self.weights):
            result += dr.gather(kind, values, index, self.valid & active) * w
        return result

    def corners(self, values, active: mi.Bool | bool = True) -> tuple:
        """The three per-vertex values at the triangle's corners."""
        return tuple(dr.gather(type(values), values, i, self.valid & active) for i in self.vertices)

    def surface_point(self, corners: tuple) -> mi.Point3f:
        """The hit point as P0 + b1 (P1 - P0) + b2 (P2 - P0) from the triangle's corner positions.

        It lies on the triangle up to one rounding at its own magnitude, where
        ``p`` = o + t d rounds at the camera's: 2e-7 off a floor seen from 3
        units away, which is 20% of N.L under a light 1e-6 above that floor.
        """
        p0, p1, p2 = corners
        return p0 + (p1 - p0) * self.weights[1] + (p2 - p0) * self.weights[2]


@dataclass(frozen=True)
class VertexStage:
    """The per-frame results of the vertex stage (world space, one entry per vertex or face)."""

    positions: mi.Point3f  # P = M p
    normals: mi.Vector3f  # N (see Frame.to_world_normal)
    face_colors: mi.Color3f | None  # flat shading: each face's lit colour
    vertex_colors: mi.Color3f | None  # Gouraud shading: each vertex's lit colour
    #: Phong with ``interpolate = "all"``: the unit V and each light's Incidence per vertex
    view: mi.Vector3f | None
    incidences: tuple[Incidence, ...]


@dataclass
class Frame:
    """What is traced, the uploaded arrays, the stage, and (after :meth:`prepare`) the vertex stage."""

    traced: Traced
    arrays: SceneArrays
    stage: mi.Scene  # used for visibility (and local shadow rays)
    vertices: VertexStage | None = None

    @property
    def config(self) -> LocalConfig:
        return self.traced.config

    def material(
        self, obj: mi.UInt32, active: mi.Bool | bool = True, uv: mi.Point2f | None = None
    ) -> SurfaceMaterial:
        """Material parameters of objects ``obj``, fetching only what the scene's terms use.

        A scene with few distinct materials selects among their values (kernel parameters,
        ``numerics.param``; one gather of the material index); otherwise each field is gathered.
        With base-colour textures (``traced.textures``) and ``uv`` given (Phong shading), the
        texel at ``uv`` multiplies base, Kd and Ka (:meth:`texel`); Ks (a mapped gltf's f0)
        keeps the factor's. Flat and Gouraud light with the factor and modulate per pixel.
        A metallic-roughness texture (``traced.mr_textures``, Phong shading) sets metallic and
        alpha per pixel (:meth:`metallic_roughness`).
        """
        material = self._material(obj, active)
        if uv is None or not self.traced.uv_textured:
            return material
        if self.traced.textures:
            t = self.texel(obj, uv, active)
            for name in ("kd", "ka", "base"):
                if getattr(material, name) is not None:
                    setattr(material, name, getattr(material, name) * t)
        if self.traced.mr_textures:
            self.metallic_roughness(material, obj, uv, active)
        return material

    def metallic_roughness(self, material: SurfaceMaterial, obj: mi.UInt32, uv: mi.Point2f, active) -> None:
        """Where the object has a metallic-roughness texture: metallic = the factor x B and
        alpha = max((the roughness factor x G)^2, MIN_ALPHA) at ``uv`` (glTF; the reference's
        ``lc_gltf`` the same), Ka = c_diff of those (the constant ambient), and the albedo
        ambient's rows and weight of roughness (``microfacet.grid_row``)."""
        data = self.arrays
        ids = dr.gather(mi.UInt32, data.mr_texture_id, obj, active)
        g, b = mi.Float(1.0), mi.Float(1.0)
        for k, texture in enumerate(data.mr_textures):
            value = texture.eval(uv, active)
            g = dr.select(ids == k + 1, value[1], g)
            b = dr.select(ids == k + 1, value[2], b)
        mapped = ids > 0
        roughness = dr.gather(mi.Float, data.mr_roughness, obj, active) * g
        material.alpha = dr.select(mapped, dr.maximum(roughness * roughness, MIN_ALPHA), material.alpha)
        material.metallic = dr.select(mapped, material.metallic * b, material.metallic)
        if material.ka is not None and material.base is not None and material.f0d is not None:
            c_diff = material.base * ((1.0 - material.metallic) * (1.0 - material.f0d))
            material.ka = dr.select(mapped, c_diff, material.ka)
        if material.gltf_tables is not None:  # the albedo ambient: between two roughness rows
            k, t = microfacet.grid_row(roughness)
            row = mi.UInt32(len(self.traced.gltf_alphas)) + k
            own = material.gltf_row if material.gltf_row is not None else mi.UInt32(0)
            material.gltf_row = dr.select(mapped, row, own)
            material.gltf_blend = dr.select(mapped, t, 0.0)

    def hit_uv(self, hit: Hit, active: mi.Bool | bool = True) -> mi.Point2f | None:
        """The texture coordinates at each hit, interpolated (None without textures)."""
        return hit.interpolate(self.arrays.uvs, active) if self.traced.uv_textured else None

    def texel(self, obj: mi.UInt32, uv: mi.Point2f, active: mi.Bool | bool = True) -> mi.Color3f:
        """Each object's base-colour texture at ``uv`` (linear RGB; 1 where it has none)."""
        data = self.arrays
        result = mi.Color3f(1.0)
        ids = dr.gather(mi.UInt32, data.texture_id, obj, active)
        for k, texture in enumerate(data.textures):
            value = mi.Color3f(*texture.eval(uv, active)[:3])
            result = dr.select(ids == k + 1, value, result)
        return result

    def _material(self, obj: mi.UInt32, active: mi.Bool | bool = True) -> SurfaceMaterial:
        traced, data = self.traced, self.arrays
        need = traced.material_fields()
        types = {
            "kd": mi.Color3f,
            "ks": mi.Color3f,
            "ka": mi.Color3f,
            "shininess": mi.Float,
            "blinn": mi.Bool,
            "albedo_row": mi.UInt32,
        }
        if traced.gltf:
            types.update(
                {
                    "base": mi.Color3f,
                    "metallic": mi.Float,
                    "alpha": mi.Float,
                    "f0d": mi.Float,
                    "gltf": mi.Bool,
                    "gltf_row": mi.UInt32,
                }
            )
        if traced.materials_as_constants:
            index = None
            if len(traced.distinct_materials) > 1:
                index = dr.gather(mi.UInt32, data.material_index, obj, active)

            # one parameter per value of a material (its Ka = Kd shares Kd's, so Dr.Jit merges
            # the two selects), never shared between materials (equal values stay two parameters)
            params: dict = {}

            def value_of(name, k):
                v = getattr(traced.distinct_materials[k], name)
                if name in _STRUCTURE:
                    return types[name](v)
                key = (k, types[name], repr(v))
                if key not in params:
                    params[key] = param(types[name], v)
                return params[key]

            def field(name):
                values = [value_of(name, k) for k in range(len(traced.distinct_materials))]
                out = values[0]
                for k, value in enumerate(values[1:], start=1):
                    out = dr.select(index == k, value, out)
                return out
        else:

            def field(name):
                return dr.gather(types[name], getattr(data, name), obj, active)

        return SurfaceMaterial(
            **{k: field(k) if need[k] else None for k in types},
            albedo_tables=data.albedo_tables if traced.uses_albedo else None,
            gltf_tables=data.gltf_tables if traced.gltf and traced.uses_albedo else None,
        )

    def model_3x3(self, obj: mi.UInt32, active: mi.Bool | bool = True) -> mi.Matrix3f:
        """The 3x3 part A of each object's model matrix, gathered by ``obj``."""
        return mi.Matrix3f(dr.gather(mi.Matrix4f, self.arrays.models_matrix, obj, active))

    # -- the vertex stage ---------------------------------------------------

    def world_vertices(self) -> tuple[mi.Point3f, mi.Vector3f]:
        """World-space P = M p and N = normal_matrix(A) n for every vertex.

        N is renormalized unless ``renormalize_vertex`` is off; with ``spaces = "mixed"``
        it is the object-space n itself (the mistake: lit with world-space L and V).
        """
        data = self.arrays
        m = dr.gather(mi.Matrix4f, data.models_matrix, data.vertex_object)
        a = mi.Matrix3f(m)
        p = mi.Point3f(a @ mi.Vector3f(data.positions) + mi.Vector3f(m[0][3], m[1][3], m[2][3]))
        return p, self.to_world_normal(a, data.normals)

    def to_world_normal(self, a: mi.Matrix3f, n: mi.Vector3f) -> mi.Vector3f:
        """An object-space normal as the config's vertex stage maps it (see world_vertices)."""
        cfg = self.config
        if cfg.spaces == "mixed":
            return mi.Vector3f(n)
        nm = normal_matrix(a, cfg.normal_matrix, cfg.renormalize_vertex)
        return mi.Vector3f(transform_normal(nm, a, n, cfg.renormalize_vertex))

    def prepare(self) -> VertexStage:
        """Run the per-frame vertex (and, for flat / Gouraud, face and vertex lighting) kernels."""
        positions, normals = self.world_vertices()
        dr.eval(positions, normals)
        modes = self.traced.shading_modes
        faces = dr.width(self.arrays.face_object)
        face_colors = self.lit(flat.face_colors, positions, normals, faces) if "flat" in modes else None
        vertex_colors = (
            self.lit(gouraud.vertex_colors, positions, normals, dr.width(positions))
            if "gouraud" in modes
            else None
        )
        view = None
        incidences: list[Incidence] = []
        if "phong" in modes and self.config.interpolate == "all":
            view, incidences = phong.vertex_vectors(self, positions, normals)
        results = [x for x in (face_colors, vertex_colors, view) if x is not None]
        dr.eval(*results, *(x for i in incidences for x in i))
        self.vertices = VertexStage(positions, normals, face_colors, vertex_colors, view, tuple(incidences))
        return self.vertices

    def lit(self, lighting, positions: mi.Point3f, normals: mi.Vector3f, width: int) -> mi.Color3f:
        """One lighting kernel of the vertex stage, ``lighting(self, positions, normals)``
        (``flat.face_colors``, ``gouraud.vertex_colors``), ``width`` entries wide. A hook: the
        fit's frame (``runs.fit``) spreads its differentiable values to ``width`` first."""
        return lighting(self, positions, normals)

    # -- the pixel stage ----------------------------------------------------

    def intersect(self, ray: mi.Ray3f, active: mi.Bool | bool = True) -> Hit:
        """The triangle, object and barycentric weights each ray hits (``valid`` false: none)."""
        data = self.arrays
        pi = self.stage.ray_intersect_preliminary(ray, coherent=True, active=active)
        valid = pi.is_valid() & active
        shape_id = dr.reinterpret_array(mi.UInt32, pi.shape)
        obj = dr.gather(mi.UInt32, data.object_of_shape, shape_id, valid)
        face = dr.gather(mi.UInt32, data.face_offset, obj, valid) + pi.prim_index
        vertices = tuple(dr.gather(mi.UInt32, data.faces, 3 * face + k, valid) for k in range(3))
        b1, b2 = pi.prim_uv.x, pi.prim_uv.y
        return Hit(valid, obj, face, vertices, (1.0 - b1 - b2, b1, b2), -ray.d)

    def shade_pixels(self, hit: Hit) -> mi.Color3f:
        """Each hit's colour by its object's pipeline (black where ``hit.valid`` is false).

        The shading is a branch on ``hit.valid`` (``dr.if_stmt``): a packet of
        samples that all miss (the background) skips it, as Mitsuba's own
        surface interaction is computed only for rays that hit a shape. With
        several shading modes in the scene each pipeline is a branch of its own.
        """
        return dr.if_stmt(
            (hit,),
            hit.valid,
            self._shade_hits,
            lambda hit: dr.zeros(mi.Color3f, dr.width(hit.valid)),
            label="hit",
        )

    def _shade_hits(self, hit: Hit) -> mi.Color3f:
        pipelines = {"flat": flat.shade_pixels, "gouraud": gouraud.shade_pixels, "phong": phong.shade_pixels}
        modes = sorted(self.traced.shading_modes, key=SHADING_IDS.__getitem__)
        if len(modes) == 1:
            color = pipelines[modes[0]](self, hit, hit.valid)
        else:
            mode = dr.gather(mi.UInt32, self.arrays.shading_id, hit.obj, hit.valid)
            color = dr.zeros(mi.Color3f, dr.width(hit.valid))
            for name in modes:
                mask = hit.valid & (mode == SHADING_IDS[name])
                color = dr.if_stmt(
                    (hit, mask, color),
                    mask,
                    lambda hit, mask, _, name=name: pipelines[name](self, hit, mask),
                    lambda hit, mask, color: color,
                    label=name,
                )
        return dr.select(hit.valid, color, 0.0)

    def occlusion(
        self, p: mi.Point3f, side_normal: mi.Vector3f, active: mi.Bool | bool = True
    ) -> Occlusion | None:
        """A function (j, L) -> visibility of light j from points p, or None without shadow rays."""
        if not self.config.shadows:
            return None

        def visible(j: int, l: mi.Vector3f) -> mi.Float:
            light = self.traced.lights[j]
            if isinstance(light, DirectionalLight):
                distance = mi.Float(dr.inf)
            else:
                distance = safe_length(param(mi.Vector3f, light.position) - p)
            return visibility(self.stage, p, side_normal, l, distance, active)

        return visible

    def incidences(self, p: mi.Point3f, n: mi.Vector3f) -> list[Incidence]:
        """What every light delivers at points p (n is L's fallback where a light sits on p)."""
        return [light.incidence(p, n) for light in self.traced.lights]


def build(scene, config: LocalConfig, stage: mi.Scene) -> Frame:
    """The frame of ``scene`` under ``config``: its traced spec and its uploaded arrays."""
    traced = traced_module.of(scene, config)
    return Frame(traced, arrays_module.upload(scene, traced, stage), stage)
