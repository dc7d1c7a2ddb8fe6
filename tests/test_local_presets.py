"""The presets and the scene format's versions (docs/physics.md, "The physics contract"; docs).

- ``classic`` is ``physical`` with every approximation switched, and no mistake;
- ``naive`` is ``classic`` with every mistake;
- a format 1 file keeps its meaning (its ``classic`` bundled four mistakes, its
  ``renormalize`` was the fragment stage's); a format 2 file with the old key is refused
  with one line that says what to change.
"""

from __future__ import annotations

import re
from dataclasses import fields

import numpy as np
import pytest

from lightcheck import localmodel, scenes
from lightcheck.localmodel.config import APPROXIMATIONS, MISTAKES, PRESETS, LocalConfig, resolve

BASE = """
title = "t"
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 40.0
resolution = [16, 16]
[materials.m]
kd = [0.5, 0.5, 0.5]
[[objects]]
shape = "sphere"
material = "m"
"""


def test_the_presets_split_approximations_from_mistakes():
    assert set(APPROXIMATIONS) | set(MISTAKES) | {"shadows"} == {f.name for f in fields(LocalConfig)}
    physical, classic, naive = PRESETS["physical"], PRESETS["classic"], PRESETS["naive"]
    for key in APPROXIMATIONS:
        assert getattr(classic, key) != getattr(physical, key), key
        assert getattr(naive, key) == getattr(classic, key), key
    for key in MISTAKES:
        assert getattr(classic, key) == getattr(physical, key), key
        assert getattr(naive, key) != getattr(classic, key), key
    assert set(scenes.schema.PRESET_NAMES) == set(PRESETS)


def test_format_1_keeps_its_meaning(capsys):
    v1 = scenes.loads(
        "format = 1\n" + BASE + '[local]\npreset = "classic"\nrenormalize = true\n', name="v1.toml"
    )
    config = resolve(v1.local)
    assert config.normal_matrix == "model" and config.interpolate == "all" and config.one_sided
    assert config.renormalize_fragment and config.renormalize_vertex
    assert v1.written_format == 1 and v1.version_label == "format 1, classic preset"
    implicit = resolve(scenes.loads("format = 1\n" + BASE, name="implicit.toml").local)
    assert implicit == config.__class__(**{**config.__dict__, "renormalize_fragment": False})
    v2 = scenes.loads("format = 2\n" + BASE)
    assert resolve(v2.local) == PRESETS["classic"]
    physical = scenes.loads(
        "format = 1\n" + BASE + '[local]\npreset = "physical"\nrenormalize = false\n', name="physical.toml"
    )
    assert resolve(physical.local) == PRESETS["physical"].__class__(
        **{**PRESETS["physical"].__dict__, "renormalize_fragment": False}
    )
    # re-validating a loaded format 1 scene (as --set does) does not translate it twice,
    # and it stays a format 1 scene
    again = scenes.with_overrides(v1, {"local.preset": "classic"})
    assert resolve(again.local) == config and again.written_format == 1
    # one stderr line per file: the old behaviour it brings and the keys that keep it
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 3, lines
    assert lines[1].startswith(
        "implicit.toml: format = 1: read with format 1's meaning "
        "(normals transformed by M, no renormalization after "
        "interpolation, L and V normalized per vertex, the one-sided test)"
    )
    assert (
        'under [local] normal_matrix = "model", renormalize_fragment = false, '
        'interpolate = "all", one_sided = true'
    ) in lines[1]
    assert lines[2].startswith(
        "physical.toml: format = 1: read with format 1's meaning (no renormalization after interpolation)"
    )
    scenes.loads("format = 1\n" + BASE, name="implicit.toml")  # once per file
    assert capsys.readouterr().err == ""


def test_format_1_moved_by_its_notice_means_the_same(capsys):
    """The keys the notice names, written into a format 2 file, give format 1's config."""
    v1 = scenes.loads("format = 1\n" + BASE, name="move.toml")
    keys = capsys.readouterr().err.split("under [local] ")[1].split(" (docs/")[0]
    moved = scenes.loads("format = 2\n" + BASE + "[local]\n" + keys.replace(", ", "\n") + "\n")
    assert resolve(moved.local) == resolve(v1.local) != PRESETS["classic"]
    assert moved.version_label == "format 2, classic preset"


def test_a_file_without_format_is_the_current_format(capsys):
    scene = scenes.loads(BASE, name="plain.toml")
    assert scene.written_format == scenes.schema.FORMAT == 2
    assert resolve(scene.local) == PRESETS["classic"]
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    "text,message",
    [
        (
            "format = 2\n" + BASE + "[local]\nrenormalize = false\n",
            "t.toml: local.renormalize: format 2 splits it into renormalize_vertex and renormalize_fragment",
        ),
        (
            "format = 1\n" + BASE + '[local]\nspaces = "mixed"\n',
            "t.toml: local.spaces: a format 2 key; add format = 2",
        ),
        (
            BASE + "[local]\nrenormalize = false\n",
            "t.toml: local.renormalize: format 2 splits it into renormalize_vertex and renormalize_fragment",
        ),
        ("format = 7\n" + BASE, "t.toml: format: unknown scene format 7"),
    ],
)
def test_format_errors_are_one_line(text, message):
    with pytest.raises(scenes.SceneError) as err:
        scenes.loads(text, name="t.toml")
    file, rest = message.split(": ", 1)  # the key's line and column go between them
    assert re.match(rf"{re.escape(file)}:\d+:\d+: {re.escape(rest)}", str(err.value)) and "\n" not in str(
        err.value
    ), str(err.value)


def test_naive_renders_the_mistakes():
    scene = scenes.load(scenes.LIBRARY_DIR / "normal_matrix.toml")
    scene = scenes.with_overrides(scene, {"camera.resolution": [48, 27]})
    images = {
        name: localmodel.Renderer(scene, config=PRESETS[name]).render() for name in ("classic", "naive")
    }
    assert np.abs(images["classic"] - images["naive"]).mean() > 0.01
    via_file = scene.model_copy(update={"local": scenes.schema.Local(preset="naive")})  # --preset
    np.testing.assert_array_equal(localmodel.Renderer(via_file).render(), images["naive"])


def test_shade_rays_is_what_a_render_samples():
    from local_helpers import render_recorded

    scene = scenes.load(scenes.LIBRARY_DIR / "specular_spheres.toml")
    scene = scenes.with_overrides(scene, {"camera.resolution": [40, 24], "camera.spp": 1})
    rec, renderer = render_recorded(scene)
    colors = localmodel.Renderer(scene).shade_rays(rec.o, rec.d)
    assert colors.shape == rec.colors.shape and colors.max() > 0.1
    np.testing.assert_allclose(colors, rec.colors, rtol=1e-6, atol=1e-7)
