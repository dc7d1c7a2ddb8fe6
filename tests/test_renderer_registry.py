"""One renderer registry: ``lightcheck.renderers.RENDERERS``. A renderer registered there (and
nowhere else) is offered by the CLI's ``--renderer`` choices, put under test by ``compare`` when
its entry says the scene gates it, and named in each result."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lightcheck.cli import main
from lightcheck.figures.timing import cold_and_warm
from lightcheck.runs import renderers
from lightcheck.store.result import RenderInfo

SCENE = Path(__file__).resolve().parent.parent / "scenes" / "calibration" / "directional_phong.toml"
SMALL = ["--resolution", "32x24"]


class Grey:
    """A renderer that draws every pixel mid-grey (far from any reference)."""

    spp = 1

    def __init__(self, scene):
        width, height = scene.camera.resolution
        self.shape = (height, width, 3)

    def render(self):
        return np.full(self.shape, 0.18, np.float32)


def grey_timed(scene, config=None, repeats=3, renders=None):
    image, timing = cold_and_warm(Grey(scene).render, repeats)
    return image, RenderInfo("grey", 1, timing)


@pytest.fixture
def grey(monkeypatch, tmp_path):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    entry = renderers.Entry(
        "grey",
        "grey",
        make=lambda scene, spp=None, config=None: Grey(scene),
        timed=grey_timed,
        gates=lambda scene: True,
    )
    monkeypatch.setitem(renderers.RENDERERS, "grey", entry)
    return entry


def test_the_registry_is_what_the_cli_offers(grey, capsys):
    assert renderers.under_test_names() == ("local", "glsl", "grey")
    assert "reference" in renderers.RENDERERS and not renderers.RENDERERS["reference"].under_test
    for command in ("render", "compare", "report"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert "grey" in capsys.readouterr().out, command


def test_a_registered_renderer_is_gated_and_named(grey, capsys):
    assert main(["compare", str(SCENE), *SMALL, "--json"]) == 1
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(r["renderer"], r["passed"]) for r in rows] == [("local", True), ("grey", False)]
    assert rows[1]["name"] == f"{SCENE} [grey]"
    # --renderer NAME: that one only
    assert main(["compare", str(SCENE), *SMALL, "--renderer", "local"]) == 0
    assert "verdict    local: pass" in capsys.readouterr().out
    assert main(["compare", str(SCENE), *SMALL, "--renderer", "grey"]) == 1
    text = capsys.readouterr().out
    assert "verdict    grey: FAIL" in text and "verdict    local" not in text


def test_a_name_is_registered_once():
    with pytest.raises(ValueError, match="'glsl' is registered already"):
        renderers.register(renderers.Entry("glsl", "glsl", make=lambda scene, spp=None, config=None: None))


def test_an_unknown_renderer_names_the_known_ones():
    with pytest.raises(ValueError, match="unknown renderer under test 'reference'; known: local, glsl"):
        renderers.entry("reference", under_test=True)
