"""The local lighting model of docs/physics.md in float64 NumPy: the independent check and a
benchmark row.

Nothing here imports ``localmodel``'s lighting code: the model is written from
docs/physics.md ("The physics contract", the presets, the mistakes) so that the tests'
agreement with it (tests/test_local_numpy_reference.py) is evidence, not a
tautology. One exception: the albedo ambient reads ``localmodel.albedo.table``
(tested on its own against brute-force quadrature in tests/test_ambient_null.py) and
interpolates it with ``np.interp``. Visibility comes from Mitsuba (:func:`cast`: ``ray_intersect_preliminary``
on the shared stage); everything after the hit (model matrix, normal matrix,
barycentric interpolation, L, V, the illumination equation) is NumPy float64.
``benchmarks/bench_local.py`` times it as the "float64 NumPy" row; the tests
import it through ``tests/local_helpers.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.scenes import geometry

# --- casting rays through the stage ------------------------------------------------------


@dataclass
class Hits:
    valid: np.ndarray  # (N,) bool
    obj: np.ndarray  # (N,) object index (scene order), -1 where nothing was hit
    prim: np.ndarray  # (N,) triangle index within the object's mesh
    b1: np.ndarray  # (N,) barycentric weight of faces[3i+1]
    b2: np.ndarray  # (N,) barycentric weight of faces[3i+2]


def cast(stage, o, d, maxt=None) -> Hits:
    """``stage.ray_intersect_preliminary`` for rays given as NumPy arrays."""
    o32 = np.ascontiguousarray(np.asarray(o, np.float32).T)
    d32 = np.ascontiguousarray(np.asarray(d, np.float32).T)
    maxt = np.full(o32.shape[1], np.inf, np.float32) if maxt is None else np.asarray(maxt, np.float32)
    ray = mi.Ray3f(mi.Point3f(o32), mi.Vector3f(d32), mi.Float(maxt), 0.0, dr.zeros(mi.Color0f))
    pi = stage.ray_intersect_preliminary(ray, coherent=True)
    valid = np.array(pi.is_valid())
    shape_ids = np.array(dr.reinterpret_array(mi.UInt32, pi.shape)).astype(np.int64)
    keys = {}
    for shape in stage.shapes():
        sid = int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0])
        keys[sid] = int(shape.id().removeprefix("obj_"))
    object_of_shape = np.full(max(keys) + 2, -1, np.int64)  # the last entry: any unknown id
    object_of_shape[list(keys)] = list(keys.values())
    obj = object_of_shape[np.minimum(shape_ids, len(object_of_shape) - 1)]
    obj = np.where(valid, obj, -1)
    uv = np.array(pi.prim_uv)
    with np.errstate(invalid="ignore"):  # a miss's index and uv are undefined: `valid` masks them
        return Hits(
            valid,
            obj,
            np.array(pi.prim_index).astype(np.int64),
            uv[0].astype(np.float64),
            uv[1].astype(np.float64),
        )


# --- the local model in NumPy float64 -----------------------------------------------------


def _unit(v):
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(length > 0, length, 1.0)


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def spot_falloff(theta, cutoff_deg, beam_deg, kind="smooth"):
    """Mitsuba's spot profile in angle (radians in, degrees for the cone): 1 / ramp / 0."""
    cutoff, beam = np.radians(cutoff_deg), np.radians(beam_deg)
    theta = np.asarray(theta, np.float64)
    if kind == "hard" or cutoff <= beam:
        return np.where(theta < cutoff, 1.0, 0.0)
    ramp = (cutoff - theta) / (cutoff - beam)
    return np.where(theta <= beam, 1.0, np.where(theta < cutoff, ramp, 0.0))


class NumpyLocal:
    """The local model of docs/physics.md in float64, for one scene and one :class:`LocalConfig`.

    Per object: world positions M p, normals (A^T)^-1 n (``np.linalg.inv``) or A n, per-vertex
    lighting inputs; per hit: barycentric interpolation and the illumination equation.
    """

    def __init__(self, scene, config):
        self.scene, self.config = scene, config
        self.eye = np.asarray(scene.camera.eye, np.float64)
        self.ia = np.asarray(scene.ambient.color, np.float64)
        self.lights = list(scene.lights)
        self.meshes, self.P, self.N = [], [], []
        for obj in scene.objects:
            mesh = geometry.object_mesh(obj)
            m = geometry.model_matrix(obj)
            a = m[:3, :3]
            p = mesh.positions.astype(np.float64) @ a.T + m[:3, 3]
            n = self.world_normal(a, mesh.normals.astype(np.float64))
            self.meshes.append(mesh)
            self.P.append(p)
            self.N.append(n)
        mats = [scene.material_of(o) for o in scene.objects]
        self.kd = np.array([m.kd for m in mats], np.float64)
        self.ks = np.array([m.ks for m in mats], np.float64)
        self.ka = np.array([m.ambient_reflectance for m in mats], np.float64)
        self.s = np.array([m.shininess for m in mats], np.float64)
        self.blinn = np.array([m.model == "blinn-phong" for m in mats])
        self.model = [m.model for m in mats]

    def world_normal(self, a, n):
        """The vertex stage of the config: (A^T)^-1 n or A n, renormalized or not; or n itself
        (``spaces = "mixed"``: object-space normals lit with world-space vectors)."""
        cfg = self.config
        if cfg.spaces == "mixed":
            return n
        nm = a if cfg.normal_matrix == "model" else np.linalg.inv(a).T
        n = n @ nm.T
        return _unit(n) if cfg.renormalize_vertex else n

    def albedo(self, obj, mu):
        """A(s, mu) of each point's material (the table of localmodel.albedo, see above)."""
        from lightcheck.localmodel import albedo

        grid = np.linspace(0.0, 1.0, albedo.MU_SAMPLES)
        out = np.zeros(len(obj))
        for i in np.unique(obj):
            sel = obj == i
            out[sel] = np.interp(np.clip(mu[sel], 0, 1), grid, albedo.table(self.model[i], float(self.s[i])))
        return out

    # lights ---------------------------------------------------------------------------
    def incidence(self, light, p):
        """(L unit towards the light, weight = attenuation * spot) at points p (N, 3)."""
        if light.type == "directional":
            l = -np.asarray(light.direction, np.float64)
            return np.broadcast_to(l / np.linalg.norm(l), p.shape), np.ones(len(p))
        d = np.asarray(light.position, np.float64) - p
        dist = np.linalg.norm(d, axis=1)
        l = d / dist[:, None]
        w = 1.0 / dist**2 if self.config.attenuation == "inverse-square" else np.ones(len(p))
        if light.type == "spot":
            axis = np.asarray(light.target, np.float64) - np.asarray(light.position, np.float64)
            axis /= np.linalg.norm(axis)
            theta = np.arccos(np.clip(_dot(-l, axis), -1.0, 1.0))
            w = w * spot_falloff(theta, light.cutoff, light.beam_width, self.config.spot)
        return l, w

    # the illumination equation --------------------------------------------------------
    def shade(self, obj, p, n, v, incidences):
        """Colour (N, 3) at points p with normal n (as given: not renormalized here), eye dir v."""
        cfg = self.config
        kd, ks, s, blinn = self.kd[obj], self.ks[obj], self.s[obj], self.blinn[obj]
        front = _dot(n, v) > 0 if cfg.one_sided else np.ones(len(p), bool)
        if cfg.ambient == "constant":
            color = self.ka[obj] * self.ia
        else:
            color = (kd + ks * self.albedo(obj, _dot(n, v))[:, None]) * self.ia
            color = np.where(front[:, None], color, 0.0)
        for light, (l, w) in zip(self.lights, incidences):
            nl = _dot(n, l)
            r = 2.0 * nl[:, None] * n - l
            h = _unit(l + v)
            x = np.where(blinn, _dot(n, h), _dot(r, v))
            x = np.maximum(x, 0.0)
            lobe = np.where(x > 0, np.power(np.where(x > 0, x, 1.0), s), 0.0)
            if cfg.specular == "normalized":
                norm = np.where(blinn, (s + 8.0) / 8.0, (s + 2.0) / 2.0)
                spec = ks * (norm * lobe * np.maximum(nl, 0.0))[:, None]
            else:
                spec = np.where((nl > 0)[:, None], ks * lobe[:, None], 0.0)
            direct = kd * np.maximum(nl, 0.0)[:, None] + spec
            color = color + np.where(front[:, None], direct * np.asarray(light.color) * w[:, None], 0.0)
        if cfg.clamp:
            color = np.clip(color, 0.0, 1.0)
        return color

    def corners(self, hits, arrays):
        """Per-vertex values at the three corners of each hit triangle: 3 x (N, k)."""
        out = [np.zeros((len(hits.obj), arrays[0].shape[1])) for _ in range(3)]
        for i, mesh in enumerate(self.meshes):
            sel = hits.valid & (hits.obj == i)
            f = mesh.faces.astype(np.int64)[hits.prim[sel]]
            for k in range(3):
                out[k][sel] = arrays[i][f[:, k]]
        return out

    def interpolate(self, hits, arrays):
        w0 = 1.0 - hits.b1 - hits.b2
        c = self.corners(hits, arrays)
        return w0[:, None] * c[0] + hits.b1[:, None] * c[1] + hits.b2[:, None] * c[2]

    def phong_pixels(self, hits):
        """Phong shading at hits (N, 3); 0 where nothing was hit. Also returns diagnostics."""
        cfg = self.config
        n = self.interpolate(hits, self.N)
        if cfg.renormalize_fragment:
            n = _unit(n)
        p = self.interpolate(hits, self.P)
        if cfg.interpolate == "all":
            fix = _unit if cfg.renormalize_fragment else (lambda x: x)
            vs = [_unit(self.eye - P) for P in self.P]
            v = fix(self.interpolate(hits, vs))
            incidences = []
            for light in self.lights:
                per_obj = [self.incidence(light, P) for P in self.P]
                ls = [np.ascontiguousarray(lw[0]) for lw in per_obj]
                ws = [lw[1][:, None] for lw in per_obj]
                incidences.append((fix(self.interpolate(hits, ls)), self.interpolate(hits, ws)[:, 0]))
        else:
            v = _unit(self.eye - p)
            incidences = [self.incidence(light, p) for light in self.lights]
        obj = np.where(hits.valid, hits.obj, 0)
        color = self.shade(obj, p, n, v, incidences)
        color = np.where(hits.valid[:, None], color, 0.0)
        diag = {
            "n_dot_v": _dot(n, v),
            "n_dot_l": [_dot(n, l) for l, _ in incidences],
            "l": [l for l, _ in incidences],
            "p": p,
            "n": n,
            "v": v,
        }
        return color, diag

    def pixels(self, hits):
        """Each hit shaded by its object's own pipeline (``shading``, else the config's)."""
        color, _ = self.phong_pixels(hits)
        for i, obj in enumerate(self.scene.objects):
            mode = obj.shading or self.config.shading
            sel = hits.valid & (hits.obj == i)
            if mode == "flat":
                color[sel] = self.face_colors(i)[hits.prim[sel]]
            elif mode == "gouraud":
                vc = [
                    self.vertex_colors(k) if k == i else np.zeros_like(self.P[k]) for k in range(len(self.P))
                ]
                color[sel] = self.interpolate(hits, vc)[sel]
        return color

    def vertex_colors(self, i):
        """Gouraud: the lit colour of every vertex of object i (V, 3)."""
        p, n = self.P[i], self.N[i]
        v = _unit(self.eye - p)
        obj = np.full(len(p), i)
        return self.shade(obj, p, n, v, [self.incidence(light, p) for light in self.lights])

    def face_colors(self, i):
        """Flat: the lit colour of every face of object i, at its centroid with its face normal."""
        mesh = self.meshes[i]
        m = geometry.model_matrix(self.scene.objects[i])
        a = m[:3, :3]
        f = mesh.faces.astype(np.int64)
        po = mesh.positions.astype(np.float64)[f]
        n_obj = _unit(np.cross(po[:, 1] - po[:, 0], po[:, 2] - po[:, 0]))
        n = self.world_normal(a, n_obj)
        c = self.P[i][f].mean(axis=1)
        v = _unit(self.eye - c)
        obj = np.full(len(c), i)
        return self.shade(obj, c, n, v, [self.incidence(light, c) for light in self.lights])


def pinhole_rays(camera, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Rays (o, d) through the pixel centres of a pinhole camera (vertical ``fov``), row-major.

    Pixel (i, j) looks along ``f + (2 (i + 0.5) / W - 1) a t r + (1 - 2 (j + 0.5) / H) t u``
    with ``t = tan(fov / 2)``, aspect ``a = W / H`` and the camera frame (r, u, f) from
    eye, target and up (as Mitsuba's ``look_at``; x to the right, y up in the image).
    """
    eye = np.asarray(camera.eye, np.float64)
    f = _unit(np.asarray(camera.target, np.float64) - eye)
    r = _unit(np.cross(f, np.asarray(camera.up, np.float64)))
    u = np.cross(r, f)
    t = np.tan(np.radians(camera.fov) / 2.0)
    x = (2.0 * (np.arange(width) + 0.5) / width - 1.0) * t * width / height
    y = (1.0 - 2.0 * (np.arange(height) + 0.5) / height) * t
    xx, yy = np.meshgrid(x, y)
    d = _unit(f + xx[..., None] * r + yy[..., None] * u).reshape(-1, 3)
    return np.broadcast_to(eye, d.shape).copy(), d
