"""pytest plugin for lightcheck (registered through the ``pytest11`` entry point).

Keep a shading model honest in CI: local lighting model against the
physically based reference, with SSIM / FLIP thresholds, goldens and a
statistical test for Monte Carlo references. Documented in
``docs/pytest-plugin.md``; in short:

- ``pytest --lightcheck-scenes DIR``: every scene file (``*.toml``) under DIR
  becomes a test item: the local model against the reference, thresholds from
  the file's ``[expect]`` (unset keys: ``ssim >= 0.90``, ``flip <= 0.10``, or the
  ``lightcheck_default_ssim`` / ``lightcheck_default_flip`` ini options).
- ``lightcheck_compare(local, reference, ssim=..., flip=..., name=...)``: a
  fixture comparing two images (arrays or EXR paths); ``golden=PATH`` adds a
  golden check, ``ztest=True`` (with ``variance=``, ``spp=``) the z-test.
- ``@pytest.mark.lightcheck(scene="x.toml", ssim=0.95, flip=0.1)``: a test
  that checks a scene's two renders (after its body; or call the
  ``lightcheck_scene`` fixture to get the result and check more).
- On failure: the measured values next to the thresholds in the message;
  local.exr, reference.exr, diff.png, ssim.png, flip.png under
  ``--lightcheck-results DIR/<case>/``; an HTML page of the failures only in
  ``DIR/summary/index.html``.
- ``--lightcheck-update``: rewrite the goldens of failing (or missing) cases,
  and print what changed; a local render that fails its thresholds is not
  stored unless ``--lightcheck-update-failing`` is given.
- Under pytest-xdist (``-n N``) the workers send what they found with each
  test report (``report.lightcheck``: the golden changes and the pickled
  failing comparisons); the controller alone writes the failure page and
  the terminal summary.
- Relative paths (the marker's ``scene=``, the fixture's ``golden=``) are
  resolved against the test file's folder.
- ``--lightcheck-ztest``: per-pixel z-test of a fresh low-spp reference
  against the stored one and its variance image (``lightcheck.ztest``).

Importing this module imports pytest and :mod:`lightcheck.result` only; the
rendering side (Mitsuba, Dr.Jit, the metrics) is imported by :func:`_engine`
when a lightcheck test first runs, so a test run without lightcheck tests
does not pay for it. Mitsuba's variant is set (``llvm_ad_rgb``, or
``--lightcheck-variant``) only then, and only if the project has not set one.
"""

from __future__ import annotations

import copyreg
import functools
import hashlib
import io
import itertools
import pickle
import shutil
import tomllib
import types
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from lightcheck.result import DEFAULT_FLIP, DEFAULT_SSIM, Comparison

RESULTS_DEFAULT = "lightcheck-results"
SUMMARY_DIR = "summary"


# -- options ----------------------------------------------------------------------------


def pytest_addoption(parser):
    group = parser.getgroup("lightcheck", "lightcheck: shading model vs. physically based reference")
    group.addoption("--lightcheck-scenes", action="append", default=[], metavar="DIR",
                    help="turn every scene file (*.toml) under DIR into a test (repeatable)")
    group.addoption("--lightcheck-results", metavar="DIR", default=None,
                    help=f"write failing cases' images here, one folder per case, and "
                         f"{SUMMARY_DIR}/index.html (default: ./{RESULTS_DEFAULT})")
    group.addoption("--lightcheck-goldens", metavar="DIR", default=None,
                    help="keep the goldens of scene files here instead of next to each scene file")
    group.addoption("--lightcheck-update", action="store_true", default=False,
                    help="rewrite the goldens of failing (or missing) cases and print what changed")
    group.addoption("--lightcheck-update-failing", action="store_true", default=False,
                    help="with --lightcheck-update: store local renders that fail their thresholds "
                         "as goldens too (refused otherwise)")
    group.addoption("--lightcheck-ztest", action="store_true", default=False,
                    help="z-test a fresh low-spp reference against the stored one and its variance")
    group.addoption("--lightcheck-ztest-spp", type=int, default=None, metavar="N",
                    help="spp of the fresh render of --lightcheck-ztest (default: 2e6 samples / pixels)")
    group.addoption("--lightcheck-max-width", type=int, default=None, metavar="PX",
                    help="render scenes at most PX wide (aspect kept), e.g. for a fast CI")
    group.addoption("--lightcheck-variant", default=None, metavar="VARIANT",
                    help="Mitsuba variant, if the project has not set one (default llvm_ad_rgb)")
    parser.addini("lightcheck_default_ssim", f"SSIM threshold where none is set (default {DEFAULT_SSIM})",
                  default=str(DEFAULT_SSIM))
    parser.addini("lightcheck_default_flip", f"FLIP threshold where none is set (default {DEFAULT_FLIP})",
                  default=str(DEFAULT_FLIP))
    parser.addini("lightcheck_results", f"default of --lightcheck-results ({RESULTS_DEFAULT})",
                  default=RESULTS_DEFAULT)


# -- session state ------------------------------------------------------------------------


@dataclass
class _State:
    config: object
    scene_dirs: list[Path]
    results: Path
    goldens: Path | None
    update: bool
    update_failing: bool
    ztest: bool
    ztest_spp: int | None
    max_width: int | None
    defaults: tuple
    failures: list = field(default_factory=list)   # result.Comparison
    changes: list = field(default_factory=list)    # (case name, line)
    refused: list = field(default_factory=list)    # (case name, line): goldens not stored
    folders: set = field(default_factory=set)
    by_node: dict = field(default_factory=dict)    # nodeid -> what a worker reports (_Record)
    summary_written: Path | None = None
    summary_error: str | None = None

    @property
    def is_worker(self) -> bool:
        """A pytest-xdist worker: it reports to the controller, which writes the summaries."""
        return hasattr(self.config, "workerinput")

    def options(self, max_width=None, ztest=None):
        return _engine().regression.SceneOptions(goldens_dir=self.goldens,
                                                 max_width=max_width or self.max_width,
                                                 ztest=self.ztest if ztest is None else bool(ztest),
                                                 ztest_spp=self.ztest_spp, defaults=self.defaults)

    def folder_for(self, label: str) -> Path:
        base = _engine().storage.safe_name(label)
        name, i = base, 2
        while name in self.folders:
            name, i = f"{base}-{i}", i + 1
        self.folders.add(name)
        return self.results / name

    def record(self, nodeid: str) -> "_Record":
        return self.by_node.setdefault(nodeid, _Record())

    def changed(self, nodeid: str, name: str, lines) -> None:
        pairs = [(name, line) for line in lines]
        self.changes += pairs
        self.record(nodeid).changes += pairs

    def refuse(self, nodeid: str, name: str, line: str) -> None:
        self.refused.append((name, line))
        self.record(nodeid).refused.append((name, line))

    def may_store(self, c: Comparison) -> bool:
        """--lightcheck-update stores a local render only if it passes its thresholds
        (or --lightcheck-update-failing says to store it anyway)."""
        return self.update_failing or c.thresholds_passed

    def finish(self, c: Comparison, label: str, nodeid: str, update_scene: bool = False,
               ztest: bool = False) -> Comparison:
        """Record ``c``: update goldens (with the flag), write the artefacts of a failure."""
        engine = _engine()
        c = c.but(nodeid=nodeid)
        if self.update and update_scene:
            c, lines = engine.regression.update_goldens(c, ztest=ztest,
                                                        store_failing=self.update_failing)
            self.changed(nodeid, c.name, lines)
            if not c.thresholds_passed:
                c = c.but(notes=c.notes + ("--lightcheck-update rewrites goldens, not thresholds: "
                                           "the local model or the scene's [expect] must change",))
            if c.goldens is not None and (c.golden is None or not c.golden.passed):
                self.refuse(nodeid, c.name, _refusal(c.goldens.local))
                c = c.but(notes=c.notes + (_refusal(c.goldens.local),))
        folder = self.folder_for(label)
        if c.passed:
            _remove_stale_case(folder)
            return c
        c = _with_golden_images(c)
        c = c.but(artefacts=tuple(engine.storage.write_artefacts(folder, c)))
        c = _copy_golden(c, folder)
        self.failures.append(c)
        if self.is_worker:
            self.record(nodeid).failures.append(str(_pickle_case(c, folder)))
        return c

    @property
    def summary_path(self) -> Path:
        return self.results / SUMMARY_DIR / "index.html"


@dataclass
class _Record:
    """What one test found, sent from an xdist worker to the controller as ``report.lightcheck``."""
    changes: list = field(default_factory=list)
    refused: list = field(default_factory=list)
    failures: list = field(default_factory=list)   # paths of pickled comparisons

    def as_dict(self) -> dict:
        return {"changes": [list(p) for p in self.changes],
                "refused": [list(p) for p in self.refused], "failures": list(self.failures)}


def _refusal(golden: Path) -> str:
    return (f"{golden}: not stored: the local render fails its thresholds "
            "(--lightcheck-update-failing stores it anyway)")


def _with_golden_images(c: Comparison) -> Comparison:
    """A failing golden check adds golden.png and golden-diff.png (|local - golden|) to the images."""
    check = c.golden
    if check is None or check.passed or c.local is None or not Path(check.path).is_file():
        return c
    engine = _engine()
    golden = engine.storage.read_image(check.path, "golden")
    extra = dict(c.extra_images, **{"golden.png": engine.colormaps.srgb8(golden)})
    if golden.shape == c.local.shape:
        diff = abs(c.local.astype("float64") - golden).mean(axis=-1)
        extra["golden-diff.png"] = engine.colormaps.error_map(diff).image
    return c.but(extra_images=extra)


def _copy_golden(c: Comparison, folder: Path) -> Comparison:
    """The failing golden itself (linear EXR) beside the other artefacts, as golden.exr."""
    check = c.golden
    if check is None or check.passed or not Path(check.path).is_file():
        return c
    copy = folder / "golden.exr"
    shutil.copyfile(check.path, copy)
    return c.but(artefacts=c.artefacts + (copy,))


# -- sending comparisons from xdist workers ------------------------------------------------

#: A failing comparison pickled beside its artefacts by a worker, read (and removed) by the controller.
PICKLE = ".lightcheck-case.pickle"


def _mapping_proxy(items: dict):
    return types.MappingProxyType(items)


def _pickle_case(c: Comparison, folder: Path) -> Path:
    """Pickle ``c`` (its read-only mappings as dicts) to ``folder``; returns the file."""
    buffer = io.BytesIO()
    pickler = pickle.Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.dispatch_table = copyreg.dispatch_table.copy()
    pickler.dispatch_table[types.MappingProxyType] = lambda m: (_mapping_proxy, (dict(m),))
    pickler.dump(c)
    return _engine().storage.write_bytes(folder / PICKLE, buffer.getvalue())


def _unpickle_case(path: str) -> Comparison | None:
    path = Path(path)
    try:
        with path.open("rb") as f:
            c = pickle.load(f)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
        return None
    path.unlink(missing_ok=True)
    return c


_STATE = pytest.StashKey[_State]()


def _state(config) -> _State:
    return config.stash[_STATE]


def _resolve(config, value: str) -> Path:
    path = Path(value)
    return path if path.is_absolute() else Path(config.invocation_params.dir) / path


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "lightcheck(scene, ssim=None, flip=None, ztest=False, local=None, config=None, "
        "max_width=None, name=None): check a scene file's local render against its reference "
        "after the test body. scene: a path relative to the test file; ssim (at least) and flip "
        "(at most) default to the scene's [expect]; local: your renderer, local(scene) -> "
        "image; config: a preset name or LocalConfig; name: keys the case's golden. "
        "More: python -c 'import lightcheck.pytest_plugin as p; help(p)'")
    dirs = []
    for value in config.getoption("lightcheck_scenes") or []:
        path = _resolve(config, value).resolve()
        if not path.is_dir():
            raise pytest.UsageError(f"--lightcheck-scenes {value}: no such folder")
        dirs.append(path)
    results = config.getoption("lightcheck_results") or config.getini("lightcheck_results")
    goldens = config.getoption("lightcheck_goldens")
    try:
        defaults = (float(config.getini("lightcheck_default_ssim")),
                    float(config.getini("lightcheck_default_flip")))
    except ValueError as exc:
        raise pytest.UsageError(f"lightcheck_default_ssim / lightcheck_default_flip: {exc}") from None
    config.stash[_STATE] = _State(
        config=config, scene_dirs=dirs, results=_resolve(config, results),
        goldens=_resolve(config, goldens) if goldens else None,
        update=config.getoption("lightcheck_update"),
        update_failing=config.getoption("lightcheck_update_failing"),
        ztest=config.getoption("lightcheck_ztest"),
        ztest_spp=config.getoption("lightcheck_ztest_spp"),
        max_width=config.getoption("lightcheck_max_width"), defaults=defaults)
    if not config.stash[_STATE].is_worker:
        config.pluginmanager.register(_Gatherer(config.stash[_STATE]), "lightcheck-gatherer")
    # collect the scene folders even where the command line and testpaths do not reach
    args = [Path(a.split("::")[0]).resolve() for a in config.args]
    for path in dirs:
        if not any(path == a or a in path.parents for a in args):
            config.args.append(str(path))


@functools.cache
def _engine():
    """lightcheck's rendering side, imported on first use (about a second: Mitsuba, SciPy, FLIP)."""
    from lightcheck import colormaps, goldens, regression, report, session, storage

    return types.SimpleNamespace(colormaps=colormaps, goldens=goldens, regression=regression,
                                 report=report, session=session, storage=storage)


def _variant(config) -> str:
    """Set Mitsuba's variant if nobody has (the project's choice wins); return it.

    A variant the renderers cannot run on here (``cuda_ad_rgb`` without a GPU,
    ``scalar_rgb``...) fails the test with the one line that says why."""
    from lightcheck.scenes.runtime import RuntimeSetupError

    try:
        return _engine().session.ensure(config.getoption("lightcheck_variant") or None)
    except RuntimeSetupError as exc:
        pytest.fail(f"lightcheck: {exc}", pytrace=False)


def _remove_stale_case(folder: Path) -> None:
    """A case that passes now drops the artefacts an earlier failing run left (ours only)."""
    if (folder / "case.json").is_file():
        shutil.rmtree(folder, ignore_errors=True)


# -- the scene-folder mode -----------------------------------------------------------------


def _looks_like_scene(path: Path) -> bool:
    """A TOML file in a scene folder is a scene if it has a table of the scene format (other than
    ``title`` / ``description``) or a near miss of one (``[camra]``, ``[[object]]``: the item then
    fails with the scene error), or does not parse at all."""
    if path.name == "pyproject.toml":
        return False
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError):
        return False
    except tomllib.TOMLDecodeError:
        return True  # a broken scene file: the item reports it
    from lightcheck.scenes import hints

    tables = [k for k in hints.top_level_keys() if k not in ("title", "description")]
    return any(key in tables or hints.closest(key, tables) for key in data)


def pytest_collect_file(file_path, parent):
    if file_path.suffix.lower() not in (".toml", ".gltf", ".glb", ".obj"):
        return None
    state = parent.config.stash.get(_STATE, None)
    if state is None or not state.scene_dirs:
        return None
    resolved = file_path.resolve()
    if file_path.suffix == ".toml":
        looks = _looks_like_scene
    else:  # an asset, as if imported (docs/import.md)
        from lightcheck.scenes.importers import looks_like_asset as looks
    if any(d == resolved.parent or d in resolved.parents for d in state.scene_dirs) \
            and looks(resolved):
        return SceneFile.from_parent(parent, path=file_path)
    return None


class LightcheckFailure(Exception):
    """A lightcheck case failed; ``str()`` is its message."""

    def __init__(self, case, summary: Path | None = None):
        self.case = case
        text = case.message()
        if summary is not None:
            text += f"\n  summary of the failures: {summary}"
        super().__init__(text)


class SceneRefused(Exception):
    """The scene file breaks the format; ``str()`` is the one-line error (file: key: reason)."""


class SceneFile(pytest.File):
    def collect(self):
        yield SceneItem.from_parent(self, name=self.path.stem)


class SceneItem(pytest.Item):
    """One scene file: its local render against its reference, thresholds from its [expect]."""

    def runtest(self):
        state = _state(self.config)
        _variant(self.config)
        case = _engine().regression.scene_case(self.path, state.options(), name=self.path.name)
        refused = [p for p in case.problems if p.kind == p.SCENE_REFUSED]
        if refused:
            raise SceneRefused(refused[0].text)
        root = Path(self.config.rootpath)
        try:
            label = str(self.path.with_suffix("").relative_to(root))
        except ValueError:
            label = self.path.stem
        case = state.finish(case, label, self.nodeid, update_scene=True, ztest=state.ztest)
        if not case.passed:
            raise LightcheckFailure(case, state.summary_path)

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, (LightcheckFailure, SceneRefused)):
            return str(excinfo.value)
        if type(excinfo.value).__name__ == "RuntimeSetupError":  # lightcheck.scenes.runtime's
            return f"lightcheck: {excinfo.value}"
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self):
        return self.path, None, f"lightcheck scene {self.path.name}"


# -- fixtures and the marker -------------------------------------------------------------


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
    state = _state(request.config)
    counter = itertools.count()

    def compare(local, reference=None, ssim=None, flip=None, name=None, *, golden=None,
                ztest=False, variance=None, spp=None, reference_spp=None, alpha=None):
        regression = _engine().regression
        i = next(counter)
        label = name or (request.node.name if i == 0 else f"{request.node.name}-{i + 1}")
        if reference is None and (golden is None or ztest):
            raise TypeError("lightcheck_compare needs a reference (or, without ztest, a golden)")
        if reference is not None:
            defaults = (None, None) if ztest else state.defaults
            case = regression.compare_images(local, reference, ssim, flip, name=label,
                                             defaults=defaults)
        else:
            case = Comparison(label, local=_engine().storage.read_image(local, "local"))
        if ztest:
            if variance is None or spp is None:
                raise TypeError("lightcheck_compare(ztest=True) needs variance= and spp=")
            case = regression.with_ztest(case, case.local, reference, variance, int(spp),
                                         reference_spp, alpha)
        if golden is not None:
            path = _beside_test(request.node, golden)
            update = state.update and state.may_store(case)
            case, lines = regression.with_golden(case, path, update)
            state.changed(request.node.nodeid, case.name, lines)
            if state.update and not update and (case.golden is None or not case.golden.passed):
                state.refuse(request.node.nodeid, case.name, _refusal(path))
                case = case.but(notes=case.notes + (_refusal(path),))
        case = state.finish(case, f"{request.node.nodeid}-{name}" if name else request.node.nodeid,
                     request.node.nodeid)
        if not case.passed:
            pytest.fail(str(LightcheckFailure(case, state.summary_path)), pytrace=False)
        return case

    return compare


@dataclass
class _SceneRunner:
    request: object
    done: bool = False
    result: object = None

    def __call__(self, scene=None, ssim=None, flip=None, *, ztest=None, local=None, config=None,
                 max_width=None, name=None):
        marker = self.request.node.get_closest_marker("lightcheck")
        kw = dict(marker.kwargs) if marker else {}
        if marker and marker.args and "scene" not in kw:
            kw["scene"] = marker.args[0]
        scene = scene or kw.get("scene")
        if scene is None:
            raise TypeError("lightcheck_scene: no scene (pass scene= or use "
                            "@pytest.mark.lightcheck(scene=...))")
        ssim = kw.get("ssim") if ssim is None else ssim
        flip = kw.get("flip") if flip is None else flip
        ztest = kw.get("ztest") if ztest is None else ztest
        local = kw.get("local") if local is None else local
        config = kw.get("config") if config is None else config
        max_width = kw.get("max_width") if max_width is None else max_width
        name = name or kw.get("name")
        path = _beside_test(self.request.node, scene)
        state = _state(self.request.config)
        _variant(self.request.config)
        engine = _engine()
        key = engine.goldens.case_key(name, _config_key(config),
                                      _renderer_key(local, self.request.node.name))
        if isinstance(config, str):
            config = engine.regression.localmodel.PRESETS[config]
        options = state.options(max_width, ztest)
        case = engine.regression.scene_case(path, options, name=name or path.name, ssim=ssim,
                                            flip=flip, local=local, config=config, key=key)
        label = f"{self.request.node.nodeid}-{name}" if name else self.request.node.nodeid
        case = state.finish(case, label, self.request.node.nodeid, update_scene=True, ztest=options.ztest)
        self.done, self.result = True, case
        if not case.passed:
            pytest.fail(str(LightcheckFailure(case, state.summary_path)), pytrace=False)
        return case


def _beside_test(node, value) -> Path:
    """A path of a marker or fixture argument: relative ones are relative to the test file's folder."""
    path = Path(value)
    return path if path.is_absolute() else Path(node.path).parent / path


def _config_key(config) -> str | None:
    """A local model configuration in a golden's name: the preset's name, or a hash of its fields."""
    if config is None or isinstance(config, str):
        return config
    return "config-" + hashlib.sha256(repr(config).encode()).hexdigest()[:8]


def _renderer_key(local, test_name: str) -> str | None:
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
    preset name), ``max_width``, ``name``. Returns the
    :class:`lightcheck.result.Comparison`; fails the test if it fails.
    """
    runner = _SceneRunner(request)
    request.node.stash[_RUNNER] = runner
    return runner


_RUNNER = pytest.StashKey[_SceneRunner]()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    result = yield
    marker = item.get_closest_marker("lightcheck")
    if marker is not None and isinstance(item, pytest.Function):
        runner = item.stash.get(_RUNNER, None)
        if runner is None:
            runner = _SceneRunner(_FakeRequest(item))
        if not runner.done:
            runner()
    return result


@dataclass
class _FakeRequest:
    """What _SceneRunner needs of a fixture request, for a marked test without the fixture."""
    node: object

    @property
    def config(self):
        return self.node.config


# -- reporting --------------------------------------------------------------------------------


def pytest_sessionstart(session):
    """The results folder shows this run's failures only: drop the case folders of the last run."""
    state = session.config.stash.get(_STATE, None)
    if state is None or not state.results.is_dir() or hasattr(session.config, "workerinput"):
        return
    for child in state.results.iterdir():
        if child.is_dir() and child.name != SUMMARY_DIR:
            _remove_stale_case(child)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """On an xdist worker: attach what the test found to its report, for the controller."""
    report = yield
    state = item.config.stash.get(_STATE, None)
    if state is not None and state.is_worker:
        record = state.by_node.pop(item.nodeid, None)
        if record is not None:
            report.lightcheck = record.as_dict()
    return report


@dataclass
class _Gatherer:
    """A plugin of the xdist controller (and of a single-process run, where it finds nothing):
    gathers the records the workers attach to their reports."""
    state: _State

    def pytest_runtest_logreport(self, report):
        data = getattr(report, "lightcheck", None)
        if not isinstance(data, dict):
            return
        self.state.changes += [tuple(p) for p in data.get("changes", [])]
        self.state.refused += [tuple(p) for p in data.get("refused", [])]
        for path in data.get("failures", []):
            case = _unpickle_case(path)
            if case is not None:
                self.state.failures.append(case)


def pytest_sessionfinish(session, exitstatus):
    """The failure page, written once: by the controller under xdist, never by a worker."""
    state = session.config.stash.get(_STATE, None)
    if state is None or state.is_worker:
        return
    summary_dir = state.results / SUMMARY_DIR
    if not state.failures:
        if (summary_dir / "index.html").is_file():
            shutil.rmtree(summary_dir, ignore_errors=True)  # last run's page; nothing fails now
        return
    try:
        state.summary_written = _write_summary(state.failures, summary_dir)
    except Exception as exc:  # the summary is a convenience: never hide the test results
        state.summary_error = f"{type(exc).__name__}: {exc}"


def _write_summary(cases, out_dir: Path) -> Path:
    return _engine().report.failure_summary(cases, out_dir, title="lightcheck: failed cases")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    state = config.stash.get(_STATE, None)
    if state is None or state.is_worker or not (state.failures or state.changes or state.refused):
        return
    tr = terminalreporter
    tr.write_sep("-", "lightcheck")
    if state.changes:
        tr.write_line(f"--lightcheck-update changed {len(state.changes)} golden file(s):")
        for name, line in sorted(state.changes, key=lambda p: p[0]):
            tr.write_line(f"  {name}: {line}")
    if state.refused:
        tr.write_line(f"--lightcheck-update refused {len(state.refused)} golden file(s):")
        for name, line in sorted(state.refused, key=lambda p: p[0]):
            tr.write_line(f"  {name}: {line}")
    if state.failures:
        tr.write_line(f"{len(state.failures)} failing case(s); images in {state.results}/:")
        for case in sorted(state.failures, key=lambda c: c.nodeid or c.name):
            first = case.failure_lines()[0] if case.failure_lines() else "failed"
            where = f"{case.directory.name}/" if case.directory else case.name
            tr.write_line(f"  {where}  {first}")
        if state.summary_written:
            tr.write_line(f"summary of the failures: {state.summary_written}")
        elif state.summary_error:
            tr.write_line(f"could not write the HTML summary: {state.summary_error}")


def pytest_report_header(config):
    state = config.stash.get(_STATE, None)
    if state is None or not state.scene_dirs:
        return None
    extra = []
    if state.update:
        extra.append("update goldens")
    if state.ztest:
        extra.append("z-test")
    tail = f" ({', '.join(extra)})" if extra else ""
    return f"lightcheck: scenes from {', '.join(map(str, state.scene_dirs))}{tail}"

