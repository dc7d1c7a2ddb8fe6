"""The scene suite: every library scene's local render meets its ``[expect]`` against the reference.

Each lecture scene (``scenes/*.toml``) and calibration scene
(``scenes/calibration/*.toml``) is rendered by the local model at the test
resolution (128 px wide, see ``library_suite.py``) and compared with its
committed reference golden (``tests/golden/reference/``): SSIM at least, mean
FLIP at most, as the scene file's ``[expect]`` says, over the covered pixels. The thresholds live in
the scene files only, with the measured values and margins in a comment
above them (``scripts/calibrate_thresholds.py``). On a failure the images
and maps are written to ``reports/test-failures/<scene>/``.
"""

from __future__ import annotations

import re

import pytest

import library_suite as suite
from lightcheck.runs import regression
from lightcheck.store import goldens, result, storage

SUITE = suite.suite_scenes()
IDS = [suite.suite_id(p) for p in SUITE]
FAILURES = suite.ROOT / "reports" / "test-failures"


def suite_case(path) -> result.Comparison:
    """The suite's check of one scene, against its committed reference golden."""
    scene = suite.test_scene(path)
    g = suite.goldens(path)
    local, ref = suite.local_render(path), storage.read_image(g.reference)
    m = regression.measure(local, ref, suite.covered(path))
    return result.Comparison(
        suite.suite_id(path),
        scene=scene,
        scene_path=path,
        goldens=g,
        local=local,
        reference=ref,
        metrics=m,
        thresholds=result.thresholds(m, scene.expect),
    )


def test_the_suite_has_the_whole_library():
    assert len(SUITE) >= 20
    assert {"normal_matrix", "cornell_box", "calibration/point_phong"} <= set(IDS)


@pytest.mark.parametrize("path", SUITE, ids=IDS)
def test_every_scene_states_calibrated_thresholds(path):
    """Both thresholds set in the file, with the measurement they came from next to them."""
    scene = suite.test_scene(path)
    assert scene.expect.ssim is not None and scene.expect.flip is not None, (
        f"{path.name}: [expect] needs ssim and flip (scripts/calibrate_thresholds.py --write)"
    )
    text = path.read_text()
    head = text[: re.search(r"^\[expect\]", text, re.M).start()]
    assert "measured SSIM" in head and "margins" in head, (
        f"{path.name}: the [expect] table must say what was measured and the margin"
    )
    assert suite.TEST_WIDTH >= scene.camera.resolution[0]


@pytest.mark.parametrize("path", SUITE, ids=IDS)
def test_reference_golden_is_current(path):
    """The committed reference was rendered from this scene, as it is now, with the planned spp."""
    g = suite.goldens(path)
    assert g.reference.is_file(), (
        f"missing {g.reference.relative_to(suite.ROOT)}: run scripts/update_test_references.py"
    )
    reason = goldens.stale_reason(
        goldens.read_reference_meta(g.reference_meta), goldens.reference_fingerprint(suite.test_scene(path))
    )
    assert reason is None, (
        f"{g.reference.relative_to(suite.ROOT)} is stale: {reason}; "
        f"run scripts/update_test_references.py {suite.suite_id(path)}"
    )


@pytest.mark.parametrize("path", SUITE, ids=IDS)
def test_local_model_meets_the_scene_thresholds(path):
    case = suite_case(path)
    if not case.passed:
        case = case.but(
            artefacts=tuple(storage.write_artefacts(FAILURES / storage.safe_name(case.name), case))
        )
    assert case.passed, case.message()


def test_a_failing_case_says_measured_against_threshold(tmp_path):
    """The message of a failure names each metric's value and its threshold."""
    path = SUITE[IDS.index("calibration/point_phong")]
    case = suite_case(path)
    case = case.but(thresholds=result.thresholds(case.metrics, ssim=1.01 - 1e-9, flip=0.0))
    case = case.but(artefacts=tuple(storage.write_artefacts(tmp_path / "case", case)))
    text = case.message()
    assert "FAILED" in text
    covered = case.metrics.covered  # [expect] reads the figures over the covered pixels
    assert f"ssim {covered.ssim:.4f} (expect >= 1.01): FAIL, over the covered pixels" in text
    assert f"flip {covered.flip:.4f} (expect <= 0): FAIL, over the covered pixels" in text
    assert "artefacts: " in text and "local.exr, reference.exr, diff.png" in text
    for name in storage.ARTEFACTS + (storage.RECORD,):
        assert (tmp_path / "case" / name).is_file()
