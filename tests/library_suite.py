"""The project's own scene suite: which scenes, at what resolution, where their goldens live.

Every lecture scene (``scenes/*.toml``) and every calibration scene
(``scenes/calibration/*.toml``) is checked at ``TEST_WIDTH`` pixels wide
(aspect kept) against committed goldens, so CI never renders a converged
reference:

    tests/golden/reference/<id>.exr   the reference, rendered at the test resolution with the
                                      planned integrator and spp (float16: converged Monte Carlo
                                      noise is far above half precision's 2^-11 rounding)
    tests/golden/reference/<id>.json  how (integrator, spp, hash of the scene): a golden whose
                                      scene changed is reported stale, not silently used
    tests/golden/local/<id>.exr       the local model's output (float32, tight tolerance)

``<id>`` is the scene's stem, ``calibration/<stem>`` for calibration scenes.
``scripts/update_test_references.py`` regenerates them.
"""

from __future__ import annotations

from pathlib import Path

from lightcheck import scenes
from lightcheck import regression

ROOT = Path(__file__).resolve().parent.parent
GOLDEN_DIR = ROOT / "tests" / "golden"
TEST_WIDTH = 128


def suite_scenes() -> list[Path]:
    return scenes.library() + scenes.library("calibration/*.toml")


def suite_id(path: Path) -> str:
    path = Path(path)
    return f"{path.parent.name}/{path.stem}" if path.parent.name == "calibration" else path.stem


def goldens(path: Path) -> regression.SceneGoldens:
    sid = suite_id(path)
    ref = GOLDEN_DIR / "reference"
    return regression.SceneGoldens(local=GOLDEN_DIR / "local" / f"{sid}.exr",
                                   reference=ref / f"{sid}.exr",
                                   reference_meta=ref / f"{sid}.json",
                                   variance=ref / f"{sid}.variance.exr")


def test_scene(path: Path):
    """The scene file at the test resolution."""
    return regression.at_width(scenes.load(path), TEST_WIDTH)


test_scene.__test__ = False  # not a pytest test

_LOCAL: dict[str, object] = {}


def local_render(path: Path):
    """The local model's render at the test resolution (once per session and scene)."""
    from lightcheck import localmodel

    key = suite_id(path)
    if key not in _LOCAL:
        _LOCAL[key] = localmodel.Renderer(test_scene(path)).render()
    return _LOCAL[key]
