"""The BRDF-space fit: the best Phong and Blinn-Phong lobe for each GGX roughness (docs/fitting.md).

No image and no noise (like Ngan et al. 2005): for each GGX alpha, the (Ks, s) of the local
model's normalized lobe that comes closest to GGX's specular lobe, against the closed-form
mapping s = 2/alpha^2 - 2 (Walter et al. 2007; DESIGN.md "Physically based materials").

The target is GGX's D * Vis with F = 1 (Ks then plays f0), written here from DESIGN.md's
formula (the spec's glTF BRDF; kept self-contained so this fit does not depend on a GGX
material model elsewhere):

    D   = alpha^2 / (pi ((N.H)^2 (alpha^2 - 1) + 1)^2)
    Vis = 0.5 / (N.L sqrt((N.V)^2 (1 - alpha^2) + alpha^2) + N.V sqrt((N.L)^2 (1 - alpha^2) + alpha^2))

The candidates are the local model's own normalized terms (``localmodel.terms``):
Ks norm(s) lobe(s) N.L with norm (s+2)/2 (Phong, lobe (R.V)^s) or (s+8)/8 (Blinn-Phong,
lobe (N.H)^s), which is pi f N.L for a BRDF f (the local model's light colour carries the
pi). Both sides are compared as pi f N.L.

**Angular weighting.** The squared difference of pi f N.L, integrated over the light
direction L in solid angle (upper hemisphere) and averaged over the view direction V
cosine-weighted over the upper hemisphere (projected solid angle: a surface seen at theta_v
covers pixels in proportion to cos theta_v, so grazing views, where GGX's 1/(N.L N.V)
visibility makes its lobe tall and the classic one has none, weigh what they weigh in an
image). The L integral is a quadrature over the
half vector H (theta_h = (pi/2) u^2, dense near the peak; d omega_L = 4 (V.H) d omega_H),
V a midpoint rule in cos^2(theta_v) (cosine-weighted; the lobe is isotropic, so phi_v = 0). For each s the best Ks is linear least squares; s is searched on a log grid, then
refined by golden section.

The result per (alpha, model): the fitted s and Ks, the closed-form s (Blinn-Phong:
2/alpha^2 - 2; Phong: a quarter of it, since R.V's angle is about twice N.H's), and the
relative residual sqrt(E / int target^2) of the fit and of the mapping (the mapping with
Ks = 1, as the classic mapping uses Ks = f0): what the best lobe misses of GGX.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.localmodel import terms

#: The GGX alphas of the table (alpha = r^2 for a perceptual roughness r).
ALPHAS = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0)
MODELS = ("phong", "blinn-phong")
#: The s search: this log-spaced grid, then golden section in the best cell.
S_RANGE = (1e-2, 1e5)
S_GRID = 64
GOLDEN_STEPS = 40


def ggx_d(n_dot_h, alpha):
    """GGX / Trowbridge-Reitz D (DESIGN.md)."""
    a2 = alpha * alpha
    return a2 / (math.pi * dr.square(dr.square(n_dot_h) * (a2 - 1.0) + 1.0))


def ggx_vis(n_dot_l, n_dot_v, alpha):
    """The height-correlated Smith visibility G / (4 N.L N.V) (DESIGN.md)."""
    a2 = alpha * alpha
    denom = n_dot_l * dr.sqrt(dr.square(n_dot_v) * (1.0 - a2) + a2) + n_dot_v * dr.sqrt(
        dr.square(n_dot_l) * (1.0 - a2) + a2
    )
    return 0.5 / dr.maximum(denom, 1e-12)


def closed_form(alpha: float, model: str) -> float:
    """The classic mapping: s = 2/alpha^2 - 2 (Blinn-Phong); a quarter of it for Phong."""
    s = 2.0 / (alpha * alpha) - 2.0
    return s if model == "blinn-phong" else s / 4.0


@dataclass(frozen=True)
class Quadrature:
    """Directions and weights: (N, L, V) pairs over the weighting above."""

    n: object
    l: object
    v: object
    weight: object

    @classmethod
    def make(cls, views: int = 8, thetas: int = 256, phis: int = 48) -> Quadrature:
        mu_v = np.sqrt((np.arange(views) + 0.5) / views)  # cos theta_v, density 2 mu
        u = (np.arange(thetas) + 0.5) / thetas
        theta_h = 0.5 * math.pi * u * u
        d_theta = math.pi * u / thetas  # d theta_h / d index
        phi_h = (np.arange(phis) + 0.5) / phis * 2.0 * math.pi
        mv, th, ph = np.meshgrid(mu_v, theta_h, phi_h, indexing="ij")
        dth = np.broadcast_to(d_theta[None, :, None], th.shape)
        sv = np.sqrt(1.0 - mv * mv)
        v = np.stack([sv, np.zeros_like(sv), mv], -1)
        h = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
        vh = (v * h).sum(-1)
        l = 2.0 * vh[..., None] * h - v
        keep = (l[..., 2] > 1e-6) & (vh > 0)
        d_omega_h = np.sin(th) * dth * (2.0 * math.pi / phis)
        weight = (4.0 * vh * d_omega_h / views)[keep]  # d omega_L, mean over V
        v, l = v[keep], l[keep]
        n = np.zeros_like(v)
        n[:, 2] = 1.0

        def vec(a):
            return mi.Vector3f(np.ascontiguousarray(a.T.astype(np.float32)))

        return cls(vec(n), vec(l), vec(v), mi.Float(weight.astype(np.float32)))


def _candidate(q: Quadrature, model: str, s):
    """The local model's normalized lobe with Ks = 1: norm(s) lobe(s) N.L (pi f N.L)."""
    n_dot_l = dr.dot(q.n, q.l)
    if model == "phong":
        return terms.phong_normalization(s) * terms.phong_lobe(q.n, q.l, q.v, s) * n_dot_l
    return terms.blinn_phong_normalization(s) * terms.blinn_phong_lobe(q.n, q.l, q.v, s) * n_dot_l


def _target(q: Quadrature, alpha: float):
    """pi f N.L of GGX's specular lobe with F = 1."""
    n_dot_l, n_dot_v = dr.dot(q.n, q.l), dr.dot(q.n, q.v)
    n_dot_h = terms.n_dot_h(q.n, q.l, q.v)
    return math.pi * ggx_d(n_dot_h, alpha) * ggx_vis(n_dot_l, n_dot_v, alpha) * n_dot_l


@dataclass(frozen=True)
class LobeFit:
    alpha: float
    model: str
    s: float  # the fitted shininess
    ks: float  # the fitted Ks (GGX with F = 1)
    residual: float  # sqrt(E / int target^2) at the fit
    s_mapping: float  # the closed form
    residual_mapping: float  # at the closed form with Ks = 1

    @property
    def ratio(self) -> float:
        """fitted s / closed-form s (nan where the closed form is 0)."""
        return self.s / self.s_mapping if self.s_mapping > 0 else math.nan

    def as_dict(self) -> dict:
        return {
            "alpha": self.alpha,
            "model": self.model,
            "s": self.s,
            "ks": self.ks,
            "residual": self.residual,
            "s_mapping": self.s_mapping,
            "residual_mapping": self.residual_mapping,
            "ratio": self.ratio,
        }


class _Sums:
    """<t, t>, and for each s: <t, m>, <m, m> (weighted), m the candidate with Ks = 1."""

    def __init__(self, q: Quadrature, alpha: float, model: str):
        self.q, self.model = q, model
        self.t = _target(q, alpha)
        self.tt = float(dr.sum(q.weight * dr.square(self.t))[0])

    def error(self, s: float, ks: float | None = None) -> tuple[float, float]:
        """(E, Ks): the weighted squared error at s with its best Ks (or the given one)."""
        m = _candidate(self.q, self.model, dr.opaque(mi.Float, s))
        tm = float(dr.sum(self.q.weight * self.t * m)[0])
        mm = float(dr.sum(self.q.weight * dr.square(m))[0])
        if ks is None:
            ks = tm / mm if mm > 0 else 0.0
        return max(self.tt - 2 * ks * tm + ks * ks * mm, 0.0), ks


def fit_lobe(alpha: float, model: str, q: Quadrature | None = None) -> LobeFit:
    """The best (Ks, s) of ``model``'s normalized lobe for GGX ``alpha``."""
    q = q or Quadrature.make()
    sums = _Sums(q, alpha, model)
    grid = np.exp(np.linspace(math.log(S_RANGE[0]), math.log(S_RANGE[1]), S_GRID))
    errors = [sums.error(float(s))[0] for s in grid]
    i = int(np.argmin(errors))
    lo, hi = math.log(grid[max(i - 1, 0)]), math.log(grid[min(i + 1, S_GRID - 1)])
    g = (math.sqrt(5) - 1) / 2
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = sums.error(math.exp(a))[0], sums.error(math.exp(b))[0]
    for _ in range(GOLDEN_STEPS):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = sums.error(math.exp(a))[0]
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = sums.error(math.exp(b))[0]
    s = math.exp(0.5 * (lo + hi))
    e, ks = sums.error(s)
    s_map = closed_form(alpha, model)
    e_map, _ = sums.error(max(s_map, 0.0), ks=1.0)
    scale = math.sqrt(sums.tt) if sums.tt > 0 else 1.0
    return LobeFit(alpha, model, s, ks, math.sqrt(e) / scale, s_map, math.sqrt(e_map) / scale)


def table(alphas=ALPHAS, models=MODELS, q: Quadrature | None = None) -> list[LobeFit]:
    q = q or Quadrature.make()
    return [fit_lobe(a, m, q) for a in alphas for m in models]


def table_lines(fits: list[LobeFit]) -> list[str]:
    lines = [
        f"{'alpha':>6} {'model':<12} {'s fit':>9} {'Ks fit':>7} {'s 2/a^2-2':>10}"
        f" {'fit/map':>8} {'resid fit':>9} {'resid map':>9}"
    ]
    for f in fits:
        ratio = "-" if math.isnan(f.ratio) else f"{f.ratio:.3f}"
        lines.append(
            f"{f.alpha:>6.2f} {f.model:<12} {f.s:>9.3f} {f.ks:>7.3f} {f.s_mapping:>10.3f}"
            f" {ratio:>8} {f.residual:>9.3f} {f.residual_mapping:>9.3f}"
        )
    return lines
