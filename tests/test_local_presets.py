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


def test_format_1_keeps_its_meaning():
    v1 = scenes.loads(BASE + '[local]\npreset = "classic"\nrenormalize = true\n')
    config = resolve(v1.local)
    assert config.normal_matrix == "model" and config.interpolate == "all" and config.one_sided
    assert config.renormalize_fragment and config.renormalize_vertex
    implicit = resolve(scenes.loads(BASE).local)  # [local] left out: format 1's classic
    assert implicit == config.__class__(**{**config.__dict__, "renormalize_fragment": False})
    v2 = scenes.loads("format = 2\n" + BASE)
    assert resolve(v2.local) == PRESETS["classic"]
    assert resolve(scenes.loads(BASE + '[local]\npreset = "physical"\nrenormalize = false\n').local) \
        == PRESETS["physical"].__class__(**{**PRESETS["physical"].__dict__,
                                           "renormalize_fragment": False})
    # re-validating a loaded format 1 scene (as --set does) does not translate it twice
    again = scenes.with_overrides(v1, {"local.preset": "classic"})
    assert resolve(again.local) == config


@pytest.mark.parametrize("text,message", [
    ("format = 2\n" + BASE + "[local]\nrenormalize = false\n",
     "t.toml: local.renormalize: format 2 splits it into renormalize_vertex and renormalize_fragment"),
    (BASE + "[local]\nspaces = \"mixed\"\n", "t.toml: local.spaces: a format 2 key; add format = 2"),
    ("format = 7\n" + BASE, "t.toml: format: unknown scene format 7"),
])
def test_format_errors_are_one_line(text, message):
    with pytest.raises(scenes.SceneError) as err:
        scenes.loads(text, name="t.toml")
    file, rest = message.split(": ", 1)  # the key's line and column go between them
    assert re.match(rf"{re.escape(file)}:\d+:\d+: {re.escape(rest)}", str(err.value)) \
        and "\n" not in str(err.value), str(err.value)


def test_naive_renders_the_mistakes():
    scene = scenes.load(scenes.LIBRARY_DIR / "normal_matrix.toml")
    scene = scenes.with_overrides(scene, {"camera.resolution": [48, 27]})
    images = {name: localmodel.Renderer(scene, config=PRESETS[name]).render()
              for name in ("classic", "naive")}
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
