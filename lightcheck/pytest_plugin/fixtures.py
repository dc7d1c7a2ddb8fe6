"""The fixtures (``lightcheck_compare``, ``lightcheck_scene``) and the marker's runner."""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass
from pathlib import Path

import pytest

from lightcheck.store.result import Comparison

from .artefacts import refusal
from .engine import engine, ensure_variant
from .items import LightcheckFailure, fail_if_any
from .stash import plugin_of


@pytest.fixture
def lightcheck_compare(request):
    """Compare two images: ``lightcheck_compare(local, reference, ssim=0.95, flip=0.1, name=None)``.

    ``local`` and ``reference`` are linear RGB arrays (H, W, 3) or paths to
    EXR files. Thresholds left out take the defaults (ssim 0.90, flip 0.10),
    unless the call is a z-test only. Keyword-only extras:

    - ``golden=PATH``: also compare ``local`` with the golden EXR at PATH to a
      tight tolerance; ``--lightcheck-update`` rewrites it when that fails (or
      creates it), and the comparison then passes.
    - ``ztest=True, variance=V, spp=n, reference_spp=N, alpha=0.01``: ``local``
      is a Monte Carlo render of n spp, ``reference`` the expected image and V
      its per-sample variance (XYZ, from Mitsuba's ``moment`` integrator):
      see :mod:`lightcheck.ztest`. SSIM / FLIP are then checked only if given.

    Returns the :class:`lightcheck.result.Comparison`; fails the test (message
    with measured values and thresholds, artefacts written) if it fails.
    """
    state = plugin_of(request.config)
    counter = itertools.count()

    def compare(
        local,
        reference=None,
        ssim=None,
        flip=None,
        name=None,
        *,
        golden=None,
        ztest=False,
        variance=None,
        spp=None,
        reference_spp=None,
        alpha=None,
    ):
        regression = engine().regression
        i = next(counter)
        label = name or (request.node.name if i == 0 else f"{request.node.name}-{i + 1}")
        if reference is None and (golden is None or ztest):
            raise TypeError("lightcheck_compare needs a reference (or, without ztest, a golden)")
        if reference is not None:
            defaults = (None, None) if ztest else state.defaults
            case = regression.compare_images(local, reference, ssim, flip, name=label, defaults=defaults)
        else:
            case = Comparison(label, local=engine().storage.read_image(local, "local"))
        if ztest:
            if variance is None or spp is None:
                raise TypeError("lightcheck_compare(ztest=True) needs variance= and spp=")
            case = regression.with_ztest(
                case, case.local, reference, variance, int(spp), reference_spp, alpha
            )
        if golden is not None:
            path = beside_test(request.node, golden)
            update = state.update and state.may_store(case)
            case, lines = regression.with_golden(case, path, update)
            state.changed(request.node.nodeid, case.name, lines)
            if state.update and not update and (case.golden is None or not case.golden.passed):
                state.refuse(request.node.nodeid, case.name, refusal(path))
                case = case.but(notes=case.notes + (refusal(path),))
        case = state.finish(
            case, f"{request.node.nodeid}-{name}" if name else request.node.nodeid, request.node.nodeid
        )
        if not case.passed:
            pytest.fail(str(LightcheckFailure(case, state.summary_path)), pytrace=False)
        return case

    return compare


@dataclass
class SceneRunner:
    request: object
    done: bool = False
    result: object = None  # the first (local model's) comparison
    results: tuple = ()  # every renderer's, the first first

    def __call__(
        self,
        scene=None,
        ssim=None,
        flip=None,
        *,
        ztest=None,
        local=None,
        config=None,
        max_width=None,
        name=None,
        renderer=None,
    ):
        marker = self.request.node.get_closest_marker("lightcheck")
        kw = dict(marker.kwargs) if marker else {}
        if marker and marker.args and "scene" not in kw:
            kw["scene"] = marker.args[0]
        scene = scene or kw.get("scene")
        if scene is None:
            raise TypeError(
                "lightcheck_scene: no scene (pass scene= or use @pytest.mark.lightcheck(scene=...))"
            )
        ssim = kw.get("ssim") if ssim is None else ssim
        flip = kw.get("flip") if flip is None else flip
        ztest = kw.get("ztest") if ztest is None else ztest
        local = kw.get("local") if local is None else local
        config = kw.get("config") if config is None else config
        max_width = kw.get("max_width") if max_width is None else max_width
        renderer = renderer or kw.get("renderer") or plugin_of(self.request.config).renderer
        name = name or kw.get("name")
        path = beside_test(self.request.node, scene)
        state = plugin_of(self.request.config)
        ensure_variant(self.request.config)
        eng = engine()
        key = eng.goldens.case_key(name, config_key(config), renderer_key(local, self.request.node.name))
        if isinstance(config, str):
            config = eng.localmodel.PRESETS[config]
        options = state.options(max_width, ztest)
        cases = eng.regression.scene_cases(
            path,
            options,
            name=name or path.name,
            ssim=ssim,
            flip=flip,
            local=local,
            config=config,
            key=key,
            only=renderer,
        )
        label = f"{self.request.node.nodeid}-{name}" if name else self.request.node.nodeid
        cases = state.finish_all(
            cases, label, self.request.node.nodeid, update_scene=True, ztest=options.ztest
        )
        self.done, self.result, self.results = True, cases[0], cases
        fail_if_any(cases, state)
        return cases[0]


def beside_test(node, value) -> Path:
    """A path of a marker or fixture argument: relative ones are relative to the test file's folder."""
    path = Path(value)
    return path if path.is_absolute() else Path(node.path).parent / path


def config_key(config) -> str | None:
    """A local model configuration in a golden's name: the preset's name, or a hash of its fields."""
    if config is None or isinstance(config, str):
        return config
    return "config-" + hashlib.sha256(repr(config).encode()).hexdigest()[:8]


def renderer_key(local, test_name: str) -> str | None:
    """The user's own renderer in a golden's name: the function's name, the EXR's stem, or (an
    image passed in) the test's name."""
    if local is None:
        return None
    if callable(local):
        return getattr(local, "__name__", None) or type(local).__name__
    if isinstance(local, (str, Path)):
        return "image-" + Path(local).stem
    return "image-" + test_name


@pytest.fixture
def lightcheck_scene(request):
    """Check a scene file's local render against its reference: ``lightcheck_scene(scene=None, ...)``.

    Arguments default to the test's ``@pytest.mark.lightcheck(...)``: ``scene``
    (a path relative to the test file), ``ssim``, ``flip`` (default: the
    scene's ``[expect]``, then the plugin defaults), ``ztest``, ``local`` (an
    image, an EXR path or ``local(scene) -> image``: your own renderer instead
    of lightcheck's local model), ``config`` (a ``localmodel.LocalConfig`` or a
    preset name), ``max_width``, ``name``, ``renderer`` (check with this renderer only,
    e.g. ``"local"``; default: the local model, and GLSL with the scene's shaders where it
    has a ``[glsl]`` table and no ``local`` is given). Returns the local model's
    :class:`lightcheck.result.Comparison` (``runner.results``: every renderer's); fails
    the test if any renderer's fails, naming each renderer and its verdict.
    """
    runner = SceneRunner(request)
    request.node.stash[RUNNER] = runner
    return runner


RUNNER = pytest.StashKey[SceneRunner]()


@dataclass
class FakeRequest:
    """What SceneRunner needs of a fixture request, for a marked test without the fixture."""

    node: object

    @property
    def config(self):
        return self.node.config
