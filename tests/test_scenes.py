"""The scene format: validation messages, defaults, overrides, the library, the LLVM check."""

from __future__ import annotations

import re

import numpy as np
import pytest

from lightcheck import scenes
from lightcheck.scenes import geometry, runtime

BASE = """
title = "t"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [64, 48]
[materials.red]
kd = [0.5, 0.1, 0.1]
[[objects]]
shape = "sphere"
material = "red"
[[lights]]
type = "spot"
position = [0.0, 4.0, 0.0]
target = [0.0, 0.0, 0.0]
cutoff = 30.0
"""


def error(text: str) -> str:
    """The error line without the key's ``:line:column`` (tests/test_check.py tests those)."""
    with pytest.raises(scenes.SceneError) as info:
        scenes.loads(text, "spheres.toml")
    return re.sub(r"^spheres\.toml:\d+:\d+: ", "spheres.toml: ", str(info.value))


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("cutoff = 30.0", "cutoff = 100.0", "spheres.toml: lights[0].cutoff: must be in (0, 90]"),
        (
            "cutoff = 30.0",
            "cutoff = 30.0\nbeam = 40.0",
            "spheres.toml: lights[0].beam: must be in [0, cutoff]",
        ),
        ('material = "red"', 'material = "blue"', "spheres.toml: objects[0].material: unknown material"),
        ("fov = 30.0", "fov = 30.0\nzoom = 2", "spheres.toml: camera.zoom: unknown key"),
        ('shape = "sphere"', 'shape = "mesh"', "spheres.toml: objects[0].file: required"),
        (
            'shape = "sphere"',
            'shape = "teapot"',
            "spheres.toml: objects[0].shape: 'teapot' is not an allowed value (sphere, cube, ",
        ),
        (
            'type = "spot"',
            'type = "laser"',
            "spheres.toml: lights[0].type: 'laser' is not a light type (directional, point, spot, area)",
        ),
        (
            "kd = [0.5, 0.1, 0.1]",
            "kd = [1.5, 0.1, 0.1]",
            "spheres.toml: materials.red.kd: each component must be in [0, 1]",
        ),
        (
            "kd = [0.5, 0.1, 0.1]",
            "kd = [0.5, 0.1, 0.1]\nshininess = -1.0",
            "spheres.toml: materials.red.shininess:",
        ),
        ("resolution = [64, 48]", "", "spheres.toml: camera.resolution: required key is missing"),
        ('title = "t"', "", "spheres.toml: title: required key is missing"),
        (
            "target = [0.0, 0.0, 0.0]\nfov",
            "target = [0.0, 0.0, 5.0]\nfov",
            "spheres.toml: camera.target: must differ from eye",
        ),
        (
            "position = [0.0, 4.0, 0.0]",
            "position = [0.0, 0.0, 0.0]",
            "spheres.toml: lights[0].target: must differ from position",
        ),
        (
            'material = "red"',
            'material = "red"\nscale = [1.0, 1.0]',
            "spheres.toml: objects[0].scale: wants an array [x, y, z]; got 2 item(s)",
        ),
        (
            'material = "red"',
            'material = "red"\nscale = [1.0, 1.0, 1.0, 1.0]',
            "spheres.toml: objects[0].scale: wants an array [x, y, z]; got 4",
        ),
        (
            'material = "red"',
            'material = "red"\nmatrix = [[1.0,0.0,0.0,0.0],[0.0,1.0,0.0,0.0],'
            "[0.0,0.0,1.0,0.0],[0.0,0.0,0.0,2.0]]",
            "spheres.toml: objects[0].matrix: last row must be",
        ),
        (
            'material = "red"',
            'material = "red"\nrotate = [0.0, 0.0, 0.0, 30.0]',
            "spheres.toml: objects[0].rotate: must not be the zero vector",
        ),
        ("fov = 30.0", "fov = 30.0 oops", "spheres.toml: invalid TOML"),
    ],
)
def test_bad_files_give_one_line_with_file_key_and_rule(old, new, message):
    assert old in BASE
    text = error(BASE.replace(old, new, 1))
    assert text.startswith(message), text
    assert "\n" not in text


def test_defaults_follow_the_format():
    scene = scenes.loads(BASE)
    assert scene.camera.up == (0.0, 1.0, 0.0) and scene.camera.spp == 16
    assert scene.ambient.color == (0.0, 0.0, 0.0)
    red = scene.materials["red"]
    assert red.model == "phong" and red.ks == (0.0, 0.0, 0.0) and red.shininess == 1.0
    assert red.ambient_reflectance == red.kd
    assert scene.lights[0].beam_width == pytest.approx(22.5)
    assert scene.effects.shadows and not scene.effects.indirect and scene.effects.max_depth == 8
    assert scene.local.preset == "classic"


def test_scene_is_frozen():
    scene = scenes.loads(BASE)
    with pytest.raises(Exception):
        scene.title = "other"


def test_has_ambient_is_any_channel_above_zero():
    scene = scenes.loads(BASE)
    assert not scene.has_ambient
    assert scenes.with_overrides(scene, {"ambient.color": [0.0, 0.0, 0.1]}).has_ambient
    assert not scenes.with_overrides(scene, {"ambient.color": [0.0, 0.0, 0.0]}).has_ambient


def test_overrides_are_validated():
    scene = scenes.loads(BASE)
    changed = scenes.with_overrides(scene, {"local.shading": "flat", "camera.resolution": [8, 4]})
    assert changed.local.shading == "flat" and changed.camera.resolution == (8, 4)
    with pytest.raises(scenes.SceneError, match="local.shading"):
        scenes.with_overrides(scene, {"local.shading": "wireframe"})
    assert scenes.parse_override("local.clamp=true") == ("local.clamp", True)
    assert scenes.parse_override("local.shading=gouraud") == ("local.shading", "gouraud")


def test_mesh_paths_are_relative_to_the_scene_file(tmp_path):
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    text = BASE.replace('shape = "sphere"', 'shape = "mesh"\nfile = "m/tri.obj"')
    (tmp_path / "s.toml").write_text(text)
    scene = scenes.load(tmp_path / "s.toml")
    assert scene.objects[0].file == str((tmp_path / "m" / "tri.obj").resolve())
    (tmp_path / "t.toml").write_text(text.replace("m/tri.obj", "m/none.obj"))
    with pytest.raises(scenes.SceneError, match=r"t.toml:\d+:\d+: objects\[0\].file: no such file"):
        scenes.load(tmp_path / "t.toml")


def test_model_matrix_is_translate_rotate_scale():
    scene = scenes.loads(
        BASE.replace(
            'material = "red"',
            'material = "red"\n'
            "translate = [1.0, 2.0, 3.0]\nrotate = [0.0, 1.0, 0.0, 90.0]\n"
            "scale = [2.0, 3.0, 4.0]",
        )
    )
    m = geometry.model_matrix(scene.objects[0])
    p = m @ np.array([1.0, 0.0, 0.0, 1.0])  # x scaled by 2, rotated +90 about y -> -z
    np.testing.assert_allclose(p[:3], [1.0, 2.0, 3.0 - 2.0], atol=1e-12)


def test_world_normals_of_the_stage_use_the_cofactor_form():
    m = np.diag([1.0, 1e-7, 2.0, 1.0])
    n = geometry.transform_normals(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]), m)
    np.testing.assert_allclose(n, [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], atol=1e-12)
    mirrored = geometry.transform_normals(np.array([[1.0, 0.0, 0.0]]), np.diag([-1.0, 1, 1, 1]))
    np.testing.assert_allclose(mirrored, [[-1.0, 0.0, 0.0]])
    flat = geometry.transform_normals(
        np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]), np.diag([1.0, 0.0, 1.0, 1.0])
    )
    assert np.isfinite(flat).all()
    np.testing.assert_allclose(np.linalg.norm(flat, axis=1), 1.0)


def test_library_has_the_lecture_and_every_file_loads():
    files = scenes.library()
    assert len(files) >= 8
    for path in files + scenes.library("calibration/*.toml") + scenes.library("stress/*.toml"):
        scene = scenes.load(path)
        assert scene.title
    assert all(scenes.load(p).description for p in files)


def test_llvm_check_refuses_old_llvm(monkeypatch):
    import drjit as dr

    monkeypatch.setattr(dr.detail, "llvm_version", lambda: (15, 0, 6))
    with pytest.raises(runtime.RuntimeSetupError, match="apt-get install -y libllvm19"):
        runtime.check_llvm()
    monkeypatch.setattr(dr.detail, "llvm_version", lambda: (19, 1, 7))
    assert runtime.check_llvm() == (19, 1, 7)


def test_from_dict_validates_like_a_file():
    from lightcheck import scenes

    data = {
        "title": "t",
        "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov": 30, "resolution": [16, 12]},
        "materials": {"m": {"kd": [0.5, 0.5, 0.5]}},
        "objects": [{"shape": "sphere", "material": "m"}],
    }
    scene = scenes.from_dict(data, name="built.toml")
    assert scene.model_dump() == scenes.loads(scenes_toml_of(data), name="x.toml").model_dump()
    data["lights"] = [{"type": "spot", "position": [0, 1, 0], "target": [0, 0, 0], "cutoff": 120}]
    with pytest.raises(scenes.SceneError, match=r"^built.toml: lights\[0\]\.cutoff: must be in"):
        scenes.from_dict(data, name="built.toml")


def scenes_toml_of(data) -> str:
    return (
        'title = "t"\n[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nfov = 30\n'
        "resolution = [16, 12]\n[materials.m]\nkd = [0.5, 0.5, 0.5]\n"
        '[[objects]]\nshape = "sphere"\nmaterial = "m"\n'
    )
