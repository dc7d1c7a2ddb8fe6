"""``compare`` converges a Monte Carlo reference to a tenth of the local model's own error and
shows the noise figure (issue 15): text, ``--json``, and the one-line form for every case."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ROOT, VARIANT
from lightcheck import localmodel, reference
from lightcheck.cli import main
from lightcheck.compare import local_error, noise_line
from report_helpers import cache_at

AMBIENT = ROOT / "scenes" / "ambient_diffuse_sphere.toml"


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    root = tmp_path_factory.mktemp("noise")
    with cache_at(root / "cache"):
        import contextlib
        import io

        text, js = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(text):
            rc_text = main(["--variant", VARIANT, "compare", str(AMBIENT), "--resolution", "48x36",
                            "--set", "expect.ssim=0", "--set", "expect.flip=1"])
        with contextlib.redirect_stdout(js):  # the second run reads the cache
            rc_json = main(["--variant", VARIANT, "compare", str(AMBIENT), "--resolution", "48x36",
                            "--set", "expect.ssim=0", "--set", "expect.flip=1", "--json"])
    return rc_text, text.getvalue(), rc_json, json.loads(js.getvalue())


def test_text_shows_the_noise_line(compared):
    rc, text, _, _ = compared
    assert rc == 0
    line = next(x for x in text.splitlines() if "reference noise:" in x)
    assert "1 - SSIM between halves" in line and "spp (target" in line


def test_json_noise_meets_a_tenth_of_the_local_error(compared):
    _, _, rc, data = compared
    assert rc == 0
    noise = data["reference"]["noise"]
    assert noise["local_error"] is not None and noise["local_error"] > 0
    assert noise["target"] == pytest.approx(max(0.002, noise["local_error"] / 10))
    assert noise["ssim_error"] <= noise["target"] or noise["capped"]


def test_local_error_is_the_covered_ssim_against_the_estimate():
    from lightcheck import scenes
    from lightcheck.scenes import imaging, stage as stage_module

    scene = scenes.with_overrides(scenes.load(AMBIENT), {"camera.resolution": [48, 36]})
    local = localmodel.Renderer(scene).render()
    mask = stage_module.covered_mask(scene)
    error = local_error(local, mask)
    assert error(local) == pytest.approx(0.0, abs=1e-9)          # against itself: no error
    darker = (local * 0.5).astype(np.float32)
    assert error(darker) > 0.01
    assert error(darker) == pytest.approx(1 - imaging.covered_ssim(local, darker, mask))
    assert error(darker) != pytest.approx(1 - imaging.covered_ssim(local, darker))


def test_noise_line_cases():
    assert noise_line({"noise": None}) is None
    base = {"ssim_error": 0.115, "spp": 1024, "target": 0.018, "capped": True,
            "reason": "capped (max_spp 1024): 1 - SSIM between halves ..."}
    assert noise_line({"noise": base}) == ("reference noise: capped at max_spp 1024: 1 - SSIM "
                                           "between halves 0.1150 at 1024 spp (target 0.018)")
    ok = dict(base, ssim_error=0.0015, spp=288, target=0.002, capped=False, reason="converged")
    assert noise_line({"noise": ok}) == ("reference noise: 1 - SSIM between halves 0.0015 at "
                                         "288 spp (target 0.002)")
    given = dict(ok, target=None)
    assert noise_line({"noise": given}).endswith("(spp given, no target)")
