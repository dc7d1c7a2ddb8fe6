"""Base-colour textures on ``gltf`` materials (docs/scene-format.md, "gltf materials"):
the texture shows in both renderers, they agree to float rounding under delta lights
(the null test), and each bad input is one line, exit 2."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from lightcheck import localmodel, reference, scenes
from lightcheck.cli import main
from lightcheck.figures import metrics
from lightcheck.scenes import SceneError

SCENE = """
title = "textured"
[camera]
eye = [0.0, 3.0, 0.001]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 40.0
resolution = [48, 48]
spp = 1
[materials.checker]
model = "gltf"
base_color = [1.0, 0.8, 0.6]
roughness = 0.6
{extra}
[[objects]]
shape = "{shape}"
material = "checker"
[[lights]]
type = "directional"
direction = [0.2, -1.0, 0.3]
color = [1.0, 1.0, 1.0]
[effects]
shadows = false
[local]
preset = "physical"
"""


def checker(path, n=4, size=64):
    """An n x n checkerboard PNG (sRGB 230 and 20) of size x size pixels."""
    i, j = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    on = ((i * n // size) + (j * n // size)) % 2 == 0
    rgb = np.where(on[..., None], np.uint8(230), np.uint8(20)) * np.ones(3, np.uint8)
    Image.fromarray(rgb.astype(np.uint8)).save(path)
    return on


def write(tmp_path, texture="tex/albedo.png", shape="plane", extra=None):
    text = SCENE.format(
        shape=shape, extra=extra if extra is not None else f'base_color_texture = "{texture}"'
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_checkerboard_shows_in_both_renderers_and_they_agree(tmp_path):
    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png")
    scene = scenes.load(write(tmp_path))
    local = localmodel.Renderer(scene).render()
    ref = reference.Renderer(scene).render()
    agree = metrics.agreement(local, ref, rtol=1e-4, atol=1e-6)
    assert agree["share_within"] >= 0.999, agree
    # the plane fills the middle of the frame: its squares alternate bright and dark
    lum = local.mean(axis=-1)
    centre = lum[8:40, 8:40]
    bright, dark = np.percentile(centre, 90), np.percentile(centre, 10)
    assert bright > 10 * dark > 0
    # an untextured plane of the same factor is uniform (the texture made the difference)
    flat = localmodel.Renderer(scenes.load(write(tmp_path, extra=""))).render().mean(axis=-1)
    assert np.percentile(flat[8:40, 8:40], 90) < 1.5 * np.percentile(flat[8:40, 8:40], 10)


PHONG = """
[materials.checker]
model = "{model}"
kd = [0.9, 0.7, 0.5]
ks = [0.05, 0.05, 0.05]
shininess = 30
base_color_texture = "tex/albedo.png"
"""


@pytest.mark.parametrize("model", ["phong", "blinn-phong"])
def test_phong_kd_texture_null_test(tmp_path, model):
    """A Phong material's base_color_texture multiplies kd (an MTL's map_Kd): local and
    reference agree to float rounding under a delta light, and the texture shows."""
    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png")
    text = SCENE.format(shape="plane", extra="").replace(
        '[materials.checker]\nmodel = "gltf"\nbase_color = [1.0, 0.8, 0.6]\nroughness = 0.6\n',
        PHONG.format(model=model).lstrip(),
    )
    assert 'model = "gltf"' not in text
    (tmp_path / "s.toml").write_text(text)
    scene = scenes.load(tmp_path / "s.toml")
    local = localmodel.Renderer(scene).render()
    ref = reference.Renderer(scene).render()
    agree = metrics.agreement(local, ref, rtol=1e-4, atol=1e-6)
    assert agree["share_within"] >= 0.999, agree
    # the squares show: against the same plane untextured, the bright ones keep most of kd
    # (texel 0.79), the dark ones little (0.007) beside the untextured highlight
    (tmp_path / "s.toml").write_text(text.replace('base_color_texture = "tex/albedo.png"\n', ""))
    plain = localmodel.Renderer(scenes.load(tmp_path / "s.toml")).render()
    ratio = (local.mean(axis=-1) / plain.mean(axis=-1))[8:40, 8:40]
    assert np.percentile(ratio, 90) > 3 * np.percentile(ratio, 10) > 0


def test_texture_orientation_first_row_at_minus_z(tmp_path):
    """v = 0 (the image's top row) lies at z = -1 on the plane (meshes.plane)."""
    (tmp_path / "tex").mkdir()
    rgb = np.zeros((8, 8, 3), np.uint8)
    rgb[:4, :, 0] = 255  # top half red
    rgb[4:, :, 2] = 255  # bottom half blue
    Image.fromarray(rgb).save(tmp_path / "tex" / "albedo.png")
    scene = scenes.load(write(tmp_path))
    o = np.array([[0.0, 3.0, -0.5], [0.0, 3.0, 0.5]])
    d = np.array([[0.0, -1.0, 0.0], [0.0, -1.0, 0.0]])
    for renderer in (localmodel.Renderer(scene), reference.Renderer(scene)):
        c = np.asarray(renderer.shade_rays(o, d))
        c = c if c.shape == (2, 3) else c.T
        assert c[0, 0] > 10 * c[0, 2] and c[1, 2] > 10 * c[1, 0], (type(renderer), c)


def test_cube_has_texture_coordinates(tmp_path):
    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png")
    scene = scenes.load(write(tmp_path, shape="cube"))
    local = localmodel.Renderer(scene).render()
    ref = reference.Renderer(scene).render()
    assert metrics.agreement(local, ref)["share_within"] >= 0.999


def _refused(path) -> str:
    with pytest.raises(SceneError) as err:
        scenes.load(path)
    line = str(err.value)
    assert "\n" not in line
    return line


def test_missing_texture(tmp_path):
    line = _refused(write(tmp_path))
    assert "materials.checker.base_color_texture" in line and "no such file" in line
    assert "tex/albedo.png" in line


def test_not_an_image(tmp_path):
    (tmp_path / "tex").mkdir()
    (tmp_path / "tex" / "albedo.png").write_text("not a png\n")
    line = _refused(write(tmp_path))
    assert "materials.checker.base_color_texture" in line and "albedo.png" in line
    assert "not an image" in line


def test_too_large_and_allow_large(tmp_path, monkeypatch):
    from lightcheck.scenes import limits

    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png", size=64)
    monkeypatch.setattr(limits, "DEFAULT", limits.Limits(texture_pixels=32 * 32))
    line = _refused(write(tmp_path))
    assert "materials.checker.base_color_texture" in line and "64 x 64" in line
    assert "--allow-large" in line
    with limits.allowing():
        scenes.load(write(tmp_path))


def test_outside_the_scene_folder(tmp_path):
    inner = tmp_path / "scene"
    inner.mkdir()
    checker(tmp_path / "albedo.png")
    line = _refused(write(inner, texture="../albedo.png"))
    assert "materials.checker.base_color_texture" in line and "outside the scene's folder" in line


def test_shape_without_texture_coordinates(tmp_path):
    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png")
    line = _refused(write(tmp_path, shape="sphere"))
    assert "objects[0].shape" in line and "no texture coordinates" in line


def test_mesh_file_without_texture_coordinates(tmp_path):
    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png")
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 0 -1\nf 1 2 3\n")
    path = write(tmp_path)
    path.write_text(path.read_text().replace('shape = "plane"', 'shape = "mesh"\nfile = "tri.obj"'))
    line = _refused(path)
    assert "objects[0].file: tri.obj has no texture coordinates" in line
    # with vt lines it loads, and renders (Mitsuba flips an .obj's v: docs/scene-format.md)
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 0 -1\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    assert localmodel.Renderer(scenes.load(path)).render().max() > 0


def test_cli_one_line_exit_2(tmp_path, capfd):
    """In this process (``main``: the message, not the process, is under test; the process's
    own exit 2 in one line is tests/test_mesh_files.py's, a ``render`` in a subprocess)."""
    path = write(tmp_path)
    assert main(["render", str(path), "--out", str(tmp_path / "x.png")]) == 2
    err = capfd.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "base_color_texture" in err and not (tmp_path / "x.png").exists()


# --- glTF assets with a baseColorTexture (scenes/importers.py) ----------------------------------


def _png_bytes(tmp_path) -> bytes:
    checker(tmp_path / "c.png", n=4, size=32)
    return (tmp_path / "c.png").read_bytes()


def _textured_quad(tmp_path, how: str):
    """A quad facing +z, TEXCOORD_0 over [0, 2] (the texture repeats twice), a checkerboard in
    the way ``how`` says: "view" (a bufferView, .glb), "data" (a data URI), "file" (beside it)."""
    from asset_helpers import textured_quad

    return textured_quad(
        tmp_path / "quad.gltf",
        _png_bytes(tmp_path),
        material={
            "name": "board",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.9, 0.8, 0.7, 1],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.5,
            },
        },
        slot="baseColorTexture",
        lights=[
            ({"type": "point", "intensity": 8.0}, {"translation": [0.4, 0.6, 2.5]}),
            ({"type": "directional", "intensity": 1.0}, {}),
        ],
        repeat=2.0,
        how=how,
    )


@pytest.mark.parametrize("how", ["view", "data", "file"])
def test_imported_texture_null_test_under_delta_lights(tmp_path, how):
    from lightcheck.scenes import importers

    path = _textured_quad(tmp_path, how)
    imp = importers.import_asset(path)
    assert not any("Texture" in u for u in imp.unsupported), imp.unsupported
    scene = scenes.with_overrides(
        scenes.load(path),
        {
            "local.preset": "physical",
            "effects.shadows": False,
            "camera.resolution": [48, 48],
            "camera.spp": 1,
        },
    )
    (material,) = scene.materials.values()
    assert material.base_color_texture is not None
    local = localmodel.Renderer(scene).render()
    ref = reference.Renderer(scene).render()
    agree = metrics.agreement(local, ref, rtol=1e-4, atol=1e-6)
    assert agree["share_within"] >= 0.999, agree
    # repeat: TEXCOORD_0 over [0, 2] shows the 4 x 4 board twice across: 8 squares per row
    row = local[24, 6:42].mean(axis=-1)
    on = row > np.median(row)
    assert 6 <= np.count_nonzero(on[1:] != on[:-1]) <= 9


def test_import_writes_the_image_beside_the_meshes(tmp_path, capsys):
    from lightcheck.cli import main

    path = _textured_quad(tmp_path, "view")
    out = tmp_path / "out" / "quad.toml"
    out.parent.mkdir()
    assert main(["import", str(path), "--out", str(out)]) == 0
    text = out.read_text()
    assert 'base_color_texture = "quad_meshes/board_base_color.png"' in text
    assert (out.parent / "quad_meshes" / "board_base_color.png").is_file()
    scene = scenes.load(out)
    assert scene.materials["board"].base_color_texture.endswith("board_base_color.png")


def test_glsl_refuses_a_textured_scene_in_one_line(tmp_path):
    from lightcheck import glsl

    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png")
    scene = scenes.load(write(tmp_path))
    with pytest.raises(
        SceneError,
        match=r"materials.checker.base_color_texture: the GLSL renderer "
        r"does not sample textures yet",
    ):
        glsl.Renderer(scene)


@pytest.mark.parametrize("shading", ["flat", "gouraud"])
def test_flat_and_gouraud_modulate_per_pixel(tmp_path, shading):
    """Flat and Gouraud light with the constant factor, then each pixel's colour is multiplied
    by its texel (GL_MODULATE): the textured image is the untextured one times the texture,
    whose two linear values are sRGB 230 and 20 -> 0.79 and 0.0070."""
    from lightcheck.scenes import textures
    from local_helpers import physical

    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png", n=2, size=16)
    scene = scenes.load(write(tmp_path))
    textured = localmodel.Renderer(scene, config=physical(shading=shading)).render()
    plain = localmodel.Renderer(
        scenes.load(write(tmp_path, extra="")), config=physical(shading=shading)
    ).render()
    lit = plain[8:40, 8:40] > 1e-3
    ratio = textured[8:40, 8:40][lit] / plain[8:40, 8:40][lit]
    bright, dark = textures.linear(tmp_path / "tex" / "albedo.png")[[0, 0], [0, 8], 0]
    assert np.isclose(np.percentile(ratio, 95), bright, rtol=1e-3)
    assert np.isclose(np.percentile(ratio, 5), dark, rtol=1e-2)


def test_cache_keys_follow_the_texture_content(tmp_path):
    """The reference cache and the measurement cache key on the image's content, not its path."""
    from lightcheck.reference import cache
    from lightcheck.report import cards_cache

    (tmp_path / "tex").mkdir()
    checker(tmp_path / "tex" / "albedo.png", n=4)
    path = write(tmp_path)
    before = (cache.canonical(scenes.load(path)), cards_cache.scene_content(scenes.load(path)))
    assert "sha256" in before[0]["materials"]["checker"]["base_color_texture"]
    checker(tmp_path / "tex" / "albedo.png", n=2)
    after = (cache.canonical(scenes.load(path)), cards_cache.scene_content(scenes.load(path)))
    assert before[0] != after[0] and before[1] != after[1]
