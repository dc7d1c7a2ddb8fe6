"""``compare`` converges a Monte Carlo reference to a tenth of the local model's own error and
shows the noise figure (issue 15): text, ``--json``, and the one-line form for every case."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ROOT, VARIANT
from lightcheck import localmodel, reference
from lightcheck.cli import main
from lightcheck.runs.compare import local_error, noise_line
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
            rc_text = main(
                [
                    "--variant",
                    VARIANT,
                    "compare",
                    str(AMBIENT),
                    "--resolution",
                    "48x36",
                    "--set",
                    "expect.ssim=0",
                    "--set",
                    "expect.flip=1",
                ]
            )
        with contextlib.redirect_stdout(js):  # the second run reads the cache
            rc_json = main(
                [
                    "--variant",
                    VARIANT,
                    "compare",
                    str(AMBIENT),
                    "--resolution",
                    "48x36",
                    "--set",
                    "expect.ssim=0",
                    "--set",
                    "expect.flip=1",
                    "--json",
                ]
            )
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


def test_the_reference_metadata_reads_as_a_typed_record(compared):
    """What the report and compare's text read: ReferenceInfo, not string keys."""
    _, _, _, data = compared
    meta = data["reference"]
    info = reference.ReferenceInfo.of(meta)
    assert info.integrator == meta["integrator"] and info.spp == meta["spp"] and info.cached
    assert info.key == meta["key"] and info.sampler == meta["sampler"] and info.reason == meta["reason"]
    assert isinstance(info.noise, reference.Noise) and info.noise.ssim_error == meta["noise"]["ssim_error"]
    assert info.noise.caps == meta["noise"]["caps"] and info.noise.capped == bool(info.noise.caps)
    assert reference.ReferenceInfo.of({}) is None  # an image given, no reference metadata


def test_local_error_is_the_covered_ssim_against_the_estimate():
    from lightcheck import scenes
    from lightcheck.scenes import imaging
    from lightcheck.scenes import stage as stage_module

    scene = scenes.with_overrides(scenes.load(AMBIENT), {"camera.resolution": [48, 36]})
    local = localmodel.Renderer(scene).render()
    mask = stage_module.covered_mask(scene)
    error = local_error(local, mask)
    assert error(local) == pytest.approx(0.0, abs=1e-9)  # against itself: no error
    darker = (local * 0.5).astype(np.float32)
    assert error(darker) > 0.01
    assert error(darker) == pytest.approx(1 - imaging.covered_ssim(local, darker, mask))
    assert error(darker) != pytest.approx(1 - imaging.covered_ssim(local, darker))


def test_noise_line_cases():
    from dataclasses import replace

    Noise = reference.converge.Noise
    assert noise_line({"noise": None}) is None
    capped = Noise(
        ssim_error=0.115,
        target=0.018,
        spp=1024,
        passes=6,
        seconds=3.0,
        capped=True,
        reason="a reason in words the line does not parse",
        covered_pixels=100,
        caps={"max_spp": 1024, "max_seconds": 60.0},
    )
    assert noise_line({"noise": capped.as_dict()}) == (
        "reference noise: capped at max_spp 1024, max_seconds 60: 1 - SSIM "
        "between halves 0.1150 at 1024 spp (target 0.018)"
    )
    assert Noise.from_dict(capped.as_dict()) == capped  # the cache's JSON reads back as it was
    ok = replace(capped, ssim_error=0.0015, spp=288, target=0.002, capped=False, caps={})
    assert noise_line({"noise": ok.as_dict()}) == (
        "reference noise: 1 - SSIM between halves 0.0015 at 288 spp (target 0.002)"
    )
    given = replace(ok, target=None)
    assert noise_line({"noise": given.as_dict()}).endswith("(spp given, no target)")
