"""The physical preset's ambient term: Ia*(Kd + Ks*A(s, N.V)), its table and its null test.

- the albedo table A(s, mu) against an independent brute-force quadrature over the
  hemisphere (NumPy float64, a different parameterization), and the white furnace;
- the table as the kernel interpolates it;
- the ambient calibration scenes (one sphere alone in a uniform environment, no lights):
  the local model against the Mitsuba reference, a Monte Carlo estimate, by a per-pixel
  z-test and by energy within 1%; and the test fails for the old (Kd + Ks)*Ia.
"""

from __future__ import annotations

from dataclasses import replace

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from lightcheck import localmodel, scenes
from lightcheck.figures import metrics, ztest
from lightcheck.localmodel import albedo

AMBIENT_CALIBRATION = scenes.library("calibration/ambient/*.toml")
#: reference samples per pixel of the null test (a 64x64 image: ~1 M samples, < 1 s)
REFERENCE_SPP = 256
#: the local model's samples per pixel there: its antialiasing counts as a second noisy image
LOCAL_SPP = 64


def brute_force(model: str, s: float, mu: float, n_theta=600, n_phi=1200) -> float:
    """A(s, mu) by the midpoint rule over the hemisphere of wi around N (theta_i, phi_i)."""
    theta = (np.arange(n_theta) + 0.5) * (0.5 * np.pi / n_theta)
    phi = (np.arange(n_phi) + 0.5) * (2 * np.pi / n_phi)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    wi = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    v = np.array([np.sqrt(1 - mu * mu), 0.0, mu])
    if model == "phong":
        r = np.array([-v[0], -v[1], v[2]])
        lobe = (s + 2) / (2 * np.pi) * np.maximum(wi @ r, 0.0) ** s
    else:
        h = wi + v
        h /= np.linalg.norm(h, axis=-1, keepdims=True)
        lobe = (s + 8) / (8 * np.pi) * np.maximum(h[..., 2], 0.0) ** s
    d_omega = np.sin(t) * (0.5 * np.pi / n_theta) * (2 * np.pi / n_phi)
    return float((lobe * np.cos(t) * d_omega).sum())


@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
@pytest.mark.parametrize("s", [1.0, 8.0, 64.0])
def test_table_matches_brute_force_quadrature(model, s):
    table = albedo.table(model, s)
    mus = np.linspace(0.0, 1.0, albedo.MU_SAMPLES)
    for k in (2, 40, 100, 128):
        expected = brute_force(model, s, mus[k])
        assert abs(table[k] - expected) < 1e-3, (model, s, mus[k], table[k], expected)


def test_white_furnace():
    """A <= 1 (Phong: equality at mu = 1), Blinn-Phong's normalization over by < 7.5%."""
    for s in (0.0, 1.0, 10.0, 100.0, 1000.0, 1e5):
        phong, blinn = albedo.table("phong", s), albedo.table("blinn-phong", s)
        assert phong.max() <= 1.0 + 1e-4 and abs(phong[-1] - 1.0) < 1e-4, s
        assert blinn.max() <= 1.075 and blinn.min() >= 0.0, s
        if s >= 1:  # rises with mu (s = 0 Blinn-Phong is the flat Lambert albedo 1)
            assert np.all(np.diff(phong) > -1e-6) and np.all(np.diff(blinn) > -1e-6), s
        else:
            assert np.abs(blinn - 1.0).max() < 1e-3, s
    # high s: the Phong lobe is a mirror, whose hemisphere share is the cosine
    mus = np.linspace(0.0, 1.0, albedo.MU_SAMPLES)
    high = albedo.table("phong", 1000.0)
    assert np.abs(high - mus)[mus >= 0.1].max() < 2e-3
    # the figures: s = 32 Phong at 60 and 80 degrees from the normal
    s32 = albedo.table("phong", 32.0)
    at = lambda deg: np.interp(np.cos(np.radians(deg)), mus, s32)  # noqa: E731
    assert abs(at(60) - 0.50) < 0.01 and abs(at(80) - 0.19) < 0.02
    # Blinn-Phong falls faster than Phong towards grazing
    b64, p64 = albedo.table("blinn-phong", 64.0), albedo.table("phong", 64.0)
    assert np.all(b64[1:100] < p64[1:100])


def test_kernel_interpolates_the_table():
    """albedo.lookup on mu between table points is within 1e-3 of a direct quadrature."""
    rows = [("phong", 32.0), ("blinn-phong", 200.0)]
    tables = albedo.upload(rows)
    rng = np.random.default_rng(1)
    mu = rng.uniform(0.0, 1.0, 12)
    for i, (model, s) in enumerate(rows):
        got = np.array(albedo.lookup(tables, i, mi.Float(mu.astype(np.float32))))
        expected = np.array([brute_force(model, s, m) for m in mu[:3]])
        assert np.abs(got[:3] - expected).max() < 1.5e-3, (model, got[:3], expected)
        # and it is the linear interpolation of the stored table
        assert np.allclose(
            got, np.interp(mu, np.linspace(0, 1, albedo.MU_SAMPLES), albedo.table(model, s)), atol=2e-6
        )
    # a per-point row and mu outside [0, 1] (clipped)
    got = albedo.lookup(tables, mi.UInt32([0, 1, 1]), mi.Float([-0.5, 1.5, 1.0]))
    dr.eval(got)
    assert np.allclose(
        np.array(got),
        [
            albedo.table("phong", 32.0)[0],
            albedo.table("blinn-phong", 200.0)[-1],
            albedo.table("blinn-phong", 200.0)[-1],
        ],
        atol=1e-6,
    )


def test_ambient_calibration_covers_models_and_shininess():
    seen = set()
    for path in AMBIENT_CALIBRATION:
        scene = scenes.load(path)
        assert len(scene.objects) == 1 and not scene.lights and scene.local.preset == "physical"
        assert scene.objects[0].shape == "sphere" and max(scene.ambient.color) > 0
        m = scene.material_of(scene.objects[0])
        seen.add((m.model, m.has_specular, m.shininess if m.has_specular else None))
    for model in ("phong", "blinn-phong"):
        assert (model, False, None) in seen  # matte
        shininess = {s for mo, spec, s in seen if mo == model and spec}
        assert min(shininess) <= 1 and max(shininess) >= 1000 and len(shininess) >= 3


def _null_test(scene, local):
    mean, variance, taken = ztest.moment_render(scene, spp=REFERENCE_SPP, seed=3)
    z = ztest.z_test(mean, local, variance, spp=taken, reference_spp=LOCAL_SPP)
    return z, metrics.energy_ratio(local, mean)


@pytest.mark.parametrize("path", AMBIENT_CALIBRATION, ids=lambda p: p.stem)
def test_ambient_null_test(path):
    scene = scenes.load(path)
    local = localmodel.Renderer(scene, spp=LOCAL_SPP).render()
    z, energy = _null_test(scene, local)
    assert z.passed, z.describe()
    assert abs(energy - 1.0) < 0.01, energy


def test_the_ambient_null_test_fails_for_kd_plus_ks():
    """The old ambient (Kd + Ks)*Ia (A = 1) fails the z-test; a 2% error in A fails on energy."""
    scene = scenes.load(scenes.LIBRARY_DIR / "calibration/ambient/phong_glossy_s32.toml")
    for scale, z_fails in ((None, True), (1.02, False)):
        renderer = localmodel.Renderer(scene, spp=LOCAL_SPP)
        t = np.array(renderer.frame.arrays.albedo_tables)
        renderer.frame.arrays = replace(
            renderer.frame.arrays, albedo_tables=mi.Float(np.ones_like(t) if scale is None else t * scale)
        )
        z, energy = _null_test(scene, renderer.render())
        assert z.passed != z_fails, z.describe()
        assert abs(energy - 1.0) > 0.015, energy
