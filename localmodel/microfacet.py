"""The glTF metallic-roughness BRDF in the local model (``microfacet = "gltf"``, the physical preset).

Per light, what a light of unit colour and weight reflects (the local model's convention: a
light delivers irradiance pi * C, so a BRDF f reflects pi * f * N.L, as Kd * N.L for Kd/pi)::

    pi * f * max(N.L, 0),   zero where N.L <= 0 or N.V <= 0
    f = (1 - metallic) [(1 - F(f0d)) base/pi + F(f0d) D Vis] + metallic F(base) D Vis

with D (GGX), Vis (height-correlated Smith) and F (Schlick on |V.H|) exactly as
docs/physics.md ("Physically based materials") and ``reference/microfacet.py`` write them.

Its ambient (``ambient = "albedo"``) is the exact environment term of a uniform, unoccluded sky
Ia: F is linear in f0, so f = c_diff (1 - s5)/pi + (f0 (1 - s5) + s5) D Vis with s5 = (1 - |V.H|)^5,
c_diff = base (1 - metallic)(1 - f0d) and f0 = lerp(f0d, base, metallic), and

    ambient = Ia (c_diff Ed(mu) + f0 A(alpha, mu) + B(alpha, mu)),   mu = N.V
    Ed = int (1 - s5) cos/pi dL,   A = int (1 - s5) D Vis cos dL,   B = int s5 D Vis cos dL

(Karis 2013's split-sum environment BRDF without its approximations; Ed does not depend on
alpha). The integrals are tabulated over mu by quadrature in Dr.Jit, one table per distinct
alpha of the scene (:func:`tables`): A and B in GGX's own coordinates (half vectors by inverting
D's distribution of N.H: Gauss-Legendre nodes in u, tan^2(theta_h) = alpha^2 u / (1 - u)), Ed over
the cosine-weighted hemisphere; the midpoint rule in phi. The kernel interpolates linearly in mu
(``albedo.lookup``).
"""

from __future__ import annotations

import math
from functools import lru_cache

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.scenes.schema import MIN_ALPHA

from . import albedo, terms
from .numerics import safe_pow

#: mu = N.V samples of each table (albedo.py's grid: ``albedo.lookup`` reads both)
MU_SAMPLES = albedo.MU_SAMPLES
#: N.V = 0 reflects nothing: the tables' mu = 0 row is the limit at this mu
MU_FLOOR = 1e-4
#: Gauss-Legendre nodes in u and midpoint nodes in phi of the quadrature (albedo.grid's phi)
U_NODES, PHI_NODES = 64, albedo.PHI_NODES
#: the tables' rows: Ed (one, shared), then A and B per alpha
ROWS_PER_ALPHA = 2
#: a metallic-roughness texture's roughness varies per pixel: (A, B) on this many roughness
#: values r = r0 + (1 - r0) u^2, u = linspace(0, 1) (r0 = ROUGHNESS_FLOOR, alpha = r^2; denser
#: where A and B change fastest, at small r), interpolated linearly in u per pixel
#: (:func:`grid_row`), after the materials' own alphas; untextured materials keep their own rows.
#: Interpolated, A or B is at most 3e-3 from its exact table (at r ~ 0.05; docs/physics.md).
ROUGHNESS_ROWS = 33
#: the smallest roughness: alpha = r^2 is clamped to MIN_ALPHA = this^2
ROUGHNESS_FLOOR = math.sqrt(MIN_ALPHA)

#: ``LocalConfig.microfacet`` values that render the glTF BRDF (the first) or it with one term
#: dropped (the approximation ladder's microfacet rungs; their formulas are ``lightcheck.ablate``'s)
#:   gltf-blinn-phong-lobe: D = (s+2)/(2 pi) (N.H)^s, s = 2/alpha^2 - 2 (normalized: the same
#:                          energy, int D N.H dH = 1)
#:   gltf-no-fresnel:       F = f0 (both F(f0d) and F(base))
#:   gltf-no-masking:       Vis = 1/(4 N.L N.V)
VARIANTS = ("gltf", "gltf-blinn-phong-lobe", "gltf-no-fresnel", "gltf-no-masking")


def _fresnel_weight(v_dot_h):
    """s5 = (1 - |V.H|)^5 (Schlick's weight; |V.H| capped at 1 against rounding)."""
    return dr.power(1.0 - dr.minimum(dr.abs(v_dot_h), 1.0), 5)


def ggx(alpha, n_dot_h):
    """GGX's D = alpha^2 / (pi ((N.H)^2 (alpha^2 - 1) + 1)^2)."""
    a2 = alpha * alpha
    t = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0
    return a2 / (dr.pi * t * t)


def smith_vis(alpha, n_dot_v, n_dot_l):
    """The height-correlated Smith visibility G2 / (4 N.L N.V), for N.L, N.V > 0."""
    a2 = alpha * alpha
    return 0.5 / (
        n_dot_l * dr.sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2)
        + n_dot_v * dr.sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2)
    )


def brdf_parts(alpha, n_dot_v, n_dot_l, n_dot_h, variant="gltf"):
    """D * Vis of ``variant`` (GGX and height-correlated Smith for "gltf"), N.L, N.V > 0."""
    if variant == "gltf-blinn-phong-lobe":
        s = dr.maximum(2.0 / (alpha * alpha) - 2.0, 0.0)
        d = (s + 2.0) * (0.5 / dr.pi) * safe_pow(terms.clip_cosine(n_dot_h), s)
    else:
        d = ggx(alpha, n_dot_h)
    if variant == "gltf-no-masking":
        return d * (0.25 / (n_dot_l * n_dot_v))
    return d * smith_vis(alpha, n_dot_v, n_dot_l)


def direct(material, n, l, v, n_dot_l, variant="gltf"):
    """pi * f * max(N.L, 0) for one light of unit colour (zero unless N.L > 0 and N.V > 0);
    ``variant`` one of :data:`VARIANTS`."""
    n_dot_v = dr.dot(n, v)
    h = terms.half_vector(l, v, n)
    s5 = 0.0 if variant == "gltf-no-fresnel" else _fresnel_weight(dr.dot(v, h))
    m, f0d, base = material.metallic, material.f0d, material.base
    f_d = f0d + (1.0 - f0d) * s5
    f_base = base + (1.0 - base) * s5
    dv = brdf_parts(material.alpha, n_dot_v, n_dot_l, dr.dot(n, h), variant)
    f = (1.0 - m) * ((1.0 - f_d) * base * (1.0 / dr.pi) + f_d * dv) + m * f_base * dv
    valid = (n_dot_l > 0) & (n_dot_v > 0)
    return dr.select(valid, f * (dr.pi * n_dot_l), 0.0)


def grid_alphas() -> tuple:
    """The alphas of the :data:`ROUGHNESS_ROWS` roughness rows (a textured roughness's tables)."""
    u = np.linspace(0.0, 1.0, ROUGHNESS_ROWS)
    r = ROUGHNESS_FLOOR + (1.0 - ROUGHNESS_FLOOR) * u * u
    return tuple(float(x) ** 2 for x in r)


def grid_row(roughness):
    """(k, t): the roughness row below ``roughness`` (clipped to [ROUGHNESS_FLOOR, 1]) and the
    weight of the one above it (per point)."""
    steps = ROUGHNESS_ROWS - 1
    u = dr.sqrt(
        (dr.clip(roughness, ROUGHNESS_FLOOR, 1.0) - ROUGHNESS_FLOOR) * (1.0 / (1.0 - ROUGHNESS_FLOOR))
    )
    x = u * steps
    k = dr.minimum(mi.UInt32(dr.floor(x)), steps - 1)
    return k, x - mi.Float(k)


def ambient_reflectance(material, tables, row, mu, variant="gltf", blend=None):
    """c_diff Ed(mu) + f0 A(alpha, mu) + B(alpha, mu): what the surface reflects of a unit sky.

    ``row`` is the material's alpha index into ``tables`` (a Python int or a per-point UInt32),
    the tables those of ``variant`` (:func:`upload`); without Fresnel (F = f0) it is
    c_diff + f0 (A + B). ``blend`` (a metallic-roughness texture's, per point): A and B are
    ``row``'s and the next row's mixed with this weight of the next (0: ``row``'s own).
    """
    m, f0d, base = material.metallic, material.f0d, material.base
    c_diff = base * ((1.0 - m) * (1.0 - f0d))
    f0 = f0d + (base - f0d) * m
    first = 1 + ROWS_PER_ALPHA * row
    a = albedo.lookup(tables, first, mu)
    b = albedo.lookup(tables, first + 1, mu)
    if blend is not None:
        a = dr.fma(albedo.lookup(tables, first + ROWS_PER_ALPHA, mu) - a, blend, a)
        b = dr.fma(albedo.lookup(tables, first + ROWS_PER_ALPHA + 1, mu) - b, blend, b)
    if variant == "gltf-no-fresnel":
        return c_diff + f0 * (a + b)
    return c_diff * albedo.lookup(tables, 0, mu) + f0 * a + b


@lru_cache(maxsize=256)
def table(alpha: float, variant: str = "gltf") -> np.ndarray:
    """(A, B) of ``alpha`` at the MU_SAMPLES points mu = linspace(0, 1): a (2, MU_SAMPLES) array
    (of ``variant``'s D Vis: sampled by GGX's D all the same, the ratio of the two D weighs)."""
    x, w = np.polynomial.legendre.leggauss(U_NODES)
    u_nodes, u_weights = 0.5 * (x + 1.0), 0.5 * w
    mu, u, weight, sin_p, cos_p = albedo.grid(u_nodes, u_weights, MU_FLOOR)
    a2 = float(alpha) ** 2
    # GGX's N.H distribution D(h) (N.H) inverted: cos^2 = (1 - u) / (1 + (a2 - 1) u)
    cos2 = (1.0 - u) / (1.0 + (a2 - 1.0) * u)
    cos_h = dr.sqrt(cos2)
    sin_h = dr.safe_sqrt(1.0 - cos2)
    h = mi.Vector3f(sin_h * cos_p, sin_h * sin_p, cos_h)
    v = mi.Vector3f(dr.safe_sqrt(1.0 - mu * mu), 0.0, mu)
    v_dot_h = dr.dot(v, h)
    l = 2.0 * v_dot_h * h - v
    n_dot_l = l.z
    ok = (v_dot_h > 0) & (n_dot_l > 0)
    # f cos / pdf(L) with pdf(L) = D (N.H) / (4 V.H): GGX's D cancels
    alpha_f = mi.Float(float(alpha))
    if variant == "gltf":
        dv_over_d = smith_vis(alpha_f, mu, n_dot_l)
    else:
        dv_over_d = brdf_parts(alpha_f, mu, n_dot_l, cos_h, variant) / ggx(alpha_f, cos_h)
    common = dr.select(ok, dv_over_d * n_dot_l * 4.0 * v_dot_h / cos_h, 0.0) * weight
    s5 = _fresnel_weight(v_dot_h)  # (no Fresnel: A + B is what ambient_reflectance uses)
    per_mu = U_NODES * PHI_NODES
    a_part = np.array(common * (1.0 - s5), np.float64).reshape(MU_SAMPLES, per_mu).sum(axis=1)
    b_part = np.array(common * s5, np.float64).reshape(MU_SAMPLES, per_mu).sum(axis=1)
    out = np.stack([a_part, b_part])
    out.setflags(write=False)
    return out


@lru_cache(maxsize=1)
def diffuse_table() -> np.ndarray:
    """Ed(mu) = int (1 - s5) cos/pi dL over the cosine-weighted hemisphere (u = cos^2 theta)."""
    x, w = np.polynomial.legendre.leggauss(U_NODES)
    mu, u, weight, sin_p, cos_p = albedo.grid(0.5 * (x + 1.0), 0.5 * w, MU_FLOOR)
    cos_l = dr.sqrt(u)
    sin_l = dr.safe_sqrt(1.0 - u)
    l = mi.Vector3f(sin_l * cos_p, sin_l * sin_p, cos_l)
    v = mi.Vector3f(dr.safe_sqrt(1.0 - mu * mu), 0.0, mu)
    h = dr.normalize(l + v)
    value = (1.0 - _fresnel_weight(dr.dot(v, h))) * weight
    out = np.array(value, np.float64).reshape(MU_SAMPLES, U_NODES * PHI_NODES).sum(axis=1)
    out.setflags(write=False)
    return out


def upload(alphas, variant: str = "gltf") -> mi.Float:
    """Ed, then (A, B) of each alpha in ``alphas`` in that order, concatenated (MU_SAMPLES each)."""
    rows = [diffuse_table()[None]] + [table(a, variant) for a in alphas]
    return mi.Float(np.concatenate(rows).ravel().astype(np.float32))
