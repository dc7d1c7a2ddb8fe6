""" "Did you mean" hints for misspelt scene keys (lightcheck/scenes/hints.py)."""

from __future__ import annotations

import re

import pytest

from lightcheck import scenes
from lightcheck.scenes import hints

GOOD = """
title = "hint sphere"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [32, 24]
[materials.red]
kd = [0.6, 0.1, 0.1]
shininess = 20.0
[[objects]]
shape = "sphere"
material = "red"
[[lights]]
type = "point"
position = [2.0, 2.0, 3.0]
color = [3.0, 3.0, 3.0]
"""


@pytest.mark.parametrize(
    "loc, hint",
    [
        (("camra",), "camera"),
        (("object",), "objects"),
        (("camera", "foov"), "fov"),
        (("materials", "red", "shinyness"), "shininess"),
        (("lights", 0, "point", "colr"), "color"),
    ],
)
def test_the_keys_of_the_table_where_the_typo_stands(loc, hint):
    assert hints.unknown_key_hint(loc) == f" (did you mean {hint!r}?)"


def test_no_hint_for_unrelated_words():
    assert hints.unknown_key_hint(("notes",)) == ""
    assert hints.unknown_key_hint(("expect", "unknown")) == ""
    assert hints.closest("title", ["lights", "objects"]) is None


@pytest.mark.parametrize(
    "typo, shown",
    [
        (("[camera]", "[camra]"), "camra: unknown key (did you mean 'camera'?)"),
        (("[[objects]]", "[[object]]"), "object: unknown key (did you mean 'objects'?)"),
        (("shininess", "shinyness"), "materials.red.shinyness: unknown key (did you mean 'shininess'?)"),
    ],
)
def test_the_scene_error_leads_with_the_misspelt_key(typo, shown):
    with pytest.raises(scenes.SceneError) as info:
        scenes.loads(GOOD.replace(*typo), name="x.toml")
    text = str(info.value)
    assert re.match(rf"x\.toml:\d+:\d+: {re.escape(shown)}", text) and "\n" not in text, text
