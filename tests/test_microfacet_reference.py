"""The reference's glTF metallic-roughness BSDF (``reference.microfacet``, ``lc_gltf``).

- eval against an independent NumPy float64 implementation of DESIGN.md's formula;
- D and G against Mitsuba's own ``mi.MicrofacetDistribution`` (GGX): D equal, and the
  height-correlated Vis equal to 1 / (1/G1(V) + 1/G1(L) - 1) / (4 N.L N.V) from Mitsuba's G1;
- a perfect-mirror metal against Mitsuba's ``roughconductor`` (GGX, ``material = "none"``: F = 1
  in both); the one model difference is the masking: Mitsuba's separable G1(V) G1(L);
- Mitsuba's chi-square test of sample() against pdf() over roughness x metallic x angle;
- the white-furnace facts of docs/physics.md; one-sidedness and the hard cases stay finite.
"""

from __future__ import annotations

import math

import mitsuba as mi
import numpy as np
import pytest

if mi.variant() is None:
    mi.set_variant("llvm_ad_rgb")
if mi.variant().startswith("scalar"):
    pytest.skip("needs a JIT variant", allow_module_level=True)

from mitsuba.chi2 import BSDFAdapter, ChiSquareTest, SphericalDomain  # noqa: E402

import microfacet_numpy  # noqa: E402
from lightcheck.reference import microfacet  # noqa: E402
from lightcheck.scenes.schema import MIN_ALPHA, gltf_alpha  # noqa: E402
from test_bsdfs import CapDomain, eval_pdf, random_dirs, sample, wi_at  # noqa: E402

microfacet.register()

BASE = (0.9, 0.6, 0.3)


def load(base=BASE, metallic=0.0, roughness=0.5, ior=1.5):
    return mi.load_dict(microfacet.bsdf_dict(base, metallic, roughness, ior))


@pytest.mark.parametrize("metallic", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("roughness", [0.0, 0.2, 0.5, 1.0])
def test_eval_matches_numpy(metallic, roughness):
    rng = np.random.default_rng(1)
    b = load(metallic=metallic, roughness=roughness, ior=1.7)
    for wi in random_dirs(4, rng).T:
        wo = random_dirs(2000, rng)
        value, _ = eval_pdf(b, wi, wo)
        expect = (
            microfacet_numpy.brdf(
                BASE,
                metallic,
                roughness,
                1.7,
                np.array([0, 0, 1.0]),
                np.broadcast_to(wi[:, None], wo.shape),
                wo,
            )
            * wo[2]
        )
        # float32 against float64: D's peak at alpha = 0.002 amplifies N.H's rounding
        np.testing.assert_allclose(value, expect, rtol=2e-3 if roughness > 0.1 else 0.2, atol=1e-6)


def test_one_sided_zero():
    b = load()
    rng = np.random.default_rng(2)
    wo = random_dirs(500, rng)
    below = wo * np.array([[1], [1], [-1]])
    assert np.all(eval_pdf(b, wi_at(30), below)[0] == 0)
    assert np.all(eval_pdf(b, wi_at(30), below)[1] == 0)
    back = [0.3, 0.0, -math.sqrt(1 - 0.09)]
    assert np.all(eval_pdf(b, back, wo)[0] == 0)
    _, w = sample(b, back, 1000)
    assert np.all(w == 0)


@pytest.mark.parametrize("roughness", [0.0, 1.0])
@pytest.mark.parametrize("metallic", [0.0, 1.0])
@pytest.mark.parametrize("cos_i", [1.0, 1e-7, 0.0, -1e-7])
def test_hard_cases_finite(roughness, metallic, cos_i):
    b = load(metallic=metallic, roughness=roughness)
    wi = [math.sqrt(max(0.0, 1 - cos_i * cos_i)), 0.0, cos_i]
    rng = np.random.default_rng(3)
    wo = np.concatenate(
        [random_dirs(1000, rng), np.array([[-wi[0]], [0.0], [wi[2]]]), np.array([[1.0], [0.0], [0.0]])],
        axis=1,
    )
    value, pdf = eval_pdf(b, wi, wo)
    assert np.all(np.isfinite(value)) and np.all(np.isfinite(pdf)) and np.all(value >= 0)
    _, w = sample(b, wi, 10000)
    assert np.all(np.isfinite(w)) and np.all(w >= 0)


def test_roughness_zero_is_the_clamped_alpha():
    assert gltf_alpha(0.0) == MIN_ALPHA
    b0, bmin = load(roughness=0.0), load(roughness=math.sqrt(MIN_ALPHA))
    wo = [[-math.sin(math.radians(30))], [0.0], [math.cos(math.radians(30))]]
    v0, vmin = eval_pdf(b0, wi_at(30), wo)[0], eval_pdf(bmin, wi_at(30), wo)[0]
    np.testing.assert_allclose(v0, vmin, rtol=1e-6)
    # the mirror direction: a finite spike, D = 1/(pi alpha^2) = 7.8e4 (float32's N.H rounding
    # moves it by a few per cent at this alpha)
    wi = np.array(wi_at(30))
    peak = (
        microfacet_numpy.brdf(BASE, 0.0, 0.0, 1.5, np.array([0, 0, 1.0]), wi[:, None], np.array(wo))
        * np.array(wo)[2]
    )
    assert peak[0, 0] > 800
    np.testing.assert_allclose(v0, peak, rtol=0.1)


# -- Mitsuba's own microfacet code ------------------------------------------------------


@pytest.mark.parametrize("roughness", [0.1, 0.4, 0.8, 1.0])
def test_d_and_g_agree_with_mitsuba(roughness):
    alpha = gltf_alpha(roughness)
    distr = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
    rng = np.random.default_rng(4)
    v, l = random_dirs(3000, rng), random_dirs(3000, rng)
    h = (v + l) / np.linalg.norm(v + l, axis=0)
    a2 = alpha * alpha
    d_ours = a2 / (np.pi * (h[2] ** 2 * (a2 - 1) + 1) ** 2)
    d_mi = distr.eval(mi.Vector3f(h)).numpy()
    np.testing.assert_allclose(d_mi, d_ours, rtol=2e-4)
    # height-correlated Smith: G2 = 1/(1 + Lambda(V) + Lambda(L)), G1 = 1/(1 + Lambda)
    g1v = distr.smith_g1(mi.Vector3f(v), mi.Vector3f(h)).numpy()
    g1l = distr.smith_g1(mi.Vector3f(l), mi.Vector3f(h)).numpy()
    g2 = 1.0 / (1.0 / g1v + 1.0 / g1l - 1.0)
    ones = np.ones(3)
    f = microfacet_numpy.brdf(ones, 1.0, roughness, 1.5, np.array([0, 0, 1.0]), v, l)[0]
    np.testing.assert_allclose(f, d_ours * g2 / (4 * v[2] * l[2]), rtol=1e-3)


@pytest.mark.parametrize("roughness", [0.3, 0.6, 1.0])
def test_mirror_metal_against_roughconductor(roughness):
    """base = 1, metallic = 1: Schlick's F(1) = 1 = the perfect conductor's (material "none").
    Ours / roughconductor = the height-correlated G2 over the separable G1(V) G1(L) >= 1."""
    alpha = gltf_alpha(roughness)
    ours = load(base=(1.0, 1.0, 1.0), metallic=1.0, roughness=roughness)
    theirs = mi.load_dict(
        {
            "type": "roughconductor",
            "distribution": "ggx",
            "alpha": alpha,
            "material": "none",
            "sample_visible": True,
        }
    )
    distr = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
    rng = np.random.default_rng(5)
    for deg in (0, 40, 75):
        wi = np.array(wi_at(deg))
        wo = random_dirs(4000, rng)
        a, _ = eval_pdf(ours, wi, wo)
        b, _ = eval_pdf(theirs, wi, wo)
        h = (wi[:, None] + wo) / np.linalg.norm(wi[:, None] + wo, axis=0)
        g1v = distr.smith_g1(
            mi.Vector3f(np.broadcast_to(wi[:, None], wo.shape).copy()), mi.Vector3f(h)
        ).numpy()
        g1l = distr.smith_g1(mi.Vector3f(wo), mi.Vector3f(h)).numpy()
        ratio = (1.0 / (1.0 / g1v + 1.0 / g1l - 1.0)) / (g1v * g1l)
        keep = b[0] > 1e-6
        np.testing.assert_allclose(a[0][keep], (b[0] * ratio)[keep], rtol=2e-3)
        assert np.all(a[0][keep] >= b[0][keep] * (1 - 1e-4))


# -- chi-square -------------------------------------------------------------------------

SPHERE_CASES = [(m, r, deg) for m in (0.0, 1.0) for r in (0.3, 0.6, 1.0) for deg in (0, 45, 80)]
CAP_CASES = [(m, 0.1, deg) for m in (0.0, 1.0) for deg in (0, 45, 80)]
CHI2_COUNT = len(SPHERE_CASES) + len(CAP_CASES) + 1


def run_chi2(chi):
    ok = chi.run(0.01, test_count=CHI2_COUNT, quiet=True)
    assert ok, f"p = {chi.p_value}\n{chi.messages}"
    return chi.p_value


@pytest.mark.parametrize("metallic,roughness,deg", SPHERE_CASES)
def test_chi2_sphere(metallic, roughness, deg):
    d = microfacet.bsdf_dict(BASE, metallic, roughness, 1.5)
    sf, pf = BSDFAdapter(d["type"], d, wi=wi_at(deg))
    run_chi2(ChiSquareTest(SphericalDomain(), sf, pf, sample_dim=3, sample_count=1_000_000, res=201, ires=8))


def test_chi2_sphere_half_metal():
    d = microfacet.bsdf_dict(BASE, 0.5, 0.5, 2.5)
    sf, pf = BSDFAdapter(d["type"], d, wi=wi_at(60))
    run_chi2(ChiSquareTest(SphericalDomain(), sf, pf, sample_dim=3, sample_count=1_000_000, res=201, ires=8))


@pytest.mark.parametrize("metallic,roughness,deg", CAP_CASES)
def test_chi2_cap_low_roughness(metallic, roughness, deg):
    """alpha = 0.01: a lobe SphericalDomain's cells cannot resolve; a cap of 3 degrees around
    the mirror direction (90-93% of the metal's samples; the dielectric's diffuse lobe is
    restricted to it too). A wider cap's first ring of cells (1 degree at 12) is wider than
    the grazing lobe, whose pdf the test's cell quadrature then overestimates by 14%."""
    wi = wi_at(deg)
    dom = CapDomain([-wi[0], -wi[1], wi[2]], math.cos(math.radians(3)))
    d = microfacet.bsdf_dict(BASE, metallic, roughness, 1.5)
    sf, pf = BSDFAdapter(d["type"], d, wi=wi)
    run_chi2(ChiSquareTest(dom, dom.restrict(sf), pf, sample_dim=3, sample_count=1_000_000, res=128, ires=8))


# -- white furnace ----------------------------------------------------------------------


def furnace(b, deg, n=1 << 21):
    _, w = sample(b, wi_at(deg), n, seed=deg + 1)
    return w[0].mean(), w[0].std() / math.sqrt(n)


@pytest.mark.parametrize(
    "metallic,roughness,deg,expect",
    [
        (1.0, 0.5, 0, 0.9158),  # a rough metal loses energy (single scattering)
        (1.0, 0.5, 75, 0.8393),  # more at grazing
        (0.0, 0.5, 75, 1.0563),  # the dielectric's mix exceeds 1 at grazing
        (0.0, 0.5, 0, 0.9966),
        (1.0, 1.0, 0, 1 - math.log(2)),  # alpha = 1: D = 1/pi, Vis = 0.5/(N.L + 1): 1 - ln 2 exactly
    ],
)
def test_furnace_facts(metallic, roughness, deg, expect):
    white = (1.0, 1.0, 1.0)
    quad = microfacet_numpy.albedo(
        white, metallic, roughness, 1.5, math.cos(math.radians(deg)), n_theta=600, n_phi=600
    )[0]
    assert quad == pytest.approx(expect, abs=2e-4)
    mean, err = furnace(load(white, metallic, roughness), deg)
    assert abs(mean - expect) < 4 * err + 1e-4, (mean, err, expect)
