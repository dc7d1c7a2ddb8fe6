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

_STAGE: dict[str, object] = {}


def stage(path: Path):
    """The scene's Mitsuba stage at the test resolution, loaded once per session and scene
    (its meshes built once: a pawns scene takes 50-100 ms). Rendering does not change a
    stage (``lightcheck.runs.local_renders`` shares one between a ladder's rungs), and the
    faults of ``testkit.faults`` patch the local model's shading, never the stage."""
    from lightcheck.scenes.stage import load

    key = suite_id(path)
    if key not in _STAGE:
        _STAGE[key] = load(test_scene(path))
    return _STAGE[key]


def renderer(path: Path):
    """A new local-model renderer of the scene on its shared :func:`stage` (a new frame: the
    local model's code as it is at the call, a fault's patch included)."""
    return localmodel.Renderer(test_scene(path), stage=stage(path))


_LOCAL: dict[str, object] = {}


def local_render(path: Path):
    """The local model's render at the test resolution (once per session and scene)."""
    key = suite_id(path)
    if key not in _LOCAL:
        _LOCAL[key] = renderer(path).render()
    return _LOCAL[key]


_COVERED: dict[str, object] = {}


def covered(path: Path):
    """The scene's covered pixels at the test resolution (what ``[expect]`` is measured over)."""
    from lightcheck.scenes.stage import covered_mask

    key = suite_id(path)
    if key not in _COVERED:
        _COVERED[key] = covered_mask(test_scene(path), stage(path))
    return _COVERED[key]
