"""Metallic-roughness textures on ``gltf`` materials (docs/scene-format.md, "gltf materials"):
roughness x G and metallic x B per texel in both renderers, agreeing to float rounding under
delta lights (the null test), read from a glTF's metallicRoughnessTexture, and each bad input
one line, exit 2."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from lightcheck import localmodel, reference, scenes
from lightcheck.cli import main
from lightcheck.figures import metrics
from lightcheck.scenes import SceneError

SCENE = """
title = "metallic-roughness"
[camera]
eye = [0.0, 3.0, 0.001]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 40.0
resolution = [48, 48]
spp = 1
[materials.mr]
model = "gltf"
base_color = [0.9, 0.6, 0.3]
metallic = 1.0
roughness = 0.9
{extra}
[[objects]]
shape = "{shape}"
material = "mr"
[[lights]]
type = "point"
position = [0.3, 1.2, 0.2]
color = [1.5, 1.5, 1.5]
[[lights]]
type = "directional"
direction = [0.2, -1.0, 0.3]
color = [0.6, 0.6, 0.6]
[effects]
shadows = false
{ambient}
[local]
preset = "physical"
"""


def mr_png(path, size=4):
    """A size x size linear PNG: R noise (unused), G (roughness) rising along the columns from
    0.4 to 1, B (metallic) alternating 0 / 1 by row."""
    j = np.arange(size)
    rgb = np.zeros((size, size, 3), np.uint8)
    rgb[..., 0] = 77
    rgb[..., 1] = np.round(255 * (0.4 + 0.6 * j / (size - 1)))[None, :]
    rgb[..., 2] = np.where(j % 2 == 0, 255, 0)[:, None]
    Image.fromarray(rgb).save(path)
    return path.read_bytes()


def write(tmp_path, texture="tex/mr.png", shape="plane", extra=None, ambient=""):
    text = SCENE.format(
        shape=shape,
        extra=extra if extra is not None else f'metallic_roughness_texture = "{texture}"',
        ambient=ambient,
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def _textured(tmp_path, **kw):
    (tmp_path / "tex").mkdir(exist_ok=True)
    mr_png(tmp_path / "tex" / "mr.png")
    return write(tmp_path, **kw)


def test_null_test_under_delta_lights_and_the_texture_shows(tmp_path):
    scene = scenes.load(_textured(tmp_path))
    material = scene.materials["mr"]
    assert material.metallic_roughness_texture.endswith("mr.png")
    local = localmodel.Renderer(scene).render()
    ref = reference.Renderer(scene).render()
    agree = metrics.agreement(local, ref, rtol=1e-4, atol=1e-6)
    assert agree["share_within"] >= 0.999, agree
    # against the same plane untextured (roughness 0.9, all metal) the texture changes the
    # image: dielectric rows get a diffuse part, smooth columns a sharper highlight
    plain = localmodel.Renderer(scenes.load(write(tmp_path, extra=""))).render()
    ratio = (local.mean(axis=-1) + 1e-6) / (plain.mean(axis=-1) + 1e-6)
    centre = ratio[8:40, 8:40]
    assert np.percentile(centre, 90) > 1.5 * np.percentile(centre, 10), np.percentile(centre, [10, 90])


def test_g_is_roughness_and_b_is_metallic(tmp_path):
    """A uniform texture (G = 0.5, B = 0) renders as the factors times those: roughness 0.45,
    metallic 0, in both renderers, to float rounding (the channels are the ones glTF says)."""
    (tmp_path / "tex").mkdir()
    rgb = np.zeros((2, 2, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 255, 128, 0
    Image.fromarray(rgb).save(tmp_path / "tex" / "mr.png")
    textured = scenes.load(write(tmp_path))
    g = 128 / 255
    path = write(tmp_path, extra="").read_text().replace("metallic = 1.0", "metallic = 0.0")
    path = path.replace("roughness = 0.9", f"roughness = {0.9 * g!r}")
    (tmp_path / "u.toml").write_text(path)
    same = scenes.load(tmp_path / "u.toml")
    for renderer in (localmodel.Renderer, reference.Renderer):
        a, b = renderer(textured).render(), renderer(same).render()
        assert metrics.agreement(a, b, rtol=1e-4, atol=1e-6)["share_within"] >= 0.999


def test_untextured_kernels_trace_no_texture_code(tmp_path):
    from lightcheck.localmodel import traced

    scene = scenes.load(write(tmp_path, extra=""))
    spec = traced.of(scene, localmodel.config.resolve(scene.local))
    assert spec.mr_textures == () and not spec.uv_textured


@pytest.mark.parametrize("what", ["gouraud", "classic"])
def test_vertex_lighting_and_the_mapping_use_the_factors(tmp_path, what):
    """Gouraud shading and the classic preset's Blinn-Phong mapping light with the factors
    (documented): the image is the untextured material's, bit for bit."""
    from lightcheck.localmodel import config as config_module
    from local_helpers import physical

    config = physical(shading="gouraud") if what == "gouraud" else config_module.PRESETS["classic"]
    textured = localmodel.Renderer(scenes.load(_textured(tmp_path)), config=config).render()
    plain = localmodel.Renderer(scenes.load(write(tmp_path, extra="")), config=config).render()
    assert np.array_equal(textured, plain) and plain.max() > 0


def test_glsl_refuses_in_one_line(tmp_path):
    from lightcheck import glsl

    scene = scenes.load(_textured(tmp_path))
    with pytest.raises(SceneError, match=r"materials\.mr\.metallic_roughness_texture: the GLSL renderer"):
        glsl.Renderer(scene)


# --- bad inputs ------------------------------------------------------------------------------


def _refused(path) -> str:
    with pytest.raises(SceneError) as err:
        scenes.load(path)
    line = str(err.value)
    assert "\n" not in line and "materials.mr.metallic_roughness_texture" in line, line
    return line


def test_missing(tmp_path):
    line = _refused(write(tmp_path))
    assert "no such file" in line and "tex/mr.png" in line


def test_not_an_image(tmp_path):
    (tmp_path / "tex").mkdir()
    (tmp_path / "tex" / "mr.png").write_text("not a png\n")
    assert "not an image" in _refused(write(tmp_path))


def test_too_large(tmp_path, monkeypatch):
    from lightcheck.scenes import limits

    (tmp_path / "tex").mkdir()
    mr_png(tmp_path / "tex" / "mr.png", size=64)
    monkeypatch.setattr(limits, "DEFAULT", limits.Limits(texture_pixels=32 * 32))
    line = _refused(write(tmp_path))
    assert "64 x 64" in line and "--allow-large" in line


def test_outside_the_scene_folder(tmp_path):
    inner = tmp_path / "scene"
    inner.mkdir()
    mr_png(tmp_path / "mr.png")
    assert "outside the scene's folder" in _refused(write(inner, texture="../mr.png"))


def test_shape_without_texture_coordinates(tmp_path):
    with pytest.raises(SceneError, match=r"objects\[0\]\.shape: .*metallic_roughness_texture"):
        scenes.load(_textured(tmp_path, shape="sphere"))


def test_cli_one_line_exit_2(tmp_path, capfd):
    """In this process (``main``: the message, not the process, is under test; the process's
    own exit 2 in one line is tests/test_mesh_files.py's, a ``render`` in a subprocess)."""
    path = write(tmp_path)
    out = tmp_path / "x.png"
    assert main(["render", str(path), "--out", str(out)]) == 2
    err = capfd.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "metallic_roughness_texture" in err and not out.exists()


# --- a glTF's metallicRoughnessTexture (scenes/importers.py) -----------------------------------


def _quad(tmp_path):
    """A quad facing +z with TEXCOORD_0, a 4 x 4 metallicRoughnessTexture as a data URI."""
    from asset_helpers import textured_quad

    return textured_quad(
        tmp_path / "quad.gltf",
        mr_png(tmp_path / "mr.png"),
        material={
            "name": "rough",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.9, 0.8, 0.7, 1],
                "metallicFactor": 0.8,
                "roughnessFactor": 0.7,
            },
        },
        slot="metallicRoughnessTexture",
        lights=[({"type": "point", "intensity": 8.0}, {"translation": [0.4, 0.6, 1.5]})],
    )


def test_import_reads_the_texture_and_renders_it(tmp_path):
    from lightcheck.scenes import importers

    path = _quad(tmp_path)
    imp = importers.import_asset(path)
    assert not any("metallicRoughness" in u for u in imp.unsupported), imp.unsupported
    (table,) = imp.data["materials"].values()
    assert table["metallic_roughness_texture"] == "rough_metallic_roughness.png"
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
    assert material.metallic == pytest.approx(0.8) and material.roughness == pytest.approx(0.7)
    assert np.array_equal(
        scenes.textures.data(material.metallic_roughness_texture),
        np.asarray(Image.open(tmp_path / "mr.png").convert("RGB"), np.float32) / 255,
    )
    local = localmodel.Renderer(scene).render()
    ref = reference.Renderer(scene).render()
    agree = metrics.agreement(local, ref, rtol=1e-4, atol=1e-6)
    assert agree["share_within"] >= 0.999, agree


def test_import_writes_the_image_beside_the_meshes(tmp_path):
    from lightcheck.cli import main

    path = _quad(tmp_path)
    out = tmp_path / "out" / "quad.toml"
    out.parent.mkdir()
    assert main(["import", str(path), "--out", str(out)]) == 0
    text = out.read_text()
    assert 'metallic_roughness_texture = "quad_meshes/rough_metallic_roughness.png"' in text
    assert (out.parent / "quad_meshes" / "rough_metallic_roughness.png").is_file()
    assert scenes.load(out).materials["rough"].metallic_roughness_texture.endswith(".png")


# --- the albedo ambient: (A, B) interpolated between roughness rows (localmodel/microfacet.py) ---

AMBIENT = "[ambient]\ncolor = [0.4, 0.4, 0.4]"


def _uniform(tmp_path, g: int, b: int):
    (tmp_path / "tex").mkdir(exist_ok=True)
    rgb = np.zeros((2, 2, 3), np.uint8)
    rgb[..., 1], rgb[..., 2] = g, b
    Image.fromarray(rgb).save(tmp_path / "tex" / "mr.png")


def _untextured_as(tmp_path, roughness: float, metallic: float):
    text = write(tmp_path, extra="", ambient=AMBIENT).read_text()
    text = text.replace("metallic = 1.0", f"metallic = {metallic!r}").replace(
        "roughness = 0.9", f"roughness = {roughness!r}"
    )
    (tmp_path / "u.toml").write_text(text)
    return scenes.load(tmp_path / "u.toml")


@pytest.mark.parametrize("g, rtol", [(255, 1e-5), (100, 2e-3)], ids=["on-a-row", "between-rows"])
def test_ambient_rows_interpolated_in_roughness(tmp_path, g, rtol):
    """A uniform texture renders under ambient and lights as the untextured material of the
    factors times its texel: exactly (to rounding) where its roughness is a row of the grid
    (roughness 0.9 x 1 is not, 1.0 x 1 is), within the linear interpolation's error between."""
    from lightcheck.localmodel import microfacet

    _uniform(tmp_path, g, 255)
    factor = 1.0 if g == 255 else 0.9
    text = write(tmp_path, ambient=AMBIENT).read_text().replace("roughness = 0.9", f"roughness = {factor!r}")
    (tmp_path / "t.toml").write_text(text)
    textured = scenes.load(tmp_path / "t.toml")
    same = _untextured_as(tmp_path, factor * g / 255, 1.0)
    if g == 255:
        assert microfacet.grid_alphas()[-1] == 1.0
    a, b = localmodel.Renderer(textured).render(), localmodel.Renderer(same).render()
    agree = metrics.agreement(a, b, rtol=rtol, atol=1e-6)
    assert agree["share_within"] >= 0.999, agree
    if g != 255:  # and the interpolation is not exact there (the test could fail)
        assert not np.array_equal(a, b)


def test_ambient_null_test_against_the_reference(tmp_path):
    """Ambient only (no lights): the textured plane of varying roughness and metallic, the
    local model against the reference's Monte Carlo estimate, by z-test and energy within 1%."""
    from lightcheck.figures import ztest

    text = _textured(tmp_path, ambient=AMBIENT).read_text()
    text = text.split("[[lights]]")[0] + "[effects]" + text.split("[effects]")[1]
    (tmp_path / "a.toml").write_text(text)
    scene = scenes.load(tmp_path / "a.toml")
    assert not scene.lights
    local = localmodel.Renderer(scene, spp=16).render()
    mean, variance, taken = ztest.moment_render(scene, spp=256, seed=3)
    z = ztest.z_test(mean, local, variance, spp=taken, reference_spp=16)
    assert z.passed, z.describe()
    assert abs(metrics.energy_ratio(local, mean) - 1.0) < 0.01


def test_cache_keys_follow_the_texture_content(tmp_path):
    """The reference cache and the measurement cache key on the image's content, not its path."""
    from lightcheck.reference import cache
    from lightcheck.report import cards_cache

    path = _textured(tmp_path)
    before = (cache.canonical(scenes.load(path)), cards_cache.scene_content(scenes.load(path)))
    assert "sha256" in before[0]["materials"]["mr"]["metallic_roughness_texture"]
    _uniform(tmp_path, 200, 0)
    after = (cache.canonical(scenes.load(path)), cards_cache.scene_content(scenes.load(path)))
    assert before[0] != after[0] and before[1] != after[1]


def test_constant_ambient_uses_the_textured_metallic(tmp_path):
    """The constant ambient's Ka = c_diff = base (1 - metallic)(1 - f0d) of the texel's metallic:
    a uniform texture (B = 0, all dielectric) renders as the untextured metallic-0 material."""
    from local_helpers import physical

    _uniform(tmp_path, 255, 0)
    config = physical(ambient="constant")
    textured = localmodel.Renderer(scenes.load(write(tmp_path, ambient=AMBIENT)), config=config).render()
    plain = localmodel.Renderer(_untextured_as(tmp_path, 0.9, 0.0), config=config).render()
    metal = localmodel.Renderer(_untextured_as(tmp_path, 0.9, 1.0), config=config).render()
    assert metrics.agreement(textured, plain, rtol=1e-5, atol=1e-6)["share_within"] >= 0.999
    assert not np.allclose(textured, metal, rtol=1e-2)


def test_the_exported_xml_renders_the_textured_reference(tmp_path, capsys):
    """``lightcheck export``: both textures as EXR files beside the XML (their linear texels),
    and Mitsuba itself renders the reference lightcheck renders."""
    import mitsuba as mi

    import lightcheck.reference.plugins  # noqa: F401
    from lightcheck.cli import main

    (tmp_path / "tex").mkdir()
    mr_png(tmp_path / "tex" / "mr.png")
    Image.fromarray(np.full((4, 4, 3), 180, np.uint8)).save(tmp_path / "tex" / "albedo.png")
    path = write(
        tmp_path, extra='metallic_roughness_texture = "tex/mr.png"\nbase_color_texture = "tex/albedo.png"'
    )
    out = tmp_path / "x" / "scene.xml"
    out.parent.mkdir()
    assert main(["export", str(path), "--mitsuba", str(out), "--spp", "4"]) == 0
    assert sorted(p.name for p in out.parent.glob("*.exr")) == [
        "scene-obj_0000-base_color_texture.exr",
        "scene-obj_0000-metallic_roughness_texture.exr",
    ]
    image = np.array(mi.render(mi.load_file(str(out)), seed=0))[..., :3]
    ref = reference.Renderer(scenes.load(path), spp=4).render(seed=0)
    assert np.abs(image - ref).max() <= 1e-4 * max(1.0, float(ref.max()))
