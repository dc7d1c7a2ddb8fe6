"""Fault injection: the scene suite catches real regressions of the local model.

Each fault of ``faults.py`` (a sign error in the reflection vector, a sign
error in N.L, a lost specular normalization, the model matrix as normal
matrix, a dropped 1/d^2) is injected into the local model by monkeypatching,
and every suite scene is rendered and checked as ``test_library_thresholds``
and ``test_local_golden`` check them. Each fault must make at least one
scene's ``[expect]`` threshold fail (the thresholds alone catch it, not only
the goldens), and the golden test must fail for every scene whose threshold
failed. ``EXPECTED_CATCHERS`` records which scenes' thresholds catch which
fault (measured; see ``scripts/calibrate_thresholds.py``): a recalibration
that loses one of them fails here. The unfaulted model passes everything
(the ``None`` case).

Measured (128 px wide; SSIM / FLIP with the fault, against the threshold):

| fault | thresholds that catch it | goldens that catch it |
| --- | --- | --- |
| reflect_sign | normal_matrix, shading_modes, specular_spheres, calibration/{directional,point,spot}_phong | every scene with a Phong specular material |
| n_dot_l_sign | all 20 suite scenes but ambient_sphere | the same 19 |
| lost_normalization | the six calibration scenes (the lecture scenes use the classic, un-normalized specular) | the same 6 |
| model_normal_matrix | normal_matrix (SSIM 0.787 < 0.962) (the other scenes scale uniformly, or use M by design) | normal_matrix |
| no_inverse_square | area_pawn, attenuation_corridor, cornell_box, point_pawns, spot_pawns, calibration/{point,spot}_{phong,blinn} | the same 9 |
"""

from __future__ import annotations

import pytest

import library_suite as suite
from lightcheck.runs import regression
from lightcheck.store import goldens, result, storage
from testkit import faults

SUITE = suite.suite_scenes()

#: fault -> scenes whose thresholds must catch it (a subset of those that do; measured)
EXPECTED_CATCHERS = {
    "reflect_sign": {
        "specular_spheres",
        "shading_modes",
        "calibration/directional_phong",
        "calibration/point_phong",
        "calibration/spot_phong",
    },
    "n_dot_l_sign": {
        "diffuse_sphere",
        "ambient_diffuse_sphere",
        "directional_pawns",
        "calibration/directional_phong",
    },
    "lost_normalization": {
        "calibration/directional_phong",
        "calibration/directional_blinn",
        "calibration/point_phong",
        "calibration/point_blinn",
        "calibration/spot_phong",
        "calibration/spot_blinn",
    },
    "model_normal_matrix": {"normal_matrix"},
    "no_inverse_square": {
        "point_pawns",
        "spot_pawns",
        "attenuation_corridor",
        "calibration/point_phong",
        "calibration/spot_phong",
    },
}


def run_suite(fresh: bool = True):
    """(scenes whose thresholds fail, scenes whose golden fails) with the model as it is now.

    A render that matches its golden measures what the golden does, which
    ``test_library_thresholds`` checks: only renders off their golden are measured.
    """
    threshold_fail, golden_fail, lines = set(), set(), []
    for path in SUITE:
        sid = suite.suite_id(path)
        scene = suite.test_scene(path)
        g = suite.goldens(path)
        local = suite.renderer(path).render() if fresh else suite.local_render(path)
        if goldens.check(local, g.local).passed and fresh:
            continue
        m = regression.measure(local, storage.read_image(g.reference), suite.covered(path))
        checks = result.thresholds(m, scene.expect)
        if not all(c.passed for c in checks):
            threshold_fail.add(sid)
            lines.append(f"{sid}: " + "; ".join(c.describe() for c in checks if not c.passed))
        if not goldens.check(local, g.local).passed:
            golden_fail.add(sid)
    return threshold_fail, golden_fail, lines


def test_every_fault_has_expected_catchers():
    assert set(EXPECTED_CATCHERS) == set(faults.FAULTS)


@pytest.mark.slow
@pytest.mark.parametrize("fault", [None, *faults.FAULTS])
def test_the_suite_catches_the_fault(fault, monkeypatch):
    if fault is not None:
        for module, attr, replacement in faults.patches(fault):
            monkeypatch.setattr(module, attr, replacement)
    threshold_fail, golden_fail, lines = run_suite(fresh=fault is not None)
    if fault is None:
        assert not threshold_fail and not golden_fail, "\n".join(lines)
        return
    print(f"\n{fault}: thresholds fail on {sorted(threshold_fail)}; goldens fail on {sorted(golden_fail)}")
    assert threshold_fail, f"no scene threshold catches {fault} ({faults.FAULTS[fault][0]})"
    missing = EXPECTED_CATCHERS[fault] - threshold_fail
    assert not missing, (
        f"{fault}: thresholds of {sorted(missing)} no longer catch it; caught by {sorted(threshold_fail)}"
    )
    assert golden_fail >= threshold_fail  # (only renders off their golden are measured)
