"""The project's own scene suite, as the tests use it: which scenes, where their goldens live.

The layout itself is :mod:`lightcheck.goldens` (``suite_scenes``, ``suite_id``,
``SUITE_WIDTH``, ``SceneGoldens.in_suite``), so ``scripts/`` needs nothing
from ``tests/``. Every lecture and calibration scene is checked at
``TEST_WIDTH`` pixels wide (aspect kept) against committed goldens, so CI
never renders a converged reference:

    tests/golden/reference/<id>.exr   the reference, at the test resolution with the planned
                                      integrator and spp (float16: converged Monte Carlo noise is
                                      far above half precision's 2^-11 rounding)
    tests/golden/reference/<id>.json  how (integrator, spp, hash of the scene): a golden whose
                                      scene changed is reported stale, not silently used
    tests/golden/local/<id>.exr       the local model's output (float32, tight tolerance)

``scripts/update_test_references.py`` regenerates them.
"""

from __future__ import annotations

from pathlib import Path

from lightcheck import localmodel
from lightcheck.store import goldens as golden_layout
from lightcheck.store.storage import SceneGoldens

ROOT = Path(__file__).resolve().parent.parent
GOLDEN_DIR = ROOT / "tests" / "golden"
TEST_WIDTH = golden_layout.SUITE_WIDTH

suite_scenes = golden_layout.suite_scenes
suite_id = golden_layout.suite_id


def goldens(path: Path) -> SceneGoldens:
    return golden_layout.suite_goldens(GOLDEN_DIR, path)


def test_scene(path: Path):
    """The scene file at the test resolution."""
    return golden_layout.suite_scene(path)


test_scene.__test__ = False  # not a pytest test

_LOCAL: dict[str, object] = {}


def local_render(path: Path):
    """The local model's render at the test resolution (once per session and scene)."""
    key = suite_id(path)
    if key not in _LOCAL:
        _LOCAL[key] = localmodel.Renderer(test_scene(path)).render()
    return _LOCAL[key]


_COVERED: dict[str, object] = {}


def covered(path: Path):
    """The scene's covered pixels at the test resolution (what ``[expect]`` is measured over)."""
    from lightcheck.scenes.stage import covered_mask

    key = suite_id(path)
    if key not in _COVERED:
        _COVERED[key] = covered_mask(test_scene(path))
    return _COVERED[key]
