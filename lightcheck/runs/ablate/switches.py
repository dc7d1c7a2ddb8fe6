"""The switches: each approximation and each mistake as data, with its relevance predicate."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Literal

import numpy as np

from lightcheck.scenes import geometry
from lightcheck.scenes.schema import MIN_ALPHA

Kind = Literal["approximation", "mistake"]


@dataclass(frozen=True)
class Context:
    """What a relevance predicate may look at: the scene, the ladder's base config, its image."""

    scene: object
    base: object  # LocalConfig of the base rung
    base_image: np.ndarray


@dataclass(frozen=True)
class Switch:
    """One approximation or mistake: the config change that turns it on, and what it means.

    ``relevant(ctx)`` is None where the switch can change the scene's image, else the
    reason it cannot. ``formula`` is (what the rung computes, what its base computes).
    ``scale_lights`` (the no-attenuation rung) rescales the scene's lights to match.
    """

    name: str
    kind: Kind
    changes: dict
    what: str
    drops: str
    formula: tuple[str, str]
    relevant: Callable[[Context], str | None] = field(repr=False, compare=False)
    scale_lights: bool = False

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "kind": self.kind,
            "changes": dict(self.changes),
            "what": self.what,
            "drops": self.drops,
            "formula": list(self.formula),
        }


# -- relevance predicates ------------------------------------------------------------------


def _shadings(ctx: Context) -> set:
    return {obj.shading or ctx.base.shading for obj in ctx.scene.objects}


def _always(ctx):
    return None


def _has_specular(ctx):
    """A Phong or Blinn-Phong specular lobe (a gltf material's is its own BRDF on physical)."""
    used = (ctx.scene.material_of(o) for o in ctx.scene.objects)
    return None if any(m.has_specular and m.model != "gltf" for m in used) else "no specular material"


def _gltf_materials(ctx):
    return [m for m in (ctx.scene.material_of(o) for o in ctx.scene.objects) if m.model == "gltf"]


def _has_gltf(ctx):
    return None if _gltf_materials(ctx) else "no gltf material"


def _has_gltf_partly_rough(ctx):
    """The mix-up changes s only where MIN_ALPHA < roughness < 1 (r = r^2 at 1; both clamped
    to MIN_ALPHA below it)."""
    if any(MIN_ALPHA < m.roughness < 1 for m in _gltf_materials(ctx)):
        return None
    return f"no gltf material with roughness in ({MIN_ALPHA:g}, 1), where r and r^2 differ"


def _has_local_light(ctx):
    return None if ctx.scene.light_types() & {"point", "spot", "area"} else "no point, spot or area light"


def _has_spot(ctx):
    return None if "spot" in ctx.scene.light_types() else "no spot light"


def _has_gltf_spot(ctx):
    """A spot light imported from a glTF asset (the scene is the asset: ``Scene.origins``)."""
    if "spot" not in ctx.scene.light_types():
        return "no spot light"
    origins = getattr(ctx.scene, "origins", ())
    if any(not o.embedded and o.file.lower().endswith((".gltf", ".glb")) for o in origins):
        return None
    return "no spot light imported from glTF"


def _has_ambient(ctx):
    return None if ctx.scene.has_ambient else "no ambient light"


def _above_one(ctx):
    return None if ctx.base_image.max() > 1.0 else "no pixel above 1 in the physical render"


def _has_phong_shaded(ctx):
    return None if "phong" in _shadings(ctx) else "no object is Phong-shaded"


def _phong_and_varying_l_or_v(ctx):
    why = _has_phong_shaded(ctx)
    if (
        why is None
        and not (ctx.scene.light_types() & {"point", "spot", "area"})
        and not any(m.has_specular for m in ctx.scene.materials.values())
    ):
        why = "directional lights only and no specular: L is constant and V unused"
    return why


def _normals(scene):
    """Per object: (object-space unit normals (vertex and face), the 3x3 part A of M)."""
    out = []
    for obj in scene.objects:
        mesh = geometry.object_mesh(obj)
        p = mesh.positions.astype(np.float64)[mesh.faces.astype(np.int64)]
        faces = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        n = np.concatenate([mesh.normals.astype(np.float64), faces])
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        out.append((n, geometry.model_matrix(obj)[:3, :3]))
    return out


def _unit_rows(v):
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def _model_matrix_turns_normals(ctx):
    """M n and (M^T)^-1 n point different ways somewhere (non-uniform scale or shear acting on
    the normals: a floor scaled in x and z only keeps its normal)."""
    for n, a in _normals(ctx.scene):
        if np.abs(_unit_rows(n @ a.T) - _unit_rows(n @ np.linalg.inv(a))).max() > 1e-6:
            return None
    return "M n and (M^T)^-1 n point the same way for every normal (no non-uniform scale acts on them)"


def _world_differs_from_object(ctx):
    """Object-space and world-space normals differ somewhere (a rotation or a non-uniform
    scale); a rotation counts, though the normal matrix itself is then harmless."""
    for n, a in _normals(ctx.scene):
        if np.abs(_unit_rows(n @ np.linalg.inv(a)) - n).max() > 1e-6:
            return None
    return "every world normal equals its object-space normal (no rotation or non-uniform scale)"


def _normal_lengths_change(ctx):
    for n, a in _normals(ctx.scene):
        if np.abs(np.linalg.norm(n @ np.linalg.inv(a), axis=1) - 1.0).max() > 1e-6:
            return None
    return "(M^T)^-1 keeps every normal's length (no scale acts on the normals)"


# -- the switches ---------------------------------------------------------------------------

#: The approximations (docs/physics.md), each measured alone on top of ``physical``.
APPROXIMATIONS = (
    Switch(
        "gouraud shading",
        "approximation",
        {"shading": "gouraud"},
        "light the vertices, interpolate colours",
        "per-pixel lighting: highlights inside triangles",
        (
            "I(p) = b0 I(v0) + b1 I(v1) + b2 I(v2)   (lit at the vertices)",
            "I(p) = I(N(p), L(p), V(p))   (lit at every pixel)",
        ),
        _always,
    ),
    Switch(
        "flat shading",
        "approximation",
        {"shading": "flat"},
        "one colour per face, lit at its centroid",
        "smooth normals: the surface looks faceted",
        (
            "N(p) = normalize((v1 - v0) x (v2 - v0)), lit at the centroid",
            "N(p) = normalize(b0 N0 + b1 N1 + b2 N2)",
        ),
        _always,
    ),
    Switch(
        "classic specular",
        "approximation",
        {"specular": "classic"},
        "Ks (R.V)^s without normalization and cosine",
        "the (s+2)/2 normalization and the N.L factor: energy wrong, grows with s",
        (
            "Ks max(R.V, 0)^s [N.L > 0]   (Blinn: Ks max(N.H, 0)^s [N.L > 0])",
            "Ks (s+2)/2 max(R.V, 0)^s max(N.L, 0)   (Blinn: Ks (s+8)/8 max(N.H, 0)^s max(N.L, 0))",
        ),
        _has_specular,
    ),
    Switch(
        "no attenuation",
        "approximation",
        {"attenuation": "none"},
        "point and spot lights do not fall off; C scaled by 1/d_ref^2 to match at d_ref",
        "the 1/d^2 of a point source",
        ("E = C / d_ref^2", "E = C / d^2"),
        _has_local_light,
        scale_lights=True,
    ),
    Switch(
        "hard spot cone",
        "approximation",
        {"spot": "hard"},
        "full intensity inside the cutoff, none outside",
        "the smooth falloff between beam and cutoff",
        ("spot = 1 if angle < cutoff else 0", "spot = 1 inside the beam, linear in angle to 0 at the cutoff"),
        _has_spot,
    ),
    Switch(
        "glTF spot profile",
        "approximation",
        {"spot": "gltf"},
        "the spot's falloff as the glTF asset's engine draws it (KHR_lights_punctual)",
        "Mitsuba's ramp, linear in angle between beam (innerConeAngle) and cutoff (outerConeAngle)",
        (
            "spot = t^2,  t = clamp((cos angle - cos cutoff) / (cos beam - cos cutoff), 0, 1)",
            "spot = 1 inside the beam, linear in angle to 0 at the cutoff",
        ),
        _has_gltf_spot,
    ),
    Switch(
        "clamp to [0, 1]",
        "approximation",
        {"clamp": True},
        "output clipped to displayable range",
        "HDR values above 1",
        ("I' = min(I, 1)", "I' = I   (HDR, displayed by the same sRGB pipeline)"),
        _above_one,
    ),
    Switch(
        "ambient Ka*Ia",
        "approximation",
        {"ambient": "constant"},
        "constant ambient Ka*Ia",
        "Ia*(Kd + Ks*A(s, N.V)): what an unoccluded surface reflects of a uniform sky",
        ("Ka Ia", "Ia (Kd + Ks A(s, N.V))   (A: the lobe's directional albedo)"),
        _has_ambient,
    ),
    Switch(
        "no one-sided test",
        "approximation",
        {"one_sided": False},
        "points seen from behind their shading normal are lit too (the lecture's shaders)",
        "the one-sided BSDF: nothing reflected where N.V <= 0",
        (
            "I = Ia (Kd + Ks A(s, N.V)) + sum_j C_j w_j (Kd max(N.L, 0) + Ks spec_j)   at every N.V",
            "I = [N.V > 0] (Ia (Kd + Ks A(s, N.V)) + sum_j C_j w_j (Kd max(N.L, 0) + Ks spec_j))",
        ),
        _always,
    ),
    # gltf materials (localmodel/microfacet.py): one term of the glTF BRDF at a time, then all
    Switch(
        "Blinn-Phong lobe instead of GGX",
        "approximation",
        {"microfacet": "gltf-blinn-phong-lobe"},
        "the normalized Blinn-Phong lobe as the microfacet distribution, s = 2/alpha^2 - 2",
        "GGX's long tails: the glow around a highlight",
        ("D = (s+2)/(2 pi) (N.H)^s,   s = 2/alpha^2 - 2", "D = alpha^2 / (pi ((N.H)^2 (alpha^2 - 1) + 1)^2)"),
        _has_gltf,
    ),
    Switch(
        "no Fresnel",
        "approximation",
        {"microfacet": "gltf-no-fresnel"},
        "reflectance f0 at every angle",
        "Schlick's Fresnel: brighter reflections at grazing",
        ("F = f0", "F = f0 + (1 - f0) (1 - |V.H|)^5"),
        _has_gltf,
    ),
    Switch(
        "no masking",
        "approximation",
        {"microfacet": "gltf-no-masking"},
        "microfacets neither shadow nor mask each other",
        "Smith's masking-shadowing: too bright at grazing light and view",
        (
            "Vis = 1 / (4 N.L N.V)",
            "Vis = 0.5 / (N.L sqrt((N.V)^2 (1 - a^2) + a^2) + N.V sqrt((N.L)^2 (1 - a^2) + a^2))",
        ),
        _has_gltf,
    ),
    Switch(
        "Blinn-Phong mapping",
        "approximation",
        {"microfacet": "blinn-phong"},
        "the gltf material as the lecture's Kd, Ks, Blinn-Phong lobe",
        "the whole microfacet model: GGX, Fresnel, masking and the (1 - F) diffuse",
        (
            "Kd/pi + Ks (s+8)/(8 pi) (N.H)^s,   Kd = base (1-m)(1-f0d), Ks = f0, s = 2/alpha^2 - 2",
            "(1-m) [(1 - F(f0d)) base/pi + F(f0d) D Vis] + m F(base) D Vis",
        ),
        _has_gltf,
    ),
)

#: Kept for the report, which reads the approximations under this name.
SWITCHES = APPROXIMATIONS

#: The mistakes (docs/physics.md), each measured alone on top of ``classic``.
MISTAKES = (
    Switch(
        "model matrix for normals",
        "mistake",
        {"normal_matrix": "model"},
        "normals transformed by M like points",
        "the inverse transpose (M^T)^-1",
        ("N' = normalize(M N)", "N' = normalize((M^T)^-1 N)"),
        _model_matrix_turns_normals,
    ),
    Switch(
        "no renormalization after the transform",
        "mistake",
        {"renormalize_vertex": False},
        "transformed normals used at the length the matrix gives them",
        "normalize(N) in the vertex stage",
        ("N' = (M^T)^-1 N   (|N'| != 1 under scale)", "N' = normalize((M^T)^-1 N)"),
        _normal_lengths_change,
    ),
    Switch(
        "no renormalization after interpolation",
        "mistake",
        {"renormalize_fragment": False},
        "interpolated normals used at their shortened length",
        "normalize(N) in the fragment stage",
        (
            "N(p) = b0 N0 + b1 N1 + b2 N2   (|N| < 1 inside the triangle)",
            "N(p) = normalize(b0 N0 + b1 N1 + b2 N2)",
        ),
        _has_phong_shaded,
    ),
    Switch(
        "L and V normalized per vertex",
        "mistake",
        {"interpolate": "all"},
        "unit L, V computed at the vertices, then interpolated",
        "interpolating x_light - P and eye - P (affine in P: exact), normalized per pixel",
        (
            "L(p) = normalize(sum bi normalize(light - Pi))",
            "L(p) = normalize(sum bi (light - Pi)) = normalize(light - p)",
        ),
        _phong_and_varying_l_or_v,
    ),
    Switch(
        "vectors in different spaces",
        "mistake",
        {"spaces": "mixed"},
        "object-space normals lit with world-space L and V",
        "all vectors in the same (world) space",
        ("N.L with N in object space, L in world space", "N.L with both in world space"),
        _world_differs_from_object,
    ),
    Switch(
        "roughness taken for alpha",
        "mistake",
        {"roughness_as_alpha": True},
        "the gltf mapping's Blinn-Phong exponent from r instead of alpha = r^2",
        "s = 2/alpha^2 - 2 with alpha = r^2 (a too wide, too dim highlight otherwise)",
        ("s = 2/r^2 - 2", "s = 2/alpha^2 - 2,   alpha = r^2"),
        _has_gltf_partly_rough,
    ),
)
