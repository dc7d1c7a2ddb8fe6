"""Tests of the reference's normalized Phong / Blinn-Phong BSDF plugins.

Covers: the load_dict API, eval against hand-computed closed forms,
reciprocity, one-sidedness, hard cases (grazing wi, shininess 0 .. 1e6),
pdf > 0 wherever eval > 0, sample() weights == eval/pdf, Monte-Carlo vs
quadrature, Mitsuba's chi-square test of sample() against pdf(), the white
furnace, and a render through Mitsuba's own integrators.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

# tests/conftest.py selects the variant (llvm_ad_rgb unless LIGHTCHECK_TEST_VARIANT says otherwise)
if mi.variant() is None:
    mi.set_variant("llvm_ad_rgb")
if mi.variant().startswith("scalar"):
    pytest.skip(
        "these tests evaluate the BSDFs on wide Dr.Jit arrays: they need a JIT variant",
        allow_module_level=True,
    )

from mitsuba.chi2 import BSDFAdapter, ChiSquareTest, SphericalDomain  # noqa: E402

from lightcheck.reference import bsdfs  # noqa: E402

bsdfs.register()

MODELS = ("phong", "blinn-phong")
HARD_SHININESS = (0.0, 1e-6, 1.0, 1e4, 1e6)
HARD_COS_I = (1.0, 1e-7, 0.0, -1e-7)


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------


def load(model, kd, ks, s):
    return mi.load_dict(bsdfs.bsdf_dict(model, kd, ks, s))


def wi_at(deg):
    t = math.radians(deg)
    return [math.sin(t), 0.0, math.cos(t)]


def wi_cos(cos_i):
    """Unit direction in the xz plane with the given cos(theta)."""
    return [math.sqrt(max(0.0, 1.0 - cos_i * cos_i)), 0.0, cos_i]


def vec(a):
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1:
        return mi.Vector3f(*map(float, a))
    return mi.Vector3f(mi.Float(a[0]), mi.Float(a[1]), mi.Float(a[2]))


def make_si(wi, n):
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = vec(wi)
    return si


def uniforms(n, dims, seed=0):
    rng = mi.PCG32(size=n, initstate=seed * 7919 + 17)
    return [rng.next_float32() for _ in range(dims)]


def sample(bsdf, wi, n, seed=0, ctx=None):
    u1, u2, u3 = uniforms(n, 3, seed)
    ctx = ctx or mi.BSDFContext()
    bs, w = bsdf.sample(ctx, make_si(wi, n), u1, mi.Point2f(u2, u3))
    return bs, w.numpy()


def eval_pdf(bsdf, wi, wo, ctx=None):
    wo = np.asarray(wo, dtype=np.float64)
    n = wo.shape[1] if wo.ndim == 2 else 1
    ctx = ctx or mi.BSDFContext()
    v, p = bsdf.eval_pdf(ctx, make_si(wi, n), vec(wo))
    return v.numpy(), p.numpy()


def random_dirs(n, rng, upper=True):
    v = rng.normal(size=(3, n))
    v /= np.linalg.norm(v, axis=0)
    if upper:
        v[2] = np.abs(v[2])
    return v


def hemisphere_grid(n_phi, n_cos):
    """Midpoint grid over the upper hemisphere in (phi, cos theta); equal solid angle cells."""
    phi = (np.arange(n_phi) + 0.5) * (2 * np.pi / n_phi)
    c = (np.arange(n_cos) + 0.5) / n_cos
    P, C = np.meshgrid(phi, c, indexing="ij")
    S = np.sqrt(1 - C * C)
    d = np.stack([S * np.cos(P), S * np.sin(P), C]).reshape(3, -1)
    return d, 2 * np.pi / (n_phi * n_cos)


def spow(x, s):
    x = np.asarray(x, dtype=np.float64)
    return np.where(x > 0, np.clip(x, 1e-300, 1.0) ** s, 0.0)


def brdf_ref(model, kd, ks, s, wi, wo):
    """Closed-form BRDF (without cos) in float64, independent of the plugin."""
    kd, ks = np.asarray(kd, float)[:, None], np.asarray(ks, float)[:, None]
    wi, wo = np.asarray(wi, float), np.asarray(wo, float)
    if wi.ndim == 1:
        wi = np.broadcast_to(wi[:, None], wo.shape)
    if model == "phong":
        r = np.stack([-wi[0], -wi[1], wi[2]])
        spec = (s + 2) / (2 * np.pi) * spow(np.sum(r * wo, 0), s)
    else:
        h = wi + wo
        h = h / np.linalg.norm(h, axis=0)
        spec = (s + 8) / (8 * np.pi) * spow(h[2], s)
    f = kd / np.pi + ks * spec
    return np.where((wi[2] > 0) & (wo[2] > 0), f, 0.0)


def blinn_albedo_normal(s):
    """Albedo of the (s+8)/(8pi) Blinn-Phong lobe at normal incidence (closed form).

    With wi = z, N.H = cos(theta_o/2). Substituting u = cos^2(theta_o/2)
    (cos theta_o = 2u - 1, u from 1/2 to 1) and a = s/2:
    A(s) = (s+8)/(8pi) * 2pi * int u^a (2u-1) 2 du
         = (s+8)/2 * [2 (1 - 2^-(a+2))/(a+2) - (1 - 2^-(a+1))/(a+1)].
    """
    a = s / 2.0
    term2 = 2.0 * (1.0 - 2.0 ** -(a + 2.0)) / (a + 2.0)
    term1 = (1.0 - 2.0 ** -(a + 1.0)) / (a + 1.0)
    return (s + 8.0) / 2.0 * (term2 - term1)


BLINN_ALBEDO_MAX = 1.0753  # max_s blinn_albedo_normal(s) = 1.07520 at s = 8.76


# --------------------------------------------------------------------------
# API
# --------------------------------------------------------------------------


def test_register_idempotent_and_dict_form():
    assert bsdfs.register() == ("lc_phong", "lc_blinnphong")
    assert bsdfs.register() == ("lc_phong", "lc_blinnphong")
    d = bsdfs.bsdf_dict("blinn-phong", [0.5, 0.25, 0.125], 0.5, 40)
    assert d == {
        "type": "lc_blinnphong",
        "kd": {"type": "rgb", "value": [0.5, 0.25, 0.125]},
        "ks": {"type": "rgb", "value": [0.5, 0.5, 0.5]},
        "shininess": 40.0,
    }
    assert bsdfs.bsdf_dict("phong", 0.1, 0.2, 3)["type"] == "lc_phong"
    with pytest.raises(ValueError):
        bsdfs.bsdf_dict("lambert", 0.1, 0.2, 3)
    with pytest.raises(ValueError):
        bsdfs.bsdf_dict("phong", 0.1, 0.2, -1.0)
    with pytest.raises(ValueError):
        bsdfs.bsdf_dict("phong", [0.1, 0.2], 0.2, 1.0)


@pytest.mark.parametrize(
    "kd",
    [
        {"type": "rgb", "value": [0.5, 0.25, 0.125]},
        mi.ScalarColor3f(0.5, 0.25, 0.125),
        [0.5, 0.25, 0.125],
    ],
)
def test_load_dict_colour_forms(kd):
    b = mi.load_dict({"type": "lc_phong", "kd": kd, "ks": 0.0, "shininess": 10.0})
    v, _ = eval_pdf(b, [0, 0, 1], [0, 0, 1])
    np.testing.assert_allclose(v[:, 0], np.array([0.5, 0.25, 0.125]) / np.pi, rtol=1e-6)
    text = str(b)
    assert "LcPhongBSDF" in text and "shininess = 10" in text
    assert b.component_count() == 2
    flags = b.flags()
    for f in (mi.BSDFFlags.DiffuseReflection, mi.BSDFFlags.GlossyReflection, mi.BSDFFlags.FrontSide):
        assert mi.has_flag(flags, f)
    assert not mi.has_flag(flags, mi.BSDFFlags.BackSide)


def test_spatially_varying_texture_is_evaluated():
    b = mi.load_dict(
        {
            "type": "lc_blinnphong",
            "kd": {"type": "checkerboard"},
            "ks": {"type": "rgb", "value": [0.1, 0.1, 0.1]},
            "shininess": 5.0,
        }
    )
    si = make_si([0, 0, 1], 2)
    si.uv = mi.Point2f([0.25, 0.75], [0.25, 0.25])
    v = b.eval(mi.BSDFContext(), si, mi.Vector3f(0, 0, 1)).numpy()
    assert np.all(np.isfinite(v)) and abs(v[0, 0] - v[0, 1]) > 0.01


def test_traverse_exposes_kd_ks():
    b = load("phong", [0.5, 0.2, 0.1], 0.3, 5.0)
    params = mi.traverse(b)
    assert "kd.value" in params and "ks.value" in params
    params["kd.value"] = mi.Color3f(0.1, 0.1, 0.1)
    params.update()
    v, _ = eval_pdf(b, [0, 0, 1], [1, 0, 1e-3])  # far from the lobe: diffuse only
    np.testing.assert_allclose(v[:, 0], 0.1 / np.pi * 1e-3, rtol=1e-4)


# --------------------------------------------------------------------------
# eval: closed form, reciprocity, one-sidedness
# --------------------------------------------------------------------------


def test_eval_phong_hand_computed():
    kd, ks, s = [0.5, 0.25, 0.1], [0.4, 0.3, 0.2], 10.0
    b = load("phong", kd, ks, s)
    wi = wi_at(30)
    # wo 10 degrees past the mirror direction (at -40 deg): R.wo = cos(10 deg)
    wo = [-math.sin(math.radians(40)), 0.0, math.cos(math.radians(40))]
    spec = 12.0 / (2 * math.pi) * math.cos(math.radians(10)) ** 10
    expect = [(k / math.pi + q * spec) * math.cos(math.radians(40)) for k, q in zip(kd, ks)]
    v, p = eval_pdf(b, wi, wo)
    np.testing.assert_allclose(v[:, 0], expect, rtol=2e-6)
    # exactly the mirror direction: max of the lobe, (s+2)/(2 pi)
    wo_r = [-0.5, 0.0, math.cos(math.radians(30))]
    v, _ = eval_pdf(b, wi, wo_r)
    expect = [(k / math.pi + q * 12 / (2 * math.pi)) * math.cos(math.radians(30)) for k, q in zip(kd, ks)]
    np.testing.assert_allclose(v[:, 0], expect, rtol=2e-6)
    # lobe beyond 90 degrees from R: diffuse only
    v, _ = eval_pdf(b, [0, 0, 1], [1, 0, 0.0001])
    np.testing.assert_allclose(v[:, 0], np.array(kd) / math.pi * 0.0001, rtol=1e-4)


def test_eval_blinn_hand_computed():
    kd, ks, s = [0.5, 0.25, 0.1], [0.4, 0.3, 0.2], 20.0
    b = load("blinn-phong", kd, ks, s)
    wi = wi_at(30)
    wo = [-math.sin(math.radians(50)), 0.0, math.cos(math.radians(50))]
    # the half vector bisects +30 and -50 degrees: it sits at -10 degrees, N.H = cos(10)
    spec = 28.0 / (8 * math.pi) * math.cos(math.radians(10)) ** 20
    expect = [(k / math.pi + q * spec) * math.cos(math.radians(50)) for k, q in zip(kd, ks)]
    v, _ = eval_pdf(b, wi, wo)
    np.testing.assert_allclose(v[:, 0], expect, rtol=2e-6)
    # normal incidence, normal exitance: N.H = 1
    v, _ = eval_pdf(b, [0, 0, 1], [0, 0, 1])
    np.testing.assert_allclose(
        v[:, 0], [k / math.pi + q * 28 / (8 * math.pi) for k, q in zip(kd, ks)], rtol=2e-6
    )


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("s", [0.0, 1.0, 7.5, 100.0])
def test_eval_matches_closed_form_random(model, s):
    rng = np.random.default_rng(1)
    kd, ks = [0.3, 0.5, 0.2], [0.6, 0.4, 0.7]
    b = load(model, kd, ks, s)
    wo = random_dirs(4096, rng)
    for wi in (wi_at(0), wi_at(37), wi_at(85), random_dirs(1, rng)[:, 0]):
        v, _ = eval_pdf(b, wi, wo)
        ref = brdf_ref(model, kd, ks, s, wi, wo) * wo[2]
        np.testing.assert_allclose(v, ref, rtol=5e-4, atol=1e-6)


@pytest.mark.parametrize("model", MODELS)
def test_reciprocity(model):
    rng = np.random.default_rng(2)
    b = load(model, [0.2, 0.3, 0.4], [0.7, 0.6, 0.5], 30.0)
    n = 2048
    a, c = random_dirs(n, rng), random_dirs(n, rng)
    ctx = mi.BSDFContext()
    f_ac = b.eval(ctx, make_si(a, n), vec(c)).numpy() / c[2]
    f_ca = b.eval(ctx, make_si(c, n), vec(a)).numpy() / a[2]
    np.testing.assert_allclose(f_ac, f_ca, rtol=2e-4, atol=1e-6)


@pytest.mark.parametrize("model", MODELS)
def test_one_sided(model):
    rng = np.random.default_rng(3)
    b = load(model, 0.5, 0.5, 10.0)
    up, down = random_dirs(1024, rng), random_dirs(1024, rng)
    down[2] = -down[2]
    # wo below the horizon
    v, p = eval_pdf(b, wi_at(20), down)
    assert np.all(v == 0) and np.all(p == 0)
    # wi below the horizon: eval, pdf and sample are all zero
    wi_below = [0.3, 0.0, -math.sqrt(1 - 0.09)]
    v, p = eval_pdf(b, wi_below, up)
    assert np.all(v == 0) and np.all(p == 0)
    bs, w = sample(b, wi_below, 4096)
    assert np.all(w == 0) and np.all(bs.pdf.numpy() == 0)
    # samples never go below the horizon with a nonzero weight
    bs, w = sample(b, wi_at(80), 1 << 16)
    below = bs.wo.numpy()[2] <= 0
    assert below.any()  # the lobe around R crosses the horizon at 80 degrees
    assert np.all(w[:, below] == 0) and np.all(bs.pdf.numpy()[below] == 0)


def test_component_selection_via_context():
    b = load("phong", 0.4, 0.6, 20.0)
    wi = wi_at(30)
    wo = random_dirs(512, np.random.default_rng(4))
    full, _ = eval_pdf(b, wi, wo)
    ctx_d = mi.BSDFContext(mi.TransportMode.Radiance, int(mi.BSDFFlags.DiffuseReflection), 0)
    ctx_s = mi.BSDFContext(mi.TransportMode.Radiance, int(mi.BSDFFlags.GlossyReflection), 1)
    vd, pd = eval_pdf(b, wi, wo, ctx_d)
    vs, ps = eval_pdf(b, wi, wo, ctx_s)
    np.testing.assert_allclose(vd + vs, full, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(vd, 0.4 / np.pi * np.broadcast_to(wo[2], vd.shape), rtol=1e-5)
    np.testing.assert_allclose(pd, wo[2] / np.pi, rtol=1e-5)
    bs, w = sample(b, wi, 4096, ctx=ctx_s)
    assert np.all(bs.sampled_component.numpy() == 1)
    assert np.all(bs.sampled_type.numpy() == int(mi.BSDFFlags.GlossyReflection))


# --------------------------------------------------------------------------
# robustness: no NaN / Inf, pdf > 0 where eval > 0
# --------------------------------------------------------------------------


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("s", HARD_SHININESS)
def test_hard_cases_finite(model, s):
    rng = np.random.default_rng(5)
    kd, ks = 0.5, 0.5
    b = load(model, kd, ks, s)
    n = 1 << 14
    special = np.array(
        [
            [0, 0, 1],
            [1, 0, 0],
            [-1, 0, 0],
            [0, 1, 0],
            [-1, 0, 1e-7],
            [1, 0, 1e-7],
            [-1, 0, -1e-7],
            [0, 0, -1],
        ],
        dtype=float,
    ).T
    special /= np.linalg.norm(special, axis=0)
    wo = np.concatenate([random_dirs(n, rng, upper=False), special], axis=1)
    weight_bound = (kd + ks) * (2.0 if model == "phong" else 8.0) * 1.001
    for cos_i in HARD_COS_I:
        wi = wi_cos(cos_i)
        wos = np.concatenate([wo, np.array([[-wi[0], -wi[1], wi[2]], [-wi[0], -wi[1], -wi[2]]]).T], axis=1)
        v, p = eval_pdf(b, wi, wos)
        assert np.all(np.isfinite(v)) and np.all(np.isfinite(p))
        assert np.all(v >= 0) and np.all(p >= 0)
        bs, w = sample(b, wi, n)
        assert np.all(np.isfinite(w)) and np.all(w >= 0)
        assert np.all(w <= weight_bound), w.max()
        assert np.all(np.isfinite(bs.pdf.numpy())) and np.all(np.isfinite(bs.wo.numpy()))
        if cos_i <= 0:
            assert np.all(w == 0) and np.all(v == 0)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kd,ks", [(0.5, 0.5), (0.05, 0.95), (0.0, 1.0)])
@pytest.mark.parametrize("s", [0.0, 1.0, 20.0, 1000.0, 1e6])
def test_pdf_positive_where_eval_positive(model, kd, ks, s):
    rng = np.random.default_rng(6)
    b = load(model, kd, ks, s)
    wo = random_dirs(1 << 15, rng)
    for wi in (wi_at(0), wi_at(45), wi_at(89.9), wi_cos(1e-7)):
        # include the lobe's peak directions, where a huge exponent leaves eval > 0
        peak = np.array([[-wi[0], -wi[1], wi[2]], [0.0, 0.0, 1.0]]).T
        wos = np.concatenate([wo, peak], axis=1)
        v, p = eval_pdf(b, wi, wos)
        nonzero = np.any(v > 0, axis=0)
        assert np.all(p[nonzero] > 0)


# --------------------------------------------------------------------------
# estimator consistency
# --------------------------------------------------------------------------


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("s", [0.0, 1.0, 50.0, 1e4])
def test_weight_is_eval_over_pdf(model, s):
    b = load(model, [0.3, 0.2, 0.1], [0.5, 0.6, 0.7], s)
    for deg in (0, 45, 80):
        bs, w = sample(b, wi_at(deg), 1 << 15, seed=deg)
        wo = bs.wo.numpy()
        v, p = eval_pdf(b, wi_at(deg), wo)
        np.testing.assert_allclose(bs.pdf.numpy(), p, rtol=1e-6)
        ok = p > 0
        assert ok.mean() > 0.3  # Blinn-Phong at s = 0, 80 deg: about half go below the horizon
        np.testing.assert_allclose(w[:, ok], v[:, ok] / p[ok], rtol=1e-5)
        assert np.all(w[:, ~ok] == 0)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("s,deg", [(1.0, 30), (20.0, 70), (200.0, 45)])
def test_mc_matches_quadrature(model, s, deg):
    kd, ks = [0.3, 0.2, 0.1], [0.5, 0.6, 0.7]
    b = load(model, kd, ks, s)
    wi = wi_at(deg)

    def g(d):
        return 1.0 + d[0] + 2.0 * d[1] ** 2

    d, dw = hemisphere_grid(2048, 1024)
    v, _ = eval_pdf(b, wi, d)
    quad = (v * g(d)).sum(axis=1) * dw
    n = 1 << 21
    bs, w = sample(b, wi, n, seed=11)
    wg = w * g(bs.wo.numpy())
    mc, err = wg.mean(axis=1), wg.std(axis=1) / math.sqrt(n)
    assert np.all(np.abs(mc - quad) < 5 * err + 2e-3 * quad), (mc, quad, err)


# --------------------------------------------------------------------------
# chi-square test (mitsuba.chi2) of sample() against pdf()
# --------------------------------------------------------------------------


class CapDomain:
    """Spherical cap of half-angle acos(cos_min) around ``axis``, parameterized by
    (phi, cos alpha) about the axis: area preserving like SphericalDomain, but
    it can resolve a lobe that SphericalDomain's cells are too coarse for.
    Samples outside the cap get weight 0 (both tables then hold the cap only)."""

    def __init__(self, axis, cos_min):
        self.axis = [float(a) for a in axis]
        self.frame = mi.Frame3f(mi.Vector3f(self.axis))
        self.cos_min = float(cos_min)

    def bounds(self):
        return mi.ScalarBoundingBox2f([-dr.pi, self.cos_min], [dr.pi, 1.0])

    def aspect(self):
        return 1.0

    def map_forward(self, p):
        c = p.y
        s = dr.safe_sqrt(1.0 - c * c)
        sp, cp = dr.sincos(p.x)
        return self.frame.to_world(mi.Vector3f(cp * s, sp * s, c))

    def map_backward(self, w):
        loc = self.frame.to_local(w)
        return mi.Vector2f(dr.atan2(loc.y, loc.x), loc.z)

    def restrict(self, sample_func):
        def f(u):
            wo, w = sample_func(u)
            inside = self.frame.to_local(wo).z >= self.cos_min
            return dr.select(inside, wo, mi.Vector3f(self.axis)), dr.select(inside, w, 0.0)

        return f


SPHERE_CASES = [  # (kd, ks, s), SphericalDomain
    (0.5, 0.5, 1.0),
    (0.0, 1.0, 1.0),
    (0.2, 0.8, 20.0),
    (0.0, 1.0, 0.0),
]
CAP_CASES = [(0.0, 1.0, 1000.0), (0.3, 0.7, 1000.0)]
ANGLES = (0, 45, 80)
CHI2_COUNT = len(MODELS) * (len(SPHERE_CASES) * len(ANGLES) + 1 + len(CAP_CASES) * len(ANGLES))


def run_chi2(chi):
    ok = chi.run(0.01, test_count=CHI2_COUNT, quiet=True)
    assert ok, f"p = {chi.p_value}\n{chi.messages}"
    return chi.p_value


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kd,ks,s", SPHERE_CASES)
@pytest.mark.parametrize("deg", ANGLES)
def test_chi2_sphere(model, kd, ks, s, deg):
    d = bsdfs.bsdf_dict(model, kd, ks, s)
    sf, pf = BSDFAdapter(d["type"], d, wi=wi_at(deg))
    run_chi2(ChiSquareTest(SphericalDomain(), sf, pf, sample_dim=3, sample_count=1_000_000, res=201, ires=8))


@pytest.mark.parametrize("model", MODELS)
def test_chi2_sphere_high_shininess(model):
    d = bsdfs.bsdf_dict(model, 0.0, 1.0, 1000.0)
    sf, pf = BSDFAdapter(d["type"], d, wi=wi_at(45))
    run_chi2(ChiSquareTest(SphericalDomain(), sf, pf, sample_dim=3, sample_count=2_000_000, res=401, ires=8))


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kd,ks,s", CAP_CASES)
@pytest.mark.parametrize("deg", ANGLES)
def test_chi2_cap_high_shininess(model, kd, ks, s, deg):
    wi = wi_at(deg)
    axis = [-wi[0], -wi[1], wi[2]]
    # the Phong lobe puts mass c0^(s+1) = e^-12 outside cos(alpha) = c0 = 1 - 12/(s+1);
    # Blinn-Phong's wo spreads twice as far as its half vector
    alpha = math.acos(max(1.0 - 12.0 / (s + 1.0), -1.0)) * (1 if model == "phong" else 2)
    dom = CapDomain(axis, math.cos(min(alpha, math.pi)))
    d = bsdfs.bsdf_dict(model, kd, ks, s)
    sf, pf = BSDFAdapter(d["type"], d, wi=wi)
    run_chi2(ChiSquareTest(dom, dom.restrict(sf), pf, sample_dim=3, sample_count=1_000_000, res=128, ires=8))


# --------------------------------------------------------------------------
# white furnace: constant radiance 1, reflected radiance = E[weight]
# --------------------------------------------------------------------------

FURNACE_ANGLES = (0, 15, 30, 45, 60, 75, 85, 89.5)


def furnace(model, kd, ks, s, n=1 << 20):
    b = load(model, kd, ks, s)
    out = []
    for deg in FURNACE_ANGLES:
        _, w = sample(b, wi_at(deg), n, seed=int(deg * 10) + 1)
        out.append((w[0].mean(), w[0].std() / math.sqrt(n)))
    return np.array(out)


@pytest.mark.parametrize("kd,ks", [(0.5, 0.5), (0.0, 1.0)])
@pytest.mark.parametrize("s", [0.0, 1.0, 8.0, 50.0, 1000.0])
def test_furnace_phong(kd, ks, s):
    est = furnace("phong", kd, ks, s)
    mean, err = est[:, 0], est[:, 1]
    assert np.all(mean <= 1.0 + 4 * err + 1e-4), mean
    # normalized Phong reflects exactly kd + ks at normal incidence
    assert abs(mean[0] - (kd + ks)) < 0.01, mean[0]
    # and less towards grazing
    assert mean[-1] < mean[0]


@pytest.mark.parametrize("kd,ks", [(0.5, 0.5), (0.0, 1.0)])
@pytest.mark.parametrize("s", [0.0, 1.0, 8.0, 50.0, 1000.0])
def test_furnace_blinn(kd, ks, s):
    est = furnace("blinn-phong", kd, ks, s)
    mean, err = est[:, 0], est[:, 1]
    # The (s+8)/(8pi) normalization is approximate: its albedo at normal
    # incidence is blinn_albedo_normal(s) <= 1.0752 (equal to 1 only at s = 0).
    expect0 = kd + ks * blinn_albedo_normal(s)
    assert abs(mean[0] - expect0) < 0.01 * expect0, (mean[0], expect0)
    assert np.all(mean <= kd + ks * BLINN_ALBEDO_MAX + 4 * err + 1e-4), mean
    # it falls off towards grazing like Phong does (s = 0 is Lambertian: flat)
    assert mean[-1] <= mean[0] + 4 * (err[0] + err[-1])


def test_blinn_normalization_albedo_closed_form():
    assert blinn_albedo_normal(0.0) == pytest.approx(1.0, abs=1e-12)
    assert blinn_albedo_normal(8.0) == pytest.approx(1.075, abs=1e-9)
    grid = np.linspace(0.0, 200.0, 20001)
    assert max(blinn_albedo_normal(s) for s in grid) < BLINN_ALBEDO_MAX


def test_blinn_contract_normalization_exceeds_one_as_measured():
    """The contract's (s+8)/(8 pi) Blinn-Phong normalization is an approximation: at s = 8 and
    normal incidence a kd=0, ks=1 lobe reflects 7.5% more than it receives (documented in the
    README). If the normalization is ever made exact, this test says so."""
    mean, err = furnace("blinn-phong", 0.0, 1.0, 8.0)[0]
    assert mean > 1.0 + 4 * err
    assert abs(mean - blinn_albedo_normal(8.0)) < 4 * err + 2e-3


# --------------------------------------------------------------------------
# inside Mitsuba's integrators
# --------------------------------------------------------------------------


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("integrator", [{"type": "direct"}, {"type": "path", "max_depth": 3}])
def test_render_furnace_sphere(model, integrator):
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": integrator,
            "sensor": {
                "type": "perspective",
                "fov": 30.0,
                "fov_axis": "y",
                "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
                "film": {"type": "hdrfilm", "width": 32, "height": 32, "rfilter": {"type": "box"}},
                "sampler": {"type": "independent", "sample_count": 64},
            },
            "env": {"type": "constant", "radiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}},
            "sphere": {"type": "sphere", "bsdf": bsdfs.bsdf_dict(model, 0.5, 0.5, 20.0)},
        }
    )
    img = np.array(mi.render(scene, seed=3))
    assert np.all(np.isfinite(img)) and np.all(img >= 0)
    centre = img[13:19, 13:19].mean()
    expect = 1.0 if model == "phong" else 0.5 + 0.5 * blinn_albedo_normal(20.0)
    assert abs(centre - expect) < 0.05, centre
    assert abs(img[0, 0].mean() - 1.0) < 1e-5  # background: the environment itself
