"""The glTF metallic-roughness BRDF in NumPy float64, written from DESIGN.md's formula alone:
an independent check of ``reference.microfacet`` and the local model's ``physical`` term."""

from __future__ import annotations

import numpy as np

from lightcheck.scenes.schema import gltf_alpha


def brdf(base, metallic, roughness, ior, n, v, l):
    """f (no cosine), shape (3, ...) for unit vectors ``n``, ``v``, ``l`` of shape (3, ...)."""
    base = np.asarray(base, np.float64).reshape(3, *([1] * (np.ndim(v) - 1)))
    n, v, l = (np.asarray(x, np.float64) for x in (n, v, l))
    if n.ndim < v.ndim:
        n = n.reshape(3, *([1] * (v.ndim - 1)))
    a2 = gltf_alpha(roughness) ** 2
    f0d = ((ior - 1) / (ior + 1)) ** 2
    n_v, n_l = np.sum(n * v, 0), np.sum(n * l, 0)
    h = v + l
    h = h / np.maximum(np.linalg.norm(h, axis=0), 1e-300)
    n_h, v_h = np.sum(n * h, 0), np.abs(np.sum(v * h, 0))
    d = a2 / (np.pi * (n_h**2 * (a2 - 1) + 1) ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        vis = 0.5 / (n_l * np.sqrt(n_v**2 * (1 - a2) + a2) + n_v * np.sqrt(n_l**2 * (1 - a2) + a2))
    s5 = (1 - v_h) ** 5
    f_d = f0d + (1 - f0d) * s5
    f_base = base + (1 - base) * s5
    dielectric = (1 - f_d) * base / np.pi + f_d * d * vis
    metal = f_base * d * vis
    f = (1 - metallic) * dielectric + metallic * metal
    return np.where((n_l > 0) & (n_v > 0), f, 0.0)


def albedo(base, metallic, roughness, ior, mu, n_theta=1000, n_phi=800):
    """Directional albedo (white furnace) at view cosine ``mu``: midpoint rule over the hemisphere
    in (cos theta, phi), (3,) array."""
    c = (np.arange(n_theta) + 0.5) / n_theta
    phi = (np.arange(n_phi) + 0.5) * (2 * np.pi / n_phi)
    C, P = np.meshgrid(c, phi, indexing="ij")
    S = np.sqrt(1 - C * C)
    l = np.stack([S * np.cos(P), S * np.sin(P), C])
    v = np.array([np.sqrt(1 - mu * mu), 0.0, mu]).reshape(3, 1, 1) * np.ones_like(l)
    f = brdf(base, metallic, roughness, ior, np.array([0.0, 0.0, 1.0]), v, l)
    return (f * C).sum(axis=(1, 2)) * (2 * np.pi / (n_theta * n_phi))
