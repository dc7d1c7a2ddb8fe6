"""The lighting terms of the local model, one function each.

All vectors are in world space and point *away* from the surface: N the
normal, L towards the light, V towards the eye. N is unit unless the
renormalization switch is off (then its length < 1 darkens every term).

    I = Ka*Ia + sum_j weight_j * C_j * ( Kd*max(N.L, 0) + Ks*spec_j )
"""

from __future__ import annotations

import drjit as dr

from .numerics import safe_pow, unit


def ambient(ka, ia):
    """Ambient term Ka * Ia (Ia the scene's ambient colour)."""
    return ka * ia


def lambert(n, l):
    """Lambert's cosine max(N.L, 0)."""
    return dr.maximum(dr.dot(n, l), 0.0)


def diffuse(kd, n, l):
    """The diffuse term Kd * max(N.L, 0)."""
    return kd * lambert(n, l)


def reflect(l, n):
    """Mirror direction of L about N: R = 2(N.L)N - L."""
    return 2.0 * dr.dot(n, l) * n - l


def clip_cosine(c):
    """A lobe's cosine clipped to [0, 1].

    The upper clip matters: rounding gives R.V or N.H up to 1 + 2e-7, which
    s = 1e6 would raise to 1.27.
    """
    return dr.clip(c, 0.0, 1.0)


def r_dot_v(n, l, v):
    """R.V with R = 2(N.L)N - L (unclipped)."""
    return dr.dot(reflect(l, n), v)


def phong_cosine(n, l, v):
    """max(R.V, 0) with R = 2(N.L)N - L: the cosine Phong's lobe raises to the shininess."""
    return clip_cosine(r_dot_v(n, l, v))


def lobe(cosine, shininess, bits: int = 0):
    """A lobe: its cosine (R.V or N.H, unclipped) clipped to [0, 1], raised to the shininess
    (whole numbers below 2^bits by repeated squaring, ``numerics.safe_pow``)."""
    return safe_pow(clip_cosine(cosine), shininess, bits)


def phong_lobe(n, l, v, shininess):
    """Phong's lobe max(R.V, 0)^s with R = 2(N.L)N - L."""
    return lobe(r_dot_v(n, l, v), shininess)


def half_vector(l, v, n):
    """H = normalize(L + V); where L = -V (H undefined) it falls back to N."""
    return unit(l + v, n)  # |L + V| <= 2


def n_dot_h(n, l, v):
    """N.H with H = normalize(L + V) (unclipped)."""
    return dr.dot(n, half_vector(l, v, n))


def blinn_phong_cosine(n, l, v):
    """max(N.H, 0) with H = normalize(L + V): the cosine Blinn-Phong's lobe raises to the shininess."""
    return clip_cosine(n_dot_h(n, l, v))


def blinn_phong_lobe(n, l, v, shininess):
    """Blinn-Phong's lobe max(N.H, 0)^s with H = normalize(L + V)."""
    return lobe(n_dot_h(n, l, v), shininess)


def phong_normalization(shininess):
    """(s + 2) / 2: the factor that makes Phong's lobe, times pi, the normalized BRDF (s+2)/(2 pi)."""
    return (shininess + 2.0) * 0.5


def blinn_phong_normalization(shininess):
    """(s + 8) / 8: likewise for Blinn-Phong's (s+8)/(8 pi)."""
    return (shininess + 8.0) * 0.125


def classic_specular(ks, lobe, n_dot_l):
    """The lecture's specular term Ks * lobe, zero where N.L <= 0 (no cosine, no normalization)."""
    return dr.select(n_dot_l > 0, ks * lobe, 0.0)


def normalized_specular(ks, lobe, normalization, n_dot_l):
    """Energy-normalized specular Ks * norm(s) * lobe * max(N.L, 0).

    Under a light delivering irradiance pi*C this is exactly what the
    normalized Phong / Blinn-Phong BRDF reflects (docs/physics.md).
    """
    return ks * (normalization * lobe * dr.maximum(n_dot_l, 0.0))
