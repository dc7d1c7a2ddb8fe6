"""The glTF 2.0 metallic-roughness BRDF as a Mitsuba 3 Python BSDF plugin (``lc_gltf``).

Exactly the formula of DESIGN.md / docs/physics.md ("Physically based materials"), in the
local shading frame (z = N), V = ``si.wi``, L = ``wo``, H = normalize(V + L), alpha = r^2
clamped to ``scenes.schema.MIN_ALPHA``::

    D   = alpha^2 / (pi ((N.H)^2 (alpha^2 - 1) + 1)^2)
    Vis = 0.5 / (N.L sqrt((N.V)^2 (1 - alpha^2) + alpha^2) + N.V sqrt((N.L)^2 (1 - alpha^2) + alpha^2))
    F(f0) = f0 + (1 - f0) (1 - |V.H|)^5
    f = (1 - metallic) [(1 - F(f0d)) base/pi + F(f0d) D Vis] + metallic F(base) D Vis

zero unless N.L > 0 and N.V > 0 (one-sided, like the Phong plugins). ``eval`` returns
``f * N.L``.

A ``metallic_roughness_texture`` (glTF's metallicRoughnessTexture, linear) makes roughness and
metallic per hit: r = roughness x G and metallic = metallic x B of the texel at ``si.uv``, alpha =
max(r^2, MIN_ALPHA); the GGX distribution of sampling and densities is then built per lane from
that alpha (``_surface``). Without it everything is the material's constants, as before.

Sampling is a mixture of two lobes, the choice made with ``sample1``:

* specular (probability ``p_s``): a microfacet normal m from GGX's distribution of visible
  normals (``mi.MicrofacetDistribution(GGX, alpha, sample_visible=True)``, Heitz 2018), and
  ``wo = reflect(wi, m)``; density ``D_wi(m) / (4 |wo.m|)``, ``D_wi(m) = G1(wi, m) |wi.m| D(m) / N.V``
  (Mitsuba's separable Smith G1: the density need not be the BRDF, only consistent with it);
* diffuse (probability ``1 - p_s``): the cosine-weighted hemisphere.

The weight ``p_s`` is the specular share of the energy estimated at normal-to-view Fresnel:
``w_s = mean(F(f0, N.V))``, ``w_d = (1 - metallic) mean(base) (1 - F(f0d, N.V))``,
``p_s = clip(w_s / (w_s + w_d), 0.1, 0.9)`` where ``w_d > 0``, else 1 (no diffuse lobe). The
clip keeps both densities positive wherever either lobe is (with ior = 1, F(0) = 0 at normal
view, yet the specular lobe is not zero off the mirror direction). ``pdf`` is the whole mixture
density and the sample weight ``eval / pdf``.
"""

from __future__ import annotations

import math

from lightcheck.scenes.schema import MIN_ALPHA, gltf_alpha

from .bsdfs import bitmap_dict, sample_record

GLTF = "lc_gltf"
#: the mixture's specular probability is clipped to [P_MIN, 1 - P_MIN] when both lobes exist
P_MIN = 0.1

#: the visible-normal sample is kept this far inside the unit square (see ``sample``)
U_EDGE = 1e-6

_REGISTERED: dict[str, type] = {}


def _unit_float(name: str, value, low=0.0, high=1.0) -> float:
    x = float(value)
    if not (math.isfinite(x) and low <= x <= high):
        raise ValueError(f"{name} must be finite and in [{low:g}, {high:g}], got {value!r}")
    return x


def bsdf_dict(
    base_color,
    metallic: float = 0.0,
    roughness: float = 0.5,
    ior: float = 1.5,
    texture=None,
    metallic_roughness=None,
) -> dict:
    """The ``mi.load_dict`` dictionary of a ``gltf`` material (call :func:`register` first).

    ``texture``: linear float32 texels (H, W, 3) of a base-colour texture (``scenes.textures``),
    multiplied with ``base_color``: a ``bitmap`` texture of them as given (``raw``: they are
    decoded already), bilinear and repeat, software filtering (``accel`` off: a GPU's texture
    unit filters with 8-bit weights, the local model's ``Texture2f`` does not use it either).

    ``metallic_roughness``: the texels (H, W, 3) of a ``metallic_roughness_texture``
    (``scenes.textures.data``: linear), filtered the same way: per hit, roughness = the factor x
    G and metallic = the factor x B (glTF), alpha = max(roughness^2, MIN_ALPHA).
    """
    rgb = [_unit_float("base_color", c) for c in base_color]
    if len(rgb) != 3:
        raise ValueError(f"base_color must have 3 components, got {len(rgb)}")
    d = {
        "type": GLTF,
        "base_color": {"type": "rgb", "value": rgb},
        "metallic": _unit_float("metallic", metallic),
        "roughness": _unit_float("roughness", roughness),
        "ior": _unit_float("ior", ior, 1.0, 1e30),
    }
    if texture is not None:
        d["base_color_texture"] = bitmap_dict(texture)
    if metallic_roughness is not None:
        d["metallic_roughness_texture"] = bitmap_dict(metallic_roughness)
    return d


def material_dict(material) -> dict:
    """``bsdf_dict`` of a scene's ``GltfMaterial`` (its texture's texels, if it has one)."""
    from lightcheck.scenes import textures

    path, mr = material.base_color_texture, material.metallic_roughness_texture
    return bsdf_dict(
        material.base_color,
        material.metallic,
        material.roughness,
        material.ior,
        None if path is None else textures.linear(path),
        None if mr is None else textures.data(mr),
    )


def register() -> str:
    """Register ``lc_gltf`` for the current Mitsuba variant (idempotent, per variant)."""
    import mitsuba as mi

    variant = mi.variant()
    if variant is None:
        raise RuntimeError("set a Mitsuba variant (mi.set_variant) before reference.microfacet.register()")
    if variant not in _REGISTERED:
        cls = _build_class()
        mi.register_bsdf(GLTF, lambda props: cls(props))
        _REGISTERED[variant] = cls
    return GLTF


def _build_class() -> type:
    import drjit as dr
    import mitsuba as mi

    inv_pi = 1.0 / math.pi
    Flags = mi.BSDFFlags

    def mean3(c):
        return (c[0] + c[1] + c[2]) * (1.0 / 3.0)

    class LcGltfBSDF(mi.BSDF):
        """glTF metallic-roughness: GGX D, height-correlated Smith Vis, Schlick F."""

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.m_base = props.get_unbounded_texture("base_color", 0.5)
            #: a base-colour texture multiplied with base_color, or None (bsdf_dict)
            self.m_texture = (
                props.get_unbounded_texture("base_color_texture") if "base_color_texture" in props else None
            )
            #: roughness (G) and metallic (B) multiplying the factors per hit, or None (bsdf_dict)
            self.m_mr = (
                props.get_unbounded_texture("metallic_roughness_texture")
                if "metallic_roughness_texture" in props
                else None
            )
            metallic = _unit_float("metallic", props.get("metallic", 0.0))
            roughness = _unit_float("roughness", props.get("roughness", 0.5))
            ior = _unit_float("ior", props.get("ior", 1.5), 1.0, 1e30)
            alpha = gltf_alpha(roughness)
            #: the values as given (to_string)
            self.m_given = (metallic, roughness, alpha, ior)
            # kernel parameters, not literals: every material of this model renders with one
            # compiled kernel (as the textures' values, which Mitsuba makes opaque itself)
            self.m_metallic = dr.opaque(mi.Float, metallic)
            self.m_roughness = dr.opaque(mi.Float, roughness)
            self.m_alpha = dr.opaque(mi.Float, alpha)
            self.m_f0d = dr.opaque(mi.Float, ((ior - 1.0) / (ior + 1.0)) ** 2)
            self.m_distr = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, self.m_alpha, True)
            diffuse = Flags.DiffuseReflection | Flags.FrontSide
            glossy = Flags.GlossyReflection | Flags.FrontSide
            self.m_components = [int(diffuse), int(glossy)]
            self.m_flags = int(diffuse | glossy)

        def _base(self, si, active):
            """base_color, times the texture at ``si.uv`` where there is one."""
            base = self.m_base.eval(si, active)
            return base if self.m_texture is None else base * self.m_texture.eval(si, active)

        def _surface(self, si, active):
            """(base, metallic, alpha, GGX distribution) at the hit: the factors' own, or with a
            metallic-roughness texture the factors times its B and G channels at ``si.uv``
            (the distribution then built per lane from the per-lane alpha)."""
            base = self._base(si, active)
            if self.m_mr is None:
                return base, self.m_metallic, self.m_alpha, self.m_distr
            texel = self.m_mr.eval(si, active)
            roughness = self.m_roughness * texel[1]
            alpha = dr.maximum(roughness * roughness, MIN_ALPHA)
            distr = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
            return base, self.m_metallic * texel[2], alpha, distr

        # -- the formula -------------------------------------------------------------------
        def brdf(self, base, wi, wo, en_d=True, en_s=True, metallic=None, alpha=None):
            """f (without the cosine) for view ``wi`` and light ``wo`` in the local frame
            (``metallic``, ``alpha``: per hit, default the material's)."""
            alpha = self.m_alpha if alpha is None else alpha
            a2 = alpha * alpha
            m, f0d = self.m_metallic if metallic is None else metallic, self.m_f0d
            n_v, n_l = wi.z, wo.z
            h = dr.normalize(wi + wo)
            n_h = h.z
            s5 = dr.power(1.0 - dr.minimum(dr.abs(dr.dot(wi, h)), 1.0), 5)
            f_d = f0d + (1.0 - f0d) * s5
            f = dr.zeros(mi.Color3f)
            if en_d:
                f += (1.0 - m) * (1.0 - f_d) * base * inv_pi
            if en_s:
                t = n_h * n_h * (a2 - 1.0) + 1.0
                d = a2 / (dr.pi * t * t)
                vis = 0.5 / (
                    n_l * dr.sqrt(n_v * n_v * (1.0 - a2) + a2) + n_v * dr.sqrt(n_l * n_l * (1.0 - a2) + a2)
                )
                f_base = base + (1.0 - base) * s5
                f += ((1.0 - m) * f_d + m * f_base) * (d * vis)
            return f

        def _p_spec(self, ctx, base, cos_i, metallic):
            en_d = ctx.is_enabled(Flags.DiffuseReflection, 0)
            en_s = ctx.is_enabled(Flags.GlossyReflection, 1)
            if not (en_d and en_s):
                return en_d, en_s, mi.Float(1.0 if en_s else 0.0)
            s5 = dr.power(1.0 - dr.clip(cos_i, 0.0, 1.0), 5)
            m, f0d = metallic, self.m_f0d
            f0 = f0d + (base - f0d) * m
            w_s = mean3(f0 + (1.0 - f0) * s5)
            w_d = (1.0 - m) * mean3(base) * (1.0 - (f0d + (1.0 - f0d) * s5))
            p = dr.clip(w_s / dr.maximum(w_s + w_d, 1e-30), P_MIN, 1.0 - P_MIN)
            return en_d, en_s, dr.select(w_d > 0, p, 1.0)

        def _eval_pdf(self, ctx, si, wo, active):
            base, metallic, alpha, distr = self._surface(si, active)
            wi = si.wi
            en_d, en_s, p_s = self._p_spec(ctx, base, wi.z, metallic)
            valid = active & (wi.z > 0) & (wo.z > 0)
            value = dr.select(valid, self.brdf(base, wi, wo, en_d, en_s, metallic, alpha) * wo.z, 0.0)
            m = dr.normalize(wi + wo)
            o_dot_m = dr.dot(wo, m)
            ok = valid & (o_dot_m > 0)
            pdf_s = dr.select(ok, distr.pdf(wi, m) / (4.0 * dr.select(ok, o_dot_m, 1.0)), 0.0)
            pdf = (1.0 - p_s) * (wo.z * inv_pi) + p_s * pdf_s
            pdf = dr.select(valid, pdf, 0.0) if (en_d or en_s) else dr.zeros(mi.Float)
            return value, pdf

        def eval(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)[0]

        def pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)[1]

        def eval_pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            wi = si.wi
            active = mi.Bool(active) & (wi.z > 0)
            base, metallic, _, distr = self._surface(si, active)
            p_s = self._p_spec(ctx, base, wi.z, metallic)[2]
            pick_spec = sample1 < p_s
            # Mitsuba's visible-normal sampling returns NaN for a sample on the square's edge
            # (u.x = 0, u.y = 0 or 1, seen at normal view): keep it inside (a 1e-6 strip)
            m, _ = distr.sample(wi, dr.clip(sample2, U_EDGE, 1.0 - U_EDGE))
            wo_s = 2.0 * dr.dot(wi, m) * m - wi
            wo_d = mi.warp.square_to_cosine_hemisphere(sample2)
            wo = dr.normalize(dr.select(pick_spec, wo_s, wo_d))
            value, pdf = self._eval_pdf(ctx, si, wo, active)
            ok = active & (wo.z > 0) & (pdf > 0)
            return sample_record(wo, value, pdf, ok, pick_spec)

        def eval_diffuse_reflectance(self, si, active=True):
            base, metallic, _, _ = self._surface(si, active)
            return base * ((1.0 - metallic) * (1.0 - self.m_f0d))

        def traverse(self, callback):
            callback.put("base_color", self.m_base, mi.ParamFlags.Differentiable)

        def parameters_changed(self, keys=()):
            pass

        def to_string(self):
            metallic, roughness, alpha, ior = self.m_given
            return (
                f"LcGltfBSDF[metallic = {metallic:g}, roughness = {roughness:g} "
                f"(alpha = {alpha:g}, at least {MIN_ALPHA:g}), ior = {ior:g}]"
            )

    return LcGltfBSDF
