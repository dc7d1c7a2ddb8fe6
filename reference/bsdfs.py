"""Normalized Phong and Blinn-Phong BRDFs as Mitsuba 3 Python BSDF plugins.

These are the reference's materials (see docs/physics.md):
the physically based, energy-normalized versions of the local model's lobes
(Lafortune & Willems 1994), in the local shading frame (z = shading normal)::

    Phong:       f = kd/pi + ks*(s+2)/(2pi) * max(R.wo, 0)^s,  R = (-wi.x, -wi.y, wi.z)
    Blinn-Phong: f = kd/pi + ks*(s+8)/(8pi) * max(N.H, 0)^s,   H = normalize(wi + wo)

Both are one-sided like Mitsuba's ``diffuse``: zero unless cos_theta_i > 0
and cos_theta_o > 0. ``eval`` returns ``f * cos_theta_o`` (Mitsuba's
convention).

Sampling (needed by ``direct`` with MIS and by ``path``): the specular lobe
is picked with probability ``p_s = mean(ks) / (mean(kd) + mean(ks))``, the
diffuse lobe (cosine-weighted hemisphere) otherwise.

* Phong lobe: ``cos(alpha) = u^(1/(s+1))`` around R, density
  ``(s+1)/(2pi) cos^s(alpha)`` over the sphere of directions around R.
* Blinn-Phong lobe: H sampled the same way around z, ``wo = reflect(wi, H)``,
  ``pdf(wo) = pdf_H / (4 |wo.H|)``.

``pdf`` is the full mixture density ``p_d*cos_pdf + p_s*lobe_pdf`` (zero
below the horizon, where ``sample`` returns a zero weight), and the sample
weight is ``eval / pdf``.

Powers use ``x^s := exp2(s*log2(x))`` for x > 0 and 0 for x <= 0
(``dr.power(0, 0)`` is NaN in Dr.Jit), so shininess 0 is a uniform lobe and
shininess 1e6 is fine; a degenerate half vector (wi = -wo) gives 0, never NaN.

Usage (after ``mi.set_variant(...)``)::

    from lightcheck.reference import bsdfs
    bsdfs.register()                      # idempotent, once per variant
    bsdf = mi.load_dict(bsdfs.bsdf_dict("phong", kd=[0.5, 0.1, 0.1],
                                        ks=[0.4, 0.4, 0.4], shininess=50))

The dictionary the translator must pass to ``mi.load_dict`` is::

    {"type": "lc_phong" | "lc_blinnphong",
     "kd": {"type": "rgb", "value": [r, g, b]},
     "ks": {"type": "rgb", "value": [r, g, b]},
     "shininess": float}

``kd``/``ks`` may also be an ``mi.ScalarColor3f``, a float (grey) or any
Mitsuba texture dict (they are read with ``Properties.get_unbounded_texture``
and evaluated at the hit point). A bare Python list is also accepted by these
plugins, but Mitsuba stores a list as a *vector* property, which Mitsuba's own
plugins reject for colours, so the nested ``rgb`` form is the canonical one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

PHONG = "lc_phong"
BLINN_PHONG = "lc_blinnphong"

#: model name (as in the scene format) -> plugin name
PLUGIN_NAMES = {"phong": PHONG, "blinn-phong": BLINN_PHONG}

#: defaults when a property is omitted (Mitsuba 0.6's ``phong`` defaults)
DEFAULT_KD = 0.5
DEFAULT_KS = 0.2
DEFAULT_SHININESS = 30.0

# variant name -> (phong class, blinn-phong class)
_REGISTERED: dict[str, tuple[type, type]] = {}


def sample_record(wo, value, pdf, ok, pick_spec):
    """A sampled direction ``wo`` as Mitsuba's (BSDFSample3f, weight) of a two-lobe BSDF:
    weight = value / pdf where ``ok`` and finite (else 0, pdf 0), a glossy reflection
    (component 1) where ``pick_spec``, else a diffuse one (component 0). Every BSDF of the
    reference (the Phong lobes here, the glTF BRDF in microfacet.py) returns its samples so."""
    import drjit as dr
    import mitsuba as mi

    flags = mi.BSDFFlags
    weight = value / dr.select(ok, pdf, 1.0)
    ok &= dr.all(dr.isfinite(weight))
    bs = mi.BSDFSample3f()
    bs.wo = wo
    bs.pdf = dr.select(ok, pdf, 0.0)
    bs.eta = mi.Float(1.0)
    bs.sampled_type = dr.select(
        pick_spec, mi.UInt32(int(flags.GlossyReflection)), mi.UInt32(int(flags.DiffuseReflection))
    )
    bs.sampled_component = dr.select(pick_spec, mi.UInt32(1), mi.UInt32(0))
    return bs, dr.select(ok, weight, 0.0)


def _plugin_name(model: str) -> str:
    try:
        return PLUGIN_NAMES[model]
    except KeyError:
        raise ValueError(f"unknown lighting model {model!r}; expected 'phong' or 'blinn-phong'") from None


def _rgb(name: str, value) -> list[float]:
    if isinstance(value, (int, float)):
        rgb = [float(value)] * 3
    else:
        try:
            rgb = [float(v) for v in value]
        except TypeError:
            raise ValueError(f"{name} must be a float or 3 floats, got {value!r}") from None
    if len(rgb) != 3:
        raise ValueError(f"{name} must have 3 components, got {len(rgb)}")
    if not all(math.isfinite(v) and v >= 0 for v in rgb):
        raise ValueError(f"{name} components must be finite and >= 0, got {rgb}")
    return rgb


def _shininess(value) -> float:
    s = float(value)
    if not (math.isfinite(s) and s >= 0):
        raise ValueError(f"shininess must be finite and >= 0, got {value!r}")
    return s


def bsdf_dict(
    model: str, kd: float | Sequence[float], ks: float | Sequence[float], shininess: float, texture=None
) -> dict:
    """The ``mi.load_dict`` dictionary for a material of the given model.

    ``model`` is "phong" or "blinn-phong"; ``kd``/``ks`` are RGB triples (or a
    float for grey); ``shininess`` >= 0. Call :func:`register` (with a variant
    set) before loading it.

    ``texture``: linear float32 texels (H, W, 3) of a base-colour texture (``scenes.textures``)
    multiplying kd: ``kd`` is then a :func:`bitmap_dict` of kd x texels (bilinear filtering is
    linear, so that is kd times the filtered texel).
    """
    rgb = _rgb("kd", kd)
    kd_dict: dict = {"type": "rgb", "value": rgb}
    if texture is not None:
        kd_dict = bitmap_dict(np.asarray(texture, np.float32) * np.asarray(rgb, np.float32))
    return {
        "type": _plugin_name(model),
        "kd": kd_dict,
        "ks": {"type": "rgb", "value": _rgb("ks", ks)},
        "shininess": _shininess(shininess),
    }


def bitmap_dict(texels) -> dict:
    """A ``bitmap`` texture of linear float32 texels (H, W, 3) as given (``raw``: decoded
    already), filtered as ``scenes.textures`` says (bilinear, repeat) in software (``accel``
    off: a GPU's texture unit filters with 8-bit weights; the local model's ``Texture2f`` does
    not use it either)."""
    import mitsuba as mi

    from lightcheck.scenes import textures

    return {
        "type": "bitmap",
        "bitmap": mi.Bitmap(np.array(texels, np.float32)),
        "raw": True,
        "filter_type": textures.FILTER,
        "wrap_mode": textures.WRAP,
        "accel": False,
    }


def material_dict(material) -> dict:
    """``bsdf_dict`` of a scene's Phong / Blinn-Phong ``Material`` (its texture's texels, if it
    has one)."""
    from lightcheck.scenes import textures

    path = material.base_color_texture
    return bsdf_dict(
        material.model,
        material.kd,
        material.ks,
        material.shininess,
        None if path is None else textures.linear(path),
    )


def register() -> tuple[str, str]:
    """Register ``lc_phong`` and ``lc_blinnphong`` for the current Mitsuba variant.

    Safe to call many times; registration is per variant (Mitsuba keeps one
    plugin table per variant and ``mi.BSDF`` is a different class in each), so
    call it again after switching variants. Returns the two plugin names.
    """
    import mitsuba as mi

    variant = mi.variant()
    if variant is None:
        raise RuntimeError("set a Mitsuba variant (mi.set_variant) before reference.bsdfs.register()")
    if variant not in _REGISTERED:
        phong_cls, blinn_cls = _build_classes()
        mi.register_bsdf(PHONG, lambda props: phong_cls(props))
        mi.register_bsdf(BLINN_PHONG, lambda props: blinn_cls(props))
        _REGISTERED[variant] = (phong_cls, blinn_cls)
    return PHONG, BLINN_PHONG


def _build_classes() -> tuple[type, type]:
    """Define the plugin classes against the current variant's ``mi.BSDF``."""
    import drjit as dr
    import mitsuba as mi

    inv_pi = 1.0 / math.pi
    inv_two_pi = 0.5 / math.pi
    Flags = mi.BSDFFlags

    def spow(x, e):
        """x^e for x > 0 (x capped at 1), 0 for x <= 0; never NaN for e >= 0."""
        xc = dr.clip(x, 1e-30, 1.0)
        return dr.select(x > 0, dr.exp2(e * dr.log2(xc)), 0.0)

    def mean3(c):
        return dr.maximum((c[0] + c[1] + c[2]) * (1.0 / 3.0), 0.0)

    def load_texture(props, name, default):
        if name not in props:
            return props.get_unbounded_texture(name, default)
        try:
            return props.get_unbounded_texture(name)
        except RuntimeError:
            # A bare Python list arrives as a "vector" property.
            value = props.get(name)
            return mi.load_dict({"type": "rgb", "value": _rgb(name, value)})

    class _LcBSDF(mi.BSDF):
        """Shared part: kd/ks textures, shininess, flags, mixture sampling."""

        MODEL = ""
        PLUGIN = ""

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.m_kd = load_texture(props, "kd", DEFAULT_KD)
            self.m_ks = load_texture(props, "ks", DEFAULT_KS)
            # a kernel parameter, not a literal: every shininess renders with one compiled
            # kernel (as the textures' values, which Mitsuba makes opaque itself)
            self.m_shininess_value = _shininess(props.get("shininess", DEFAULT_SHININESS))
            self.m_shininess = dr.opaque(mi.Float, self.m_shininess_value)
            diffuse = Flags.DiffuseReflection | Flags.FrontSide
            glossy = Flags.GlossyReflection | Flags.FrontSide
            self.m_components = [int(diffuse), int(glossy)]
            self.m_flags = int(diffuse | glossy)

        # -- lobe-specific parts (overridden) ---------------------------------
        def _lobe(self, wi, wo):
            """(normalized lobe value without ks, lobe pdf over solid angle)."""
            raise NotImplementedError

        def _sample_lobe(self, wi, u):
            raise NotImplementedError

        # -- shared machinery --------------------------------------------------
        def _terms(self, ctx, si, active):
            en_d = ctx.is_enabled(Flags.DiffuseReflection, 0)
            en_s = ctx.is_enabled(Flags.GlossyReflection, 1)
            kd = self.m_kd.eval(si, active)
            ks = self.m_ks.eval(si, active)
            if en_d and en_s:
                md, ms = mean3(kd), mean3(ks)
                tot = md + ms
                p_s = dr.select(tot > 0, ms / dr.maximum(tot, 1e-30), 0.0)
                # not 1 - p_s: with kd << ks that rounds to 0, and the pdf would vanish where eval > 0
                p_d = dr.select(tot > 0, md / dr.maximum(tot, 1e-30), 1.0)
            else:
                p_s = mi.Float(1.0 if en_s else 0.0)
                p_d = 1.0 - p_s
            return en_d, en_s, kd, ks, p_s, p_d

        def _eval_pdf(self, ctx, si, wo, active):
            en_d, en_s, kd, ks, p_s, p_d = self._terms(ctx, si, active)
            wi = si.wi
            cos_o = mi.Frame3f.cos_theta(wo)
            valid = active & (mi.Frame3f.cos_theta(wi) > 0) & (cos_o > 0)
            lobe_f, lobe_pdf = self._lobe(wi, wo)
            f = dr.zeros(mi.Color3f)
            if en_d:
                f += kd * inv_pi
            if en_s:
                f += ks * lobe_f
            value = dr.select(valid, f * cos_o, 0.0)
            pdf = p_d * (cos_o * inv_pi) + p_s * lobe_pdf
            pdf = dr.select(valid, pdf, 0.0) if (en_d or en_s) else dr.zeros(mi.Float)
            return value, pdf, p_s

        def eval(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)[0]

        def pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)[1]

        def eval_pdf(self, ctx, si, wo, active=True):
            value, pdf, _ = self._eval_pdf(ctx, si, wo, active)
            return value, pdf

        def sample(self, ctx, si, sample1, sample2, active=True):
            wi = si.wi
            active = mi.Bool(active) & (mi.Frame3f.cos_theta(wi) > 0)
            p_s = self._terms(ctx, si, active)[4]
            pick_spec = sample1 < p_s
            wo_d = mi.warp.square_to_cosine_hemisphere(sample2)
            wo_s = self._sample_lobe(wi, sample2)
            wo = dr.select(pick_spec, wo_s, wo_d)

            value, pdf, _ = self._eval_pdf(ctx, si, wo, active)
            ok = active & (mi.Frame3f.cos_theta(wo) > 0) & (pdf > 0)
            return sample_record(wo, value, pdf, ok, pick_spec)

        def eval_diffuse_reflectance(self, si, active=True):
            return self.m_kd.eval(si, active)

        def traverse(self, callback):
            callback.put("kd", self.m_kd, mi.ParamFlags.Differentiable)
            callback.put("ks", self.m_ks, mi.ParamFlags.Differentiable)

        def parameters_changed(self, keys=()):
            pass

        def to_string(self):
            def ind(obj):
                return str(obj).replace("\n", "\n  ")

            return (
                f"{type(self).__name__}[\n"
                f"  model = {self.MODEL!r},\n"
                f"  kd = {ind(self.m_kd)},\n"
                f"  ks = {ind(self.m_ks)},\n"
                f"  shininess = {self.m_shininess_value:g}\n]"
            )

    class LcPhongBSDF(_LcBSDF):
        """Normalized Phong: ks*(s+2)/(2pi)*max(R.wo,0)^s, sampled around R."""

        MODEL = "phong"
        PLUGIN = PHONG

        def _lobe(self, wi, wo):
            s = self.m_shininess
            r = mi.Vector3f(-wi.x, -wi.y, wi.z)
            c = spow(dr.dot(r, wo), s)
            return (s + 2.0) * inv_two_pi * c, (s + 1.0) * inv_two_pi * c

        def _sample_lobe(self, wi, u):
            s = self.m_shininess
            cos_a = spow(u.x, 1.0 / (s + 1.0))
            sin_a = dr.safe_sqrt((1.0 - cos_a) * (1.0 + cos_a))
            sin_p, cos_p = dr.sincos(2.0 * dr.pi * u.y)
            local = mi.Vector3f(sin_a * cos_p, sin_a * sin_p, cos_a)
            r = mi.Vector3f(-wi.x, -wi.y, wi.z)
            return dr.normalize(mi.Frame3f(r).to_world(local))

    class LcBlinnPhongBSDF(_LcBSDF):
        """Normalized Blinn-Phong: ks*(s+8)/(8pi)*max(N.H,0)^s, H sampled around N."""

        MODEL = "blinn-phong"
        PLUGIN = BLINN_PHONG

        def _lobe(self, wi, wo):
            s = self.m_shininess
            h = wi + wo
            len2 = dr.squared_norm(h)
            ok = len2 > 1e-14
            hn = h * dr.rsqrt(dr.select(ok, len2, 1.0))
            c = dr.select(ok, spow(hn.z, s), 0.0)
            o_dot_h = dr.dot(wo, hn)
            ok &= o_dot_h > 0
            pdf_h = (s + 1.0) * inv_two_pi * c
            pdf = dr.select(ok, pdf_h / (4.0 * dr.select(ok, o_dot_h, 1.0)), 0.0)
            return (s + 8.0) * (0.125 * inv_pi) * c, pdf

        def _sample_lobe(self, wi, u):
            s = self.m_shininess
            cos_a = spow(u.x, 1.0 / (s + 1.0))
            sin_a = dr.safe_sqrt((1.0 - cos_a) * (1.0 + cos_a))
            sin_p, cos_p = dr.sincos(2.0 * dr.pi * u.y)
            h = mi.Vector3f(sin_a * cos_p, sin_a * sin_p, cos_a)
            return dr.normalize(2.0 * dr.dot(wi, h) * h - wi)

    return LcPhongBSDF, LcBlinnPhongBSDF
