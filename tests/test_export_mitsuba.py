"""``lightcheck export SCENE --mitsuba scene.xml``: Mitsuba itself (``mi.load_file``, with the
plugins registered by one import) renders the reference lightcheck renders."""

from __future__ import annotations

import numpy as np
import pytest

from lightcheck import scenes
from lightcheck.cli import main

ROOT = scenes.LIBRARY_DIR


@pytest.mark.parametrize("name", ["spot_pawns", "area_pawn", "copper_plastic"])
def test_the_exported_xml_renders_the_reference(tmp_path, name, capsys):
    out = tmp_path / "x" / "scene.xml"
    out.parent.mkdir()
    path = ROOT / f"{name}.toml"
    assert main(["export", str(path), "--mitsuba", str(out), "--resolution", "32x24", "--spp", "4"]) == 0
    assert "import lightcheck.reference.plugins" in capsys.readouterr().out
    import mitsuba as mi

    import lightcheck.reference.plugins  # noqa: F401  (the one line the docs give)
    from lightcheck.reference.renderer import Renderer

    image = np.array(mi.render(mi.load_file(str(out)), seed=0))[..., :3]
    scene = scenes.with_overrides(scenes.load(path), {"camera.resolution": [32, 24]})
    reference = Renderer(scene, spp=4).render(seed=0)
    assert image.shape == reference.shape == (24, 32, 3)
    assert np.abs(image - reference).max() <= 1e-4 * max(1.0, float(reference.max()))


def test_export_refuses_a_file_that_is_not_xml(tmp_path, capsys):
    assert main(["export", str(ROOT / "spot_pawns.toml"), "--mitsuba", str(tmp_path / "s.txt")]) == 2
    err = capsys.readouterr().err
    assert "--mitsuba" in err and "must end in .xml" in err and len(err.strip().splitlines()) == 1
