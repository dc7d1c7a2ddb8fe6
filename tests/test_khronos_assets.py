"""Real glTF assets that nobody on the project wrote (tests/fixtures/khronos, Khronos' sample set)
import, render and compare through the command line, their cameras, textures and materials as the
files say, and the physical preset matches the reference on them (delta lights: float rounding)."""

from __future__ import annotations

import html
import json
import math
import re
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest

from lightcheck.cli import main
from testkit.khronos_buffers import directional_light_bin

KHRONOS = Path(__file__).resolve().parent / "fixtures" / "khronos"


@pytest.fixture
def assets(tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    for path in KHRONOS.iterdir():
        if path.suffix in (".gltf", ".glb", ".obj", ".mtl"):
            shutil.copy(path, tmp_path / path.name)
    # DirectionalLight's external buffer is rebuilt, not committed (tests/fixtures/khronos/README.md)
    (tmp_path / "DirectionalLight.bin").write_bytes(directional_light_bin(KHRONOS / "DirectionalLight.gltf"))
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


def _covered(capsys, *args) -> dict:
    assert main(["compare", *args, "--resolution", "48x36", "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)["metrics"]
    assert metrics["over"] == "covered"  # the headline: over the covered pixels
    return metrics


@pytest.mark.parametrize(
    "asset",
    ["Cameras.gltf", "BoxTextured.gltf", "BoxInterleaved.glb", "LightsSpot.gltf", "CornellBox-Original.obj"],
)
def test_physical_matches_the_reference_on_a_real_asset(assets, capsys, asset):
    """The null test on an asset as given (its lights, or the default key light, are delta
    lights). The Cornell box shadows itself: the physical preset has no shadow rays (neither
    preset has; docs/physics.md), so there it is measured with and without them."""
    shadows = ["--set", "local.shadows=true"] if asset.endswith(".obj") else []
    covered = _covered(capsys, asset, "--preset", "physical", *shadows)
    assert covered["coverage"] > 0.05  # the camera sees the asset
    assert covered["ssim"] > 0.9999 and covered["psnr"] > 100
    if shadows:  # without shadow rays the walls and boxes are lit where the reference's are not
        unshadowed = _covered(capsys, asset, "--preset", "physical")
        assert unshadowed["ssim"] < 0.9 and unshadowed["energy_ratio"] > 1.2
        return  # MTL materials are the lecture's Phong itself: no classic/physical gap to show
    classic = _covered(capsys, asset, "--preset", "classic")
    assert classic["psnr"] < 60  # the lecture's model is measurably not the physics


def _ply(path: Path):
    import trimesh

    mesh = trimesh.load(str(path), process=False)
    return np.asarray(mesh.vertices), np.asarray(mesh.vertex_normals)


def test_box_interleaved_glb_reads_its_interleaved_attributes(assets, capsys):
    """NORMAL at byte 0 and POSITION at byte 12 of one 24-byte stride: read the other way round,
    the box would span +-1 and its normals would not point out of it."""
    assert main(["import", "BoxInterleaved.glb", "--out", "box.toml"]) == 0
    scene = tomllib.loads((assets / "box.toml").read_text())
    (material,) = scene["materials"].values()
    assert material["base_color"] == pytest.approx([0.8, 0.0, 0.0])  # the file's red
    positions, normals = _ply(assets / scene["objects"][0]["file"])
    assert len(positions) == 24
    assert np.abs(positions).max() == pytest.approx(0.5)  # the box's half size, not the normals'
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    # each face's normal points away from the centre: the node matrix turned both alike
    assert (np.einsum("ij,ij->i", positions, normals) > 0.49).all()


def test_lights_spot_comes_through_as_the_file_says(assets, capsys):
    assert main(["import", "LightsSpot.gltf", "--out", "spot.toml"]) == 0
    err = capsys.readouterr().err
    assert "light range" in err and "spot cone" in err  # SpotBlue's range, the profile note
    scene = tomllib.loads((assets / "spot.toml").read_text())
    lights = scene["lights"]
    assert [light["type"] for light in lights] == ["spot"] * 3
    assert [light["color"] for light in lights] == [[450.0, 0, 0], [0, 450.0, 0], [0, 0, 450.0]]
    for light in lights:  # each node's -Z, rotated to point down at the plane
        assert light["cutoff"] == pytest.approx(30.0, abs=1e-4)  # outerConeAngle 0.5236 rad
        assert light["beam"] == pytest.approx(18.0, abs=1e-4)  # innerConeAngle 0.3142 rad
        d = np.subtract(light["target"], light["position"])
        assert d == pytest.approx([0.0, -1.0, 0.0], abs=1e-6)
    assert lights[1]["position"] == pytest.approx([-1.0, 5.0, -1.7320508])
    assert main(["check", "spot.toml"]) == 0


def test_cornell_box_obj_keeps_its_mtl_materials(assets, capsys):
    assert main(["import", "CornellBox-Original.obj", "--out", "cornell.toml"]) == 0
    err = capsys.readouterr().err
    assert "Ke (emission)" in err and "Ni" in err  # the light's Ke, the walls' Ni: listed
    scene = tomllib.loads((assets / "cornell.toml").read_text())
    materials = scene["materials"]
    assert set(materials) == {
        "floor",
        "ceiling",
        "backWall",
        "rightWall",
        "leftWall",
        "shortBox",
        "tallBox",
        "light",
    }
    assert materials["leftWall"] == {
        "model": "phong",
        "kd": [0.63, 0.065, 0.05],
        "ks": [0.0, 0.0, 0.0],
        "shininess": 10.0,
        "ka": [0.63, 0.065, 0.05],
    }
    assert materials["tallBox"]["kd"] == [0.0, 0.0, 0.0]
    assert materials["tallBox"]["ks"] == [0.725, 0.71, 0.68] and materials["tallBox"]["shininess"] == 200.0
    assert len(scene["objects"]) == 8
    # the short box's six quads, triangulated: 12 triangles over its own 24 vertices
    import trimesh

    (short,) = [o for o in scene["objects"] if o["material"] == "shortBox"]
    mesh = trimesh.load(str(assets / short["file"]), process=False)
    assert len(mesh.faces) == 12 and len(mesh.vertices) == 24


def test_report_cards_show_where_an_asset_came_from(assets, capsys):
    """The card says which file, which importer and what was ignored, as a line of its own (not
    only in the description), for an asset given as a scene and for one a TOML mesh names."""
    folder = assets / "lib"
    folder.mkdir()
    shutil.copy(assets / "LightsSpot.gltf", folder)
    shutil.copy(assets / "BoxInterleaved.glb", folder)
    (folder / "uses_box.toml").write_text(
        'title = "uses box"\n[camera]\neye = [2, 1.5, 3]\ntarget = [0, 0, 0]\nfov = 40\nresolution = [32, 24]\n'
        "[materials.unused]\nkd = [0.5, 0.5, 0.5]\n"
        '[[objects]]\nshape = "mesh"\nfile = "BoxInterleaved.glb"\n'
        '[[lights]]\ntype = "point"\nposition = [2, 3, 2]\ncolor = [5, 5, 5]\n'
    )
    out = assets / "report"
    args = ["report", str(folder / "LightsSpot.gltf"), str(folder / "uses_box.toml")]
    assert main([*args, "--out", str(out), "--resolution", "32x24", "--no-fit", "--quiet"]) == 0
    page = (out / "index.html").read_text()
    lines = {}
    for card in page.split('<article class="card')[1:]:  # each card: its title, its origin lines
        title = re.search(r"<h3>\s*([^<\s]+)", card).group(1)
        lines[title] = [html.unescape(x) for x in re.findall(r'<p class="origin">(.*?)</p>', card, re.S)]
    (spot,) = lines["LightsSpot"]
    assert spot.startswith("Asset: from LightsSpot.gltf, imported with pygltflib")
    assert "ignored: light range" in spot and "spot cone" in spot and "no camera" in spot
    (box,) = lines["uses"]
    assert (
        box
        == "Asset: meshes and materials from BoxInterleaved.glb, imported with pygltflib; ignored: nothing"
    )


def test_gltf_spot_profile_formula():
    """The rung's profile is KHR_lights_punctual's: t^2 with t linear in cos between the cones
    (beam = innerConeAngle, cutoff = outerConeAngle), against numpy at known angles."""
    import mitsuba as mi

    from lightcheck.localmodel.lights import SpotFalloff
    from lightcheck.runs import session

    session.ensure()
    inner, outer = 18.0, 30.0
    angles = np.array([0.0, 10.0, 17.9, 18.5, 22.0, 26.0, 29.5, 30.5, 60.0])
    cos = np.cos(np.radians(angles))
    got = np.array(SpotFalloff.of(outer, inner, gltf=True)(mi.Float(cos)))
    t = np.clip(
        (cos - np.cos(np.radians(outer))) / (np.cos(np.radians(inner)) - np.cos(np.radians(outer))), 0, 1
    )
    np.testing.assert_allclose(got, t * t, atol=2e-6)
    linear = np.array(SpotFalloff.of(outer, inner)(mi.Float(cos)))  # the scene's (Mitsuba's)
    ramp = (angles > inner) & (angles < outer)
    assert (got[ramp] < linear[ramp]).all()  # glTF's is dimmer all over the ramp
    assert np.array_equal(got[~ramp], linear[~ramp])  # and the same inside and outside


def test_ablation_ladder_measures_the_gltf_spot_profile(assets):
    """On spots imported from glTF the ladder has a rung with glTF's profile, measured like the
    others against the reference (which draws Mitsuba's); a TOML scene's spot has none."""
    from lightcheck import scenes
    from lightcheck.runs import ablate, compare, session

    session.ensure()
    scene = scenes.with_overrides(scenes.load(assets / "LightsSpot.gltf"), {"camera.resolution": [40, 30]})
    ref, meta = compare.scene_reference(scene)
    lad = ablate.ladder(scene, ref, repeats=1, hdr_flip=False, mistakes=False, leftover=False)
    rungs = {r.name: r for r in lad.rungs}
    rung, physical = rungs["glTF spot profile"], rungs["physical"]
    assert rung.config.spot == "gltf" and rung.switch.changes == {"spot": "gltf"}
    assert physical.metrics.headline.ssim > 0.9999  # the null test: Mitsuba's profile
    cost = rung.as_dict(lad.baseline)
    assert cost["ssim_cost"] > 0.01 and cost["flip_cost"] > 0.01  # the profile costs this
    assert rung.metrics.headline.energy_ratio < 1.0  # glTF's penumbra is dimmer
    # the same spots in a TOML scene (no glTF origin): the rung is left out, with its reason
    assert main(["import", "LightsSpot.gltf", "--out", "spot.toml"]) == 0
    toml = scenes.with_overrides(scenes.load(assets / "spot.toml"), {"camera.resolution": [40, 30]})
    lad = ablate.ladder(toml, ref, repeats=1, hdr_flip=False, mistakes=False, leftover=False)
    assert "glTF spot profile" not in {r.name for r in lad.rungs}
    assert ("glTF spot profile", "no spot light imported from glTF") in lad.left_out


def test_teaching_page_labels_a_rung_formula_that_is_not_classic():
    """The page prints each switch's formula as 'classic:' only where the switch sets the
    classic preset's value; glTF's spot profile is no part of the lecture."""
    from lightcheck.report import teaching

    labels = {a["name"]: a["rung_label"] for a in teaching.approximations([]) if not a["derived"]}
    assert labels["glTF spot profile"] == "rung" and labels["hard spot cone"] == "classic"


# Khronos' DirectionalLight (tests/fixtures/khronos, its buffer rebuilt by testkit.khronos_buffers):
# a yellowish sun on a node, a perspective camera, three dielectric spheres left to right
SUN = [0.9, 0.8, 0.1]
SPHERES_X = [-0.6, 0.0, 0.6]
ROUGHNESS = [0.0, 0.16, 0.33]


def test_directional_light_json_is_as_published():
    """The fixture's JSON is Khronos' file byte for byte (only its buffer is rebuilt), and the
    rebuilt buffer is as long as the file declares and ends where its last view does."""
    import hashlib

    gltf = KHRONOS / "DirectionalLight.gltf"
    digest = hashlib.sha256(gltf.read_bytes()).hexdigest()
    assert digest == "50f981ef18756e56ba39222f445b291e6fd842d52fed437ccb9dca9908f02d45"
    doc = json.loads(gltf.read_text())
    blob = directional_light_bin(gltf)
    last = doc["bufferViews"][-1]
    assert len(blob) == doc["buffers"][0]["byteLength"] == last["byteOffset"] + last["byteLength"]


def test_directional_light_comes_through_as_the_file_says(assets, capsys):
    """The sun along -Z of its node, its colour by the unit rule (intensity 1 lux), the camera's
    yfov, position and aspect ratio at the default height, each sphere's material and node."""
    from lightcheck.scenes import importers

    assert main(["import", "DirectionalLight.gltf", "--out", "sun.toml"]) == 0
    err = capsys.readouterr().err
    assert "DirectionalLight.gltf: imported with pygltflib" in err and "ignored" not in err
    scene = tomllib.loads((assets / "sun.toml").read_text())
    (light,) = scene["lights"]
    assert light["type"] == "directional"
    assert light["direction"] == pytest.approx([0.0, 0.0, -1.0], abs=1e-12)  # Sun_Orientation's -Z
    assert light["color"] == pytest.approx([c * 1.0 * importers.SCENE_PER_LUX for c in SUN])
    camera = scene["camera"]
    assert camera["eye"] == pytest.approx([0.0, 0.0, 2.0])  # the camera node's translation
    assert camera["target"] == pytest.approx([0.0, 0.0, 1.0])  # one unit along its -Z
    assert camera["up"] == pytest.approx([0.0, 1.0, 0.0])
    assert camera["fov"] == pytest.approx(math.degrees(0.65))  # yfov in radians
    assert camera["resolution"] == [round(importers.DEFAULT_HEIGHT * 1.777), importers.DEFAULT_HEIGHT]
    assert camera["resolution"] == [426, 240]
    declared = json.loads((assets / "DirectionalLight.gltf").read_text())["accessors"][0]
    assert len(scene["objects"]) == 3
    for obj, x, roughness in zip(scene["objects"], SPHERES_X, ROUGHNESS, strict=True):
        material = scene["materials"][obj["material"]]
        assert material == {
            "model": "gltf",
            "base_color": [0.6, 0.6, 0.6],
            "metallic": 0.0,
            "roughness": roughness,
        }
        positions, normals = _ply(assets / obj["file"])
        # the node's scale 3, then its translation: the accessor's bounds, moved
        assert positions.min(axis=0) == pytest.approx(np.multiply(declared["min"], 3) + [x, 0, 0], abs=1e-6)
        assert positions.max(axis=0) == pytest.approx(np.multiply(declared["max"], 3) + [x, 0, 0], abs=1e-6)
        assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
    assert main(["check", "sun.toml"]) == 0


def _one_ulp_of_n_dot_h(alpha: float) -> float:
    """How much GGX's D at its peak (n.h = 1) changes when n.h is one float32 ulp below 1:
    D ~ 1 / (1 - (n.h)^2 (1 - alpha^2))^2, whose denominator at the peak is alpha^2 alone."""
    a2 = alpha * alpha
    c = 1.0 - 2.0**-24
    return 1.0 - (a2 / (1.0 - c * c * (1.0 - a2))) ** 2


def test_physical_matches_the_reference_on_directional_light(assets):
    """The null test, per pixel, at the camera's aspect (128 x 72): rtol 1e-4, except in the
    highlights, where GGX turns the rounding of n.h into more. Roughness 0 is clamped to
    MIN_ALPHA = 0.045^2, where one float32 ulp of n.h changes D by 5.5%; each sphere's pixels
    are allowed 1e-4 plus that change at its own alpha. (So this asset is not in the 48 x 36
    parametrized null test: there one pixel of the mirror-like sphere differs by 0.18%.)"""
    from lightcheck import localmodel, scenes
    from lightcheck.runs import compare, session
    from lightcheck.scenes.schema import gltf_alpha

    session.ensure()
    width, height = 128, 72
    scene = scenes.with_overrides(
        scenes.load(assets / "DirectionalLight.gltf"), {"camera.resolution": [width, height]}
    )
    ref, _ = compare.scene_reference(scene)
    image, _ = compare.render_timed(scene, "local", localmodel.PRESETS["physical"], repeats=0)
    ref, image = np.asarray(ref)[..., :3], np.asarray(image)[..., :3]
    assert (ref > 0).any(axis=-1).mean() > 0.1 and ref.max() > 1.0  # lit spheres, bright highlights
    rel = (np.abs(image - ref) / np.maximum(ref, 1e-3)).max(axis=-1)
    sphere = np.arange(width) * 3 // width  # the spheres stand in thirds of the frame
    allowed = 1e-4 + np.array([_one_ulp_of_n_dot_h(gltf_alpha(r)) for r in ROUGHNESS])[sphere]
    assert (rel <= allowed[None, :]).all()
    assert (rel > 1e-4).sum() <= 4  # a highlight's few pixels
    classic = compare.render_timed(scene, "local", localmodel.PRESETS["classic"], repeats=0)[0]
    assert np.abs(np.asarray(classic)[..., :3] - ref).max() > 0.01  # the lecture's model is not the physics


@pytest.mark.parametrize("znear, zfar", [(1.9, 5.0), (0.3, 1.9)])
def test_camera_clipping_planes_that_clip_are_listed(assets, capsys, znear, zfar):
    """The scene's camera has no clipping planes: glTF's znear / zfar are listed as ignored
    where they would cut what the camera sees (the spheres' fronts are 1.78 from it, their
    silhouettes 2), and only there (the file's own 0.3 / 5: the first test)."""
    doc = json.loads((assets / "DirectionalLight.gltf").read_text())
    doc["cameras"][0]["perspective"].update(znear=znear, zfar=zfar)
    (assets / "clipped.gltf").write_text(json.dumps(doc))
    assert main(["import", "clipped.gltf", "--out", "clipped.toml"]) == 0
    assert "not supported (ignored): camera znear / zfar" in capsys.readouterr().err
    assert main(["--strict", "check", "clipped.gltf"]) == 2


def test_directional_light_through_the_command_line(assets, capsys):
    """import, check, render, compare and ablate on the asset, from a fresh folder."""
    small = ["--resolution", "32x18"]
    assert main(["import", "DirectionalLight.gltf", "--out", "sun.toml"]) == 0
    assert main(["check", "DirectionalLight.gltf"]) == 0
    assert main(["render", "DirectionalLight.gltf", *small, "--out", "sun.png"]) == 0
    from PIL import Image

    with Image.open(assets / "sun.png") as image:
        assert image.size == (32, 18)
    capsys.readouterr()
    assert main(["compare", "DirectionalLight.gltf", *small, "--preset", "physical", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["metrics"]["ssim"] > 0.9999
    assert main(["ablate", "DirectionalLight.gltf", *small, "--repeats", "1", "--json"]) == 0
    ladder = json.loads(capsys.readouterr().out)
    rungs = {r["name"]: r for r in ladder["rungs"]}
    assert rungs["physical"]["ssim"] > 0.9999 and rungs["classic"]["flip"] > 0.005
    assert {"name": "no attenuation", "reason": "no point, spot or area light"} in ladder["left_out"]
