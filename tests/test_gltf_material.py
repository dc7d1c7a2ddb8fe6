"""The ``gltf`` material (docs/scene-format.md, "gltf materials"): its keys, defaults, ranges and
the documented mapping to the lecture's model (``GltfMaterial.classic``)."""

from __future__ import annotations

import math
import re

import pytest

from lightcheck import scenes
from lightcheck.scenes import schema

BASE = """
title = "gltf"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [16, 12]
[materials.cu]
model = "gltf"
base_color = [0.95, 0.64, 0.54]
{extra}
[[objects]]
shape = "sphere"
material = "cu"
"""


def load(extra=""):
    return scenes.loads(BASE.format(extra=extra), name="g.toml")


def test_defaults():
    m = load().materials["cu"]
    assert isinstance(m, schema.GltfMaterial)
    assert (m.metallic, m.roughness, m.ior) == (0.0, 0.5, 1.5)
    assert m.alpha == 0.25
    assert m.f0_dielectric == pytest.approx(0.04)


def test_phong_materials_unchanged():
    m = scenes.loads(
        BASE.format(extra="").replace(
            'model = "gltf"\nbase_color = [0.95, 0.64, 0.54]', "kd = [0.5, 0.5, 0.5]"
        ),
        name="p.toml",
    )
    assert isinstance(m.materials["cu"], schema.Material) and m.materials["cu"].model == "phong"


@pytest.mark.parametrize(
    "extra,key,rule",
    [
        ("metallic = 1.5", "materials.cu.metallic", "less than or equal to 1"),
        ("metallic = -0.1", "materials.cu.metallic", "greater than or equal to 0"),
        ("roughness = nan", "materials.cu.roughness", "finite"),
        ("roughness = inf", "materials.cu.roughness", "finite"),
        ("ior = 0.5", "materials.cu.ior", "greater than or equal to 1"),
        ("ior = 1e9", "materials.cu.ior", "less than or equal to 100"),
        ('metallic = "1"', "materials.cu.metallic", "got a string"),
        ("metalic = 1.0", "materials.cu.metalic", "did you mean 'metallic'"),
        ("kd = [0.5, 0.5, 0.5]", "materials.cu.kd", "unknown key"),
    ],
)
def test_bad_values_one_line(extra, key, rule):
    with pytest.raises(scenes.SceneError) as err:
        load(extra)
    line = str(err.value)
    assert "\n" not in line and re.match(rf"g\.toml:\d+:\d+: {re.escape(key)}: ", line), line
    assert rule in line, line


def test_bad_base_color():
    text = BASE.format(extra="").replace("[0.95, 0.64, 0.54]", "[1.2, 0.5, 0.5]")
    with pytest.raises(
        scenes.SceneError, match=r"^g\.toml:\d+:\d+: materials\.cu\.base_color: each component"
    ):
        scenes.loads(text, name="g.toml")


def test_missing_base_color():
    text = BASE.format(extra="").replace("base_color = [0.95, 0.64, 0.54]", "")
    with pytest.raises(scenes.SceneError, match=r"materials\.cu\.base_color: required key is missing"):
        scenes.loads(text, name="g.toml")


def test_cli_check_exit_2(tmp_path, capfd):
    """In this process (``main``: the message, not the process, is under test)."""
    from lightcheck.cli import main

    path = tmp_path / "bad.toml"
    path.write_text(BASE.format(extra="roughness = 2.0"))
    assert main(["check", str(path)]) == 2
    err = capfd.readouterr().err
    assert err.strip().count("\n") == 0 and "materials.cu.roughness" in err, err


@pytest.mark.parametrize("metallic,roughness", [(0.0, 0.5), (1.0, 0.3), (0.4, 1.0), (0.0, 0.0)])
def test_classic_mapping(metallic, roughness):
    m = load(f"metallic = {metallic}\nroughness = {roughness}").materials["cu"]
    c = m.classic()
    f0d = 0.04
    alpha = max(roughness**2, schema.MIN_ALPHA)
    for b, kd, ks, ka in zip(m.base_color, c.kd, c.ks, c.ka):
        assert kd == pytest.approx(b * (1 - metallic) * (1 - f0d))
        assert ks == pytest.approx(f0d + (b - f0d) * metallic)
        assert ka == kd
    assert c.model == "blinn-phong"
    assert c.shininess == pytest.approx(max(2 / alpha**2 - 2, 0.0))
    assert math.isfinite(c.shininess) and c.shininess <= schema.MAX_SHININESS
    # the loaders' mistake: r taken for alpha
    wrong = m.classic(roughness_as_alpha=True)
    assert wrong.shininess == pytest.approx(max(2 / max(roughness, schema.MIN_ALPHA) ** 2 - 2, 0.0))
    if 0 < roughness < 1:
        assert wrong.shininess < c.shininess
    # code written for Phong materials reads the mapping
    assert (m.kd, m.ks, m.shininess, m.ambient_reflectance) == (c.kd, c.ks, c.shininess, c.ka)
    assert not m.albedo_exceeds_one


def test_roughness_zero_clamped():
    m = load("roughness = 0.0").materials["cu"]
    assert m.alpha == schema.MIN_ALPHA > 0
