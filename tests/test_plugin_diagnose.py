"""``--lightcheck-diagnose``: a failing GLSL image's failure text names the wrong uniforms
(the pytest plugin calls :func:`lightcheck.fit.diagnose`, as ``compare --diagnose`` does)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from conftest import INNER_PYTEST

pytest_plugins = ("pytester",)

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"


@pytest.fixture
def project(pytester, monkeypatch):
    """A scene folder with the example's shader lit with a quarter of its shininess and 1.6 Kd,
    and thresholds it cannot meet."""
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(pytester.path / "cache"))
    folder = pytester.mkdir("myscenes")
    shutil.copy(EXAMPLES / "blinn_phong.vert", folder / "blinn_phong.vert")
    frag = (EXAMPLES / "blinn_phong.frag").read_text()
    assert "material_shininess);" in frag and "material_kd * diffuse" in frag
    frag = frag.replace("material_shininess);", "material_shininess * 0.25);")
    (folder / "blinn_phong.frag").write_text(
        frag.replace("material_kd * diffuse", "1.6 * material_kd * diffuse")
    )
    text = (EXAMPLES / "ellipsoid.toml").read_text()
    assert "resolution = [96, 72]" in text and "ssim = 0.95 " in text
    text = text.replace("resolution = [96, 72]", "resolution = [48, 36]").replace("spp = 16", "spp = 4")
    (folder / "ellipsoid.toml").write_text(text.replace("ssim = 0.95 ", "ssim = 0.999 "))
    return pytester


def run(pytester, *args):
    return pytester.runpytest_subprocess(
        *INNER_PYTEST, "--lightcheck-scenes", "myscenes", "--lightcheck-renderer", "glsl", *args
    )


@pytest.mark.slow
def test_the_failure_text_has_the_diagnosis_with_the_option_only(project):
    result = run(project, "--lightcheck-diagnose")
    result.assert_outcomes(failed=1)
    out = result.stdout.str()
    assert "note: diagnosis of the image under test: clay: shininess looks like" in out, out
    assert "(scene: 20)" in out
    assert re.search(r"clay: kd looks 1\.[5-7]x too bright", out), out
    plain = run(project)  # without the option: no fit, no diagnosis
    plain.assert_outcomes(failed=1)
    assert "note: diagnosis" not in plain.stdout.str()
