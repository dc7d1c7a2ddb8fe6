"""The specular lobe's directional albedo A(s, mu): what it reflects of a uniform environment.

Under a unit environment with no occlusion a surface of the reference's BRDF
reflects (docs/physics.md, "The ambient term")

    Kd + Ks * A(s, mu),   A(s, mu) = integral over the hemisphere of lobe(wi, wo) cos(theta_i) dwi,

mu = N.V = cos(theta_o), with the normalized lobes of the reference:

    Phong:       (s+2)/(2 pi) max(R.wi, 0)^s,  R the mirror of V about N
    Blinn-Phong: (s+8)/(8 pi) max(N.H, 0)^s,   H = normalize(wi + V)

The integral is computed by quadrature in the lobe's own coordinates (so
s = 1e4 is as easy as s = 1), once per (model, s), into a table over mu:

    Phong:   wi = cos(a) R + sin(a)(cos(phi) T + sin(phi) B), u = cos(a)^(s+1):
             A = (s+2)/(s+1) * mean_{u, phi} max(N.wi, 0)
    Blinn:   H = cos(a) N + ..., u = cos(a)^(s+1), wi = 2 (V.H) H - V, dwi = 4 (V.H) dwH:
             A = (s+8)/(s+1) * mean_{u, phi} [V.H > 0] (V.H) max(N.wi, 0)

Gauss-Legendre nodes in u, the midpoint rule in phi (periodic). A(s, 1) = 1
exactly for Phong; for Phong at high s, A ~ mu (the lobe ~ a mirror); Blinn-Phong
falls faster towards grazing and exceeds 1 by up to 7.5% at normal incidence.
The kernel interpolates the table linearly in mu (:func:`lookup`).
"""

from __future__ import annotations

from functools import lru_cache

import drjit as dr
import mitsuba as mi
import numpy as np

#: mu = N.V samples of a table: 0, 1/(MU_SAMPLES-1), ..., 1
MU_SAMPLES = 129
#: Gauss-Legendre nodes in u and midpoint nodes in phi of the quadrature
U_NODES, PHI_NODES = 48, 96


def grid(u_nodes, u_weights, mu_floor: float = 0.0):
    """The quadrature of every table (this one and microfacet.py's): mu, u, weight (of u and
    phi), sin phi, cos phi over MU_SAMPLES x len(u_nodes) x PHI_NODES; mu = linspace(0, 1), raised to
    ``mu_floor`` where a table's mu = 0 row is the limit towards N.V = 0."""
    per_mu = len(u_nodes) * PHI_NODES
    idx = dr.arange(mi.UInt32, MU_SAMPLES * per_mu)
    i_mu = idx // per_mu
    rest = idx - i_mu * per_mu
    i_u = rest // PHI_NODES
    i_phi = rest - i_u * PHI_NODES
    mu = mi.Float(i_mu) * (1.0 / (MU_SAMPLES - 1))
    if mu_floor > 0:
        mu = dr.maximum(mu, mu_floor)
    u = dr.gather(mi.Float, mi.Float(u_nodes.astype(np.float32)), i_u)
    weight = dr.gather(mi.Float, mi.Float(u_weights.astype(np.float32)), i_u) * (1.0 / PHI_NODES)
    phi = (mi.Float(i_phi) + 0.5) * (2.0 * np.pi / PHI_NODES)
    sin_p, cos_p = dr.sincos(phi)
    return mu, u, weight, sin_p, cos_p


@lru_cache(maxsize=256)
def table(model: str, shininess: float) -> np.ndarray:
    """A(s, mu) at the MU_SAMPLES points mu = linspace(0, 1) (float64 copy of a float32 sum)."""
    s = float(shininess)
    x, w = np.polynomial.legendre.leggauss(U_NODES)
    u_nodes = 0.5 * (x + 1.0)
    u_weights = 0.5 * w  # sum to 1 over [0, 1]
    mu, u, weight, sin_p, cos_p = grid(u_nodes, u_weights)

    exponent = dr.opaque(mi.Float, 1.0 / (s + 1.0))
    cos_a = dr.exp2(dr.log2(u) * exponent)
    sin_a = dr.safe_sqrt((1.0 - cos_a) * (1.0 + cos_a))
    v = mi.Vector3f(dr.safe_sqrt(1.0 - mu * mu), 0.0, mu)
    n = mi.Vector3f(0.0, 0.0, 1.0)
    if model == "phong":
        axis = 2.0 * mu * n - v  # R = the mirror of V: the lobe is symmetric in wi and V
        frame = mi.Frame3f(axis)
        wi = frame.to_world(mi.Vector3f(sin_a * cos_p, sin_a * sin_p, cos_a))
        value = dr.maximum(wi.z, 0.0)
        scale = (s + 2.0) / (s + 1.0)
    elif model == "blinn-phong":
        h = mi.Vector3f(sin_a * cos_p, sin_a * sin_p, cos_a)
        v_dot_h = dr.dot(v, h)
        wi = 2.0 * v_dot_h * h - v
        value = dr.select(v_dot_h > 0, v_dot_h * dr.maximum(wi.z, 0.0), 0.0)
        scale = (s + 8.0) / (s + 1.0)
    else:
        raise ValueError(f"unknown lighting model {model!r}")
    terms = np.array(value * weight, dtype=np.float64).reshape(MU_SAMPLES, U_NODES * PHI_NODES)
    out = scale * terms.sum(axis=1)
    out.setflags(write=False)
    return out


def lookup(tables: mi.Float, row, mu):
    """A at mu (clipped to [0, 1]) from row ``row`` of the concatenated ``tables``, linearly.

    ``tables`` holds MU_SAMPLES values per row; ``row`` is a Python int (one
    table in the scene: a constant) or a per-point mi.UInt32.
    """
    steps = MU_SAMPLES - 1
    x = dr.clip(mu, 0.0, 1.0) * steps
    i = dr.minimum(mi.UInt32(dr.floor(x)), steps - 1)
    t = x - mi.Float(i)
    base = row * MU_SAMPLES + i
    a0 = dr.gather(mi.Float, tables, base)
    a1 = dr.gather(mi.Float, tables, base + 1)
    return dr.fma(a1 - a0, t, a0)


def upload(keys: list) -> mi.Float:
    """The tables of ``keys`` ((model, s) pairs), concatenated in that order."""
    if not keys:
        return mi.Float(np.zeros(MU_SAMPLES, np.float32))
    return mi.Float(np.concatenate([table(m, s) for m, s in keys]).astype(np.float32))
