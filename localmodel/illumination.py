"""Summing the terms at one point: the local illumination equation.

    I = ambient + sum_j [N.V > 0] * weight_j * C_j * ( Kd*max(N.L_j, 0) + Ks*spec_j )
    ambient = Ka*Ia                          (``ambient = "constant"``, the lecture's)
            = Ia*(Kd + Ks*A(s, N.V))         (``ambient = "albedo"``: a uniform environment)

evaluated wherever a pipeline lights (a face centroid, a vertex, a pixel).
N, L, V are world-space and point away from the surface (L towards the light,
V towards the eye); colours are linear RGB. With ``one_sided`` (physical)
surfaces are one-sided like the reference's BSDFs: seen from behind their
shading normal (N.V <= 0) they reflect no light, nor (albedo ambient) the
environment; a constant Ka*Ia stays. Without it (the lecture's shaders) the
[N.V > 0] factor is not traced at all. A light whose contribution is not a
finite float32 (it sits on the point, where 1/d^2 is infinite) contributes
nothing there, as in the reference (emitter_sum.py).

Every function takes the scene's ``traced.Traced`` spec: only the terms the
scene calls for are traced (no specular code without a specular material, no
Blinn-Phong code without a Blinn-Phong material, ...).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import drjit as dr
import mitsuba as mi

from . import albedo, microfacet, terms
from .lights import Incidence
from .numerics import param
from .traced import Traced

#: occlusion(j, L) -> 1 where light j is visible along L from the shaded points, else 0
#: (mi.Vector3f and mi.Float exist only once a variant is set: named as strings)
Occlusion = Callable[[int, "mi.Vector3f"], "mi.Float"]


@dataclass
class SurfaceMaterial:
    """Material parameters at the points being lit (Dr.Jit arrays, gathered per object).

    A field the scene's terms never read is None (e.g. ``shininess`` without specular).
    """

    kd: mi.Color3f
    ks: mi.Color3f | None
    ka: mi.Color3f | None
    shininess: mi.Float | None
    blinn: mi.Bool | None
    #: row of the material's (model, s) in ``albedo_tables`` (None: one row, row 0)
    albedo_row: mi.UInt32 | None = None
    #: the A(s, mu) tables (``arrays.SceneArrays.albedo_tables``; None without the albedo ambient)
    albedo_tables: mi.Float | None = None
    # -- gltf materials rendered with their own BRDF (``traced.gltf``; None otherwise)
    base: mi.Color3f | None = None
    metallic: mi.Float | None = None
    alpha: mi.Float | None = None
    f0d: mi.Float | None = None
    #: whether the point's material is one of those (None: all or none are)
    gltf: mi.Bool | None = None
    #: its alpha's row in ``gltf_tables`` (None: one alpha, row 0)
    gltf_row: mi.UInt32 | None = None
    #: Ed, A, B (``arrays.SceneArrays.gltf_tables``; None without the albedo ambient)
    gltf_tables: mi.Float | None = None


def specular(
    material: SurfaceMaterial,
    n: mi.Vector3f,
    l: mi.Vector3f,
    v: mi.Vector3f,
    n_dot_l: mi.Float,
    traced: Traced,
) -> mi.Color3f:
    """Ks * spec for one light, Phong or Blinn-Phong, classic or normalized.

    With both models in the scene the cosine (R.V or N.H) is a branch on the
    material's model (``dr.if_stmt``: a packet of samples on one material
    computes one of them, not both); the normalization is selected, then the
    cosine is clipped and the one power is taken. Whole-number shininesses (the
    common case) are raised by repeated squaring (``traced.shininess_bits``), any
    other by exp2(s log2 x); s is a kernel parameter either way.
    """
    s = material.shininess
    if len(traced.models) == 2:
        cosine = dr.if_stmt((n, l, v), material.blinn, terms.n_dot_h, terms.r_dot_v, label="lobe")
        norm = dr.select(material.blinn, terms.blinn_phong_normalization(s), terms.phong_normalization(s))
    elif "phong" in traced.models:
        cosine, norm = terms.r_dot_v(n, l, v), terms.phong_normalization(s)
    else:
        cosine, norm = terms.n_dot_h(n, l, v), terms.blinn_phong_normalization(s)
    lobe = terms.lobe(cosine, s, traced.shininess_bits)
    if traced.config.specular == "normalized":
        return terms.normalized_specular(material.ks, lobe, norm, n_dot_l)
    return terms.classic_specular(material.ks, lobe, n_dot_l)


def direct(
    material: SurfaceMaterial, n: mi.Vector3f, l: mi.Vector3f, v: mi.Vector3f, traced: Traced
) -> mi.Color3f:
    """Kd*max(N.L, 0) + Ks*spec: what one light of unit colour and weight reflects
    (a gltf material: pi * f * max(N.L, 0), microfacet.py)."""
    n_dot_l = dr.dot(n, l)
    if traced.gltf and not traced.classic_materials:
        return microfacet.direct(material, n, l, v, n_dot_l, traced.config.microfacet)
    result = terms.diffuse(material.kd, n, l)  # N.L traced once: Dr.Jit reuses the dot product
    if traced.has_specular:
        result += specular(material, n, l, v, n_dot_l, traced)
    if traced.gltf:
        result = dr.select(
            material.gltf, microfacet.direct(material, n, l, v, n_dot_l, traced.config.microfacet), result
        )
    return result


def ambient_term(material: SurfaceMaterial, n: mi.Vector3f, v: mi.Vector3f, traced: Traced) -> mi.Color3f:
    """Ka*Ia (``constant``) or Ia*(Kd + Ks*A(s, N.V)) (``albedo``: an unoccluded uniform sky)."""
    ia = param(mi.Color3f, traced.ambient)
    if traced.config.ambient == "constant":
        return terms.ambient(material.ka, ia)
    if traced.gltf:  # Ia (c_diff Ed + f0 A + B): microfacet.py
        row = material.gltf_row if material.gltf_row is not None else 0
        gltf = microfacet.ambient_reflectance(
            material, material.gltf_tables, row, dr.dot(n, v), traced.config.microfacet
        )
        if not traced.classic_materials:
            return terms.ambient(gltf, ia)
    reflectance = material.kd
    if traced.has_specular:
        row = material.albedo_row if material.albedo_row is not None else 0
        reflectance = reflectance + material.ks * albedo.lookup(material.albedo_tables, row, dr.dot(n, v))
    if traced.gltf:
        reflectance = dr.select(material.gltf, gltf, reflectance)
    return terms.ambient(reflectance, ia)


def shade(
    traced: Traced,
    material: SurfaceMaterial,
    n: mi.Vector3f,
    v: mi.Vector3f,
    incidences: Sequence[Incidence],
    occlusion: Occlusion | None = None,
) -> mi.Color3f:
    """The colour (linear RGB) at surface points with normal ``n``, unit direction ``v`` to the eye.

    The points themselves enter only through what the caller computed from them:
    ``incidences[j]`` is what light ``traced.lights[j]`` delivers at the points
    (``lights.Incidence``: unit L towards it, weight); ``occlusion(j, L)``
    (optional) returns 1 where light j is visible, else 0.
    """
    one_sided = traced.config.one_sided
    front = (dr.dot(n, v) > 0) if one_sided else None
    color = dr.zeros(mi.Color3f, 1)
    if traced.has_ambient:
        color = ambient_term(material, n, v, traced)
        if one_sided and traced.config.ambient == "albedo":
            color = dr.select(front, color, 0.0)
    for j, (light, incidence) in enumerate(zip(traced.lights, incidences)):
        l, weight = incidence.to_light, incidence.weight
        if occlusion is not None:
            weight = weight * occlusion(j, l)
        contribution = direct(material, n, l, v, traced) * (param(mi.Color3f, light.color) * weight)
        # drop a contribution float32 cannot hold (a light on the point: 1/d^2 = inf, inf*0 = NaN)
        finite = dr.isfinite(contribution[0] + contribution[1] + contribution[2])
        color += dr.select((front & finite) if one_sided else finite, contribution, 0.0)
    if traced.config.clamp:
        color = dr.clip(color, 0.0, 1.0)
    return color
