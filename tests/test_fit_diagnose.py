"""``compare --diagnose`` (lightcheck.fit.diagnose): a shader with a wrong uniform is named."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from lightcheck import glsl, scenes
from lightcheck.cli import main
from lightcheck.runs import fit

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"


@pytest.fixture
def wrong_shininess(tmp_path):
    """The example's student shader, but lit with a quarter of its shininess uniform and 1.6 Kd."""
    for name in ("ellipsoid.toml", "blinn_phong.vert"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    frag = (EXAMPLES / "blinn_phong.frag").read_text()
    assert "material_shininess);" in frag and "material_kd * diffuse" in frag
    frag = frag.replace("material_shininess);", "material_shininess * 0.25);")
    (tmp_path / "blinn_phong.frag").write_text(
        frag.replace("material_kd * diffuse", "1.6 * material_kd * diffuse")
    )
    text = (tmp_path / "ellipsoid.toml").read_text().replace("resolution = [96, 72]", "resolution = [48, 36]")
    (tmp_path / "ellipsoid.toml").write_text(text.replace("spp = 16", "spp = 4"))
    return tmp_path / "ellipsoid.toml"


def test_diagnose_names_the_wrong_shininess_and_kd(wrong_shininess):
    scene = scenes.load(wrong_shininess)
    image = glsl.Renderer(scene).render()
    d = fit.diagnose(scene, image)
    s = d.fit.parameters["material.clay.shininess"]["fitted"]
    assert s == pytest.approx(5.0, rel=0.15)
    kd = d.fit.parameters["material.clay.kd"]
    assert [f / g for f, g in zip(kd["fitted"], kd["given"])] == pytest.approx([1.6, 1.6, 1.6], rel=0.05)
    text = "\n".join(d.lines)
    assert "shininess looks like" in text and "(scene: 20)" in text
    assert re.search(r"kd looks 1\.[5-7]x too bright", text) and "ka looks" not in text


def test_diagnose_finds_nothing_in_the_right_shader(wrong_shininess):
    scene = scenes.load(wrong_shininess)
    image = glsl.Renderer(
        scene, shaders=(EXAMPLES / "blinn_phong.vert", EXAMPLES / "blinn_phong.frag")
    ).render()
    d = fit.diagnose(scene, image)
    assert d.lines[0].startswith("no material parameter looks far"), d.lines


def test_compare_diagnose_prints_it_when_the_image_fails(wrong_shininess, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    assert (
        main(
            [
                "compare",
                str(wrong_shininess),
                "--renderer",
                "glsl",
                "--diagnose",
                "--set",
                "expect.ssim=0.999",
            ]
        )
        == 1
    )
    out = capsys.readouterr().out
    assert "diagnosis" in out and "shininess looks like" in out
