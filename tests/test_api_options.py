"""The Python API takes what the CLI takes (renderer, preset, overrides, resolution, spp),
with the same checks and one-line errors, raised as lightcheck's exceptions."""

from __future__ import annotations

import inspect

import pytest

import lightcheck
from lightcheck.runs.scene_options import InputError
from lightcheck.scenes import SceneError
from test_compare_cli import project  # noqa: F401  (the fixture: a.toml, b.toml, 24x18)


@pytest.mark.parametrize(
    "kwargs, line",
    [
        ({"spp": 0}, "spp=0: must be >= 1"),
        ({"spp": -3}, "spp=-3: must be >= 1"),
        ({"spp": 2.5}, "spp=2.5: must be a whole number >= 1"),
        ({"resolution": "big"}, "resolution='big': expected WIDTHxHEIGHT"),
        ({"resolution": (0, 4)}, "resolution=(0, 4): width and height must be >= 1"),
        ({"preset": "fancy"}, "preset='fancy': unknown preset; known: "),
    ],
)
@pytest.mark.parametrize("renderer", ["local", "reference"])
def test_bad_options_are_one_line_errors(project, kwargs, line, renderer):
    with pytest.raises(InputError) as err:
        lightcheck.render("a.toml", renderer, **kwargs)
    assert str(err.value).startswith(line) and "\n" not in str(err.value)
    assert isinstance(err.value, ValueError)


def test_unknown_renderer_and_key_are_lightcheck_errors(project):
    with pytest.raises(InputError, match="renderer='mine': unknown renderer; known: local"):
        lightcheck.render("a.toml", "mine")
    with pytest.raises(InputError, match="renderer='reference': unknown renderer"):
        lightcheck.compare("a.toml", renderer="reference")  # not a renderer under test
    with pytest.raises(SceneError, match="lokal"):
        lightcheck.render("a.toml", overrides={"lokal.shading": "flat"})


def test_resolution_spp_preset_and_overrides_are_applied(project):
    image = lightcheck.render("a.toml", resolution=(12, 8))
    assert image.shape == (8, 12, 3)
    assert lightcheck.render("a.toml", resolution="10x6", spp=2).shape == (6, 10, 3)
    flat = lightcheck.render("a.toml", overrides=["local.shading=flat"])
    smooth = lightcheck.render("a.toml")
    assert abs(flat - smooth).max() > 0  # the override reached the renderer
    r = lightcheck.compare("a.toml", renderer="local", preset="classic", resolution=(16, 12), spp=2)
    assert r.resolution == [16, 12] and r.scene.local.preset == "classic"
    assert r.scene.camera.spp == 2 and r.reference_info.spp == 2


def test_local_spp_is_not_ignored(project):
    one = lightcheck.render("a.toml", spp=1)
    many = lightcheck.render("a.toml", spp=4)
    assert abs(one - many).max() > 0  # supersampled edges


def test_the_api_functions_have_real_signatures():
    for name in ("render", "compare", "ablate", "report"):
        params = inspect.signature(getattr(lightcheck, name)).parameters
        assert "args" not in params and "kwargs" not in params, name
        assert "scene" in params or "scenes" in params, name
    compare = inspect.signature(lightcheck.compare).parameters
    for option in ("renderer", "preset", "overrides", "resolution", "spp"):
        assert option in compare, option
    assert "Parameters\n    ----------" in lightcheck.compare.function.__doc__
    assert inspect.isfunction(lightcheck.render) and inspect.isfunction(lightcheck.compare.function)
    import importlib

    module = importlib.import_module("lightcheck.compare")  # `import lightcheck.compare` works
    assert module is lightcheck.compare and callable(lightcheck.compare.compare_gated)


def test_a_comparison_shows_itself_in_a_notebook_and_saves(project, tmp_path):
    import html
    import json

    r = lightcheck.compare("a.toml", preset="classic", overrides={"expect.ssim": 0.5})
    assert r.thresholds
    page = r._repr_html_()
    assert page.count('src="data:image/png;base64,') == 3  # local, reference, FLIP error map
    covered = r.metrics.covered.ssim
    assert f"{covered:.4f}" in page
    for check in r.thresholds:
        assert html.escape(check.describe()) in page  # each threshold with its verdict
    written = r.save(tmp_path / "saved")
    names = sorted(p.name for p in (tmp_path / "saved").iterdir())
    assert names == ["case.json", "diff.png", "flip.png", "local.exr", "reference.exr", "ssim.png"]
    assert all(p.is_file() for p in written)
    data = json.loads((tmp_path / "saved" / "case.json").read_text())
    assert data["metrics"]["ssim"] == pytest.approx(covered)
