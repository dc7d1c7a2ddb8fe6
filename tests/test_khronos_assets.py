"""Real glTF assets that nobody on the project wrote (tests/fixtures/khronos, Khronos' sample set)
import, render and compare through the command line, their cameras, textures and materials as the
files say, and the physical preset matches the reference on them (delta lights: float rounding)."""

from __future__ import annotations

import json
import math
import shutil
import tomllib
from pathlib import Path

import pytest

from lightcheck.cli import main

KHRONOS = Path(__file__).resolve().parent / "fixtures" / "khronos"


@pytest.fixture
def assets(tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    for path in KHRONOS.glob("*.gltf"):
        shutil.copy(path, tmp_path / path.name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_cameras_comes_through_as_the_file_says(assets, capsys):
    assert main(["import", "Cameras.gltf", "--out", "cam.toml"]) == 0
    scene = tomllib.loads((assets / "cam.toml").read_text())
    camera = scene["camera"]
    assert camera["eye"] == [0.5, 0.5, 3.0]  # the first camera's node, looking down -Z
    assert camera["target"] == [0.5, 0.5, 2.0]
    assert camera["fov"] == pytest.approx(math.degrees(0.7))  # yfov in radians
    assert camera["resolution"][0] == camera["resolution"][1]  # aspectRatio 1
    assert main(["check", "cam.toml"]) == 0


def test_box_textured_keeps_its_texture_and_coordinates(assets, capsys):
    assert main(["import", "BoxTextured.gltf", "--out", "box.toml"]) == 0
    scene = tomllib.loads((assets / "box.toml").read_text())
    (material,) = scene["materials"].values()
    assert material["model"] == "gltf" and material["metallic"] == 0.0
    assert material["roughness"] == 1.0  # the spec's default: the file gives none
    texture = assets / material["base_color_texture"]
    from PIL import Image

    with Image.open(texture) as image:
        assert image.size == (256, 256)  # the embedded PNG, written beside the meshes
    mesh = (assets / scene["objects"][0]["file"]).read_bytes()
    assert b"property float u" in mesh and b"element vertex 24" in mesh  # TEXCOORD_0 kept


@pytest.mark.parametrize("asset", ["Cameras.gltf", "BoxTextured.gltf"])
def test_physical_matches_the_reference_on_a_real_asset(assets, capsys, asset):
    """The null test on an asset as given (its default key light is a delta light)."""
    assert main(["compare", asset, "--preset", "physical", "--resolution", "48x36", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    covered = out["metrics"]
    assert covered["over"] == "covered"
    assert covered["coverage"] > 0.05  # the camera sees the asset
    assert covered["ssim"] > 0.9999 and covered["psnr"] > 100
    assert main(["compare", asset, "--preset", "classic", "--resolution", "48x36", "--json"]) == 0
    classic = json.loads(capsys.readouterr().out)["metrics"]
    assert classic["psnr"] < 60  # the lecture's model is measurably not the physics
