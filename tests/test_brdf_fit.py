"""The BRDF-space fit (lightcheck.brdf_fit): a known optimum, the GGX formula, the mapping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lightcheck.runs import brdf_fit


@pytest.fixture(scope="module")
def quadrature():
    return brdf_fit.Quadrature.make(views=4, thetas=128, phis=24)


@pytest.mark.parametrize("model, ks, s", [("blinn-phong", 0.7, 40.0), ("phong", 0.4, 12.0)])
def test_recovers_a_lobe_of_its_own_kind(quadrature, monkeypatch, model, ks, s):
    """The target replaced by a lobe of the candidate's family: the fit finds it (1%)."""
    monkeypatch.setattr(brdf_fit, "_target", lambda q, alpha: ks * brdf_fit._candidate(q, model, s))
    fit = brdf_fit.fit_lobe(0.2, model, quadrature)
    assert fit.s == pytest.approx(s, rel=1e-2)
    assert fit.ks == pytest.approx(ks, rel=1e-2)
    assert fit.residual < 1e-3


def test_ggx_d_is_normalized():
    """int D(h) (N.H) d omega_h = 1 over the hemisphere (the projected-area condition)."""
    theta = (np.arange(20000) + 0.5) / 20000 * (math.pi / 2)
    for alpha in (0.05, 0.3, 1.0):
        d = np.array(brdf_fit.ggx_d(brdf_fit.mi.Float(np.cos(theta)), alpha))
        integral = float((d * np.cos(theta) * np.sin(theta)).sum() * (math.pi / 2) / 20000 * 2 * math.pi)
        assert integral == pytest.approx(1.0, rel=2e-3), alpha


def test_the_fit_is_no_worse_than_the_mapping_and_near_it_when_smooth(quadrature):
    fit = brdf_fit.fit_lobe(0.1, "blinn-phong", quadrature)
    assert fit.residual <= fit.residual_mapping
    assert fit.s_mapping == pytest.approx(198.0)
    assert 0.8 < fit.ratio < 1.3, fit  # Walter et al.'s mapping holds for a smooth surface
    rough = brdf_fit.fit_lobe(0.6, "blinn-phong", quadrature)
    assert rough.ratio < fit.ratio  # and drifts from the fit as the surface gets rough
