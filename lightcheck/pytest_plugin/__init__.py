"""pytest plugin for lightcheck (registered through the ``pytest11`` entry point).

Keep a shading model honest in CI: local lighting model against the
physically based reference, with SSIM / FLIP thresholds, goldens and a
statistical test for Monte Carlo references. Documented in
``docs/pytest-plugin.md``; in short:

- ``pytest --lightcheck-scenes DIR``: every scene file (``*.toml``) under DIR
  becomes a test item: the local model against the reference, thresholds from
  the file's ``[expect]`` (unset keys: ``ssim >= 0.90``, ``flip <= 0.10``, or the
  ``lightcheck_default_ssim`` / ``lightcheck_default_flip`` ini options); a scene
  with a ``[glsl]`` table is checked with its shaders' GLSL render too, and the
  item fails if either fails (``--lightcheck-renderer local``: the local model only).
- ``lightcheck_compare(local, reference, ssim=..., flip=..., name=...)``: a
  fixture comparing two images (arrays or EXR paths); ``golden=PATH`` adds a
  golden check, ``ztest=True`` (with ``variance=``, ``spp=``) the z-test.
- ``@pytest.mark.lightcheck(scene="x.toml", ssim=0.95, flip=0.1)``: a test
  that checks a scene's two renders (after its body; or call the
  ``lightcheck_scene`` fixture to get the result and check more).
- Every case, passing or not: its figures and thresholds in ``DIR/results.json`` and as
  JUnit XML properties; the terminal summary shows the worst margins.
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

The package, as pytest-mpl is built: this module holds the two hooks pytest
needs before there is a plugin object (``pytest_addoption``, ``pytest_configure``)
and exposes the fixtures; ``pytest_configure`` registers one
:class:`~lightcheck.pytest_plugin.plugin.LightcheckPlugin`, which holds the
run's state and every other hook. Beside it:

- :mod:`.options` -- the command-line and ini options, read once;
- :mod:`.plugin` -- the plugin object: state, recording a case (goldens,
  artefacts), the hooks (collection, the marker, reporting, the failure page);
- :mod:`.items` -- the scene-folder mode's items and the failure exceptions;
- :mod:`.fixtures` -- ``lightcheck_compare``, ``lightcheck_scene`` and the marker's runner;
- :mod:`.artefacts` -- a failing case's golden images beside its artefacts;
- :mod:`.results` -- every case's record: ``results.json``, the JUnit XML properties,
  the terminal summary's counts (xfail as pytest counts it) and worst margins;
- :mod:`.xdist` -- what a pytest-xdist worker sends the controller;
- :mod:`.engine` -- the rendering side, imported on first use; :mod:`.stash`
  -- where the plugin object is found from a ``config``.

Importing this package imports pytest and :mod:`lightcheck.result` only; the
rendering side (Mitsuba, Dr.Jit, the metrics) is imported by
:func:`.engine.engine` when a lightcheck test first runs, so a test run
without lightcheck tests does not pay for it. Mitsuba's variant is set
(``llvm_ad_rgb``, or ``--lightcheck-variant``) only then, and only if the
project has not set one.
"""

from __future__ import annotations

from .fixtures import lightcheck_compare, lightcheck_scene
from .items import LightcheckFailure, SceneFile, SceneItem, SceneRefused
from .options import RESULTS_DEFAULT, SUMMARY_DIR, add_options
from .plugin import LightcheckPlugin
from .xdist import PICKLE

__all__ = [
    "lightcheck_compare",
    "lightcheck_scene",
    "LightcheckFailure",
    "SceneFile",
    "SceneItem",
    "SceneRefused",
    "LightcheckPlugin",
    "RESULTS_DEFAULT",
    "SUMMARY_DIR",
    "PICKLE",
]


def pytest_addoption(parser):
    add_options(parser)


def pytest_configure(config):
    """Register the marker and the one plugin object of this run (``"lightcheck-plugin"``)."""
    config.addinivalue_line(
        "markers",
        "lightcheck(scene, ssim=None, flip=None, ztest=False, local=None, config=None, "
        "max_width=None, name=None, renderer=None): check a scene file's local render (and its "
        "[glsl] shaders' render, if it has a [glsl] table) against its reference after the test body. "
        "scene: a path relative to the test file; ssim (at least) and flip "
        "(at most) default to the scene's [expect]; local: your renderer, local(scene) -> "
        "image; config: a preset name or LocalConfig; name: keys the case's golden; renderer: "
        "check with that one only (e.g. local). "
        "More: python -c 'import lightcheck.pytest_plugin as p; help(p)'",
    )
    LightcheckPlugin.from_config(config).register()
