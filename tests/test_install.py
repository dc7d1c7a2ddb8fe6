"""A non-editable install works in a project that has packages named like lightcheck's folders.

The repository keeps ``scenes/``, ``localmodel/`` and ``reference/`` at its top
level, but they are installed as ``lightcheck.scenes``, ``lightcheck.localmodel``
and ``lightcheck.reference`` (pyproject's ``package-dir``). A user project with
its own ``scenes`` / ``reference`` / ``localmodel`` packages must keep them and
still run the pytest plugin: the failure this guards against was
``INTERNALERROR> ModuleNotFoundError: No module named 'scenes.runtime'``.

The checkout is built into a folder with ``pip install --no-deps --target``
(a real wheel, not the editable install), which goes first on ``PYTHONPATH``
of a pytest run inside the user's project. That run is the done-when of
issue 14: ``pytest -n 2`` (pytest-xdist) with the plugin, a failing scene
giving the summary page, and the goldens of a marker test with the user's
own renderer kept apart from the folder mode's.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import INNER_PYTEST
from test_pytest_plugin import SPHERE

pytestmark = pytest.mark.slow  # a wheel built and installed, and pytest run on it (~25 s)

ROOT = Path(__file__).resolve().parent.parent

USER_TEST = """
import numpy as np
import pytest

import localmodel
import reference
import scenes


def test_the_projects_own_packages_are_its_own():
    assert scenes.OWNER == reference.OWNER == localmodel.OWNER == "the user's project"


def test_lightcheck_is_the_built_wheel():
    import lightcheck
    import lightcheck.scenes
    assert "site" in lightcheck.__file__ and "__editable__" not in lightcheck.__file__
    assert lightcheck.scenes.__file__.startswith(lightcheck.__file__.rsplit("/", 1)[0])


def test_the_fixture_works(lightcheck_compare):
    image = np.full((16, 16, 3), 0.25, np.float32)
    assert lightcheck_compare(image, image, ssim=0.99).passed


def grey(scene):  # the user's own (flat grey) renderer for a marker test
    w, h = scene.camera.resolution
    return np.full((h, w, 3), 0.2, np.float32)


@pytest.mark.lightcheck(scene="checks/clay.toml", name="mine", local=grey, ssim=0.0, flip=1.0)
def test_marker_with_own_renderer():
    pass
"""


@pytest.fixture(scope="module")
def wheel_site(tmp_path_factory) -> Path:
    site = tmp_path_factory.mktemp("site")
    build = tmp_path_factory.mktemp("build")
    # a copy of the sources: setuptools' build/ folder must not go stale in the checkout
    source = build / "source"
    shutil.copytree(
        ROOT,
        source,
        ignore=shutil.ignore_patterns(
            ".venv",
            ".git",
            "build",
            "*.egg-info",
            "reports",
            ".cache",
            "golden",
            "__pycache__",
            "node_modules",
        ),
    )
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site), str(source)],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, TMPDIR=str(build)),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (site / "lightcheck" / "scenes" / "runtime.py").is_file()
    assert not (site / "scenes").exists() and not (site / "reference").exists()
    return site


def run_pytest(project: Path, site: Path, *args) -> tuple[int, str]:
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(site), str(project)]),
        LIGHTCHECK_CACHE=str(project / "cache"),
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            *INNER_PYTEST,
            "--rootdir",
            str(project),
            "--lightcheck-scenes",
            "checks",
            *args,
        ],
        cwd=project,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    out = proc.stdout + proc.stderr
    assert "INTERNALERROR" not in out, out[-3000:]
    return proc.returncode, out


def test_a_user_project_with_its_own_scenes_package(wheel_site, tmp_path):
    """The done-when of issue 14: the plugin from the wheel under ``pytest -n 2`` in a project with
    its own ``scenes`` package; a failing scene gives the summary page; marker and folder goldens
    stay apart."""
    for name in ("scenes", "reference", "localmodel"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text('OWNER = "the user\'s project"\n')
    (tmp_path / "test_user.py").write_text(USER_TEST)
    (tmp_path / "checks").mkdir()
    clay = SPHERE.replace("COLOR", "6.0, 6.0, 6.0").format(expect="[expect]\nssim = 0.5\nflip = 0.5\n")
    (tmp_path / "checks" / "clay.toml").write_text(clay)

    code, out = run_pytest(tmp_path, wheel_site, "-n", "2", "--lightcheck-update", "test_user.py")
    assert code == 0, out[-3000:]
    assert "5 passed" in out, out[-3000:]
    goldens = sorted(p.name for p in (tmp_path / "checks").glob("*.golden.exr"))
    assert goldens == ["clay.golden.exr", "clay.mine.grey.golden.exr"], goldens
    folder_golden = (tmp_path / "checks" / "clay.golden.exr").read_bytes()

    # without --update, and with a failing scene beside: the five pass against their goldens,
    # which stay as they were, and the summary page is written by the controller (one run of
    # three processes, not two: a run of the five alone asserted nothing this one does not)
    strict = clay.replace("ssim = 0.5", "ssim = 0.999").replace('preset = "physical"', 'preset = "classic"')
    (tmp_path / "checks" / "strict.toml").write_text(strict)
    code, out = run_pytest(tmp_path, wheel_site, "-n", "2", "test_user.py")
    assert code == 1 and "1 failed, 5 passed" in out, out[-3000:]
    assert (tmp_path / "checks" / "clay.golden.exr").read_bytes() == folder_golden
    assert "golden file(s)" not in out, out[-3000:]  # nothing updated
    page = tmp_path / "lightcheck-results" / "summary" / "index.html"
    assert page.is_file(), out[-3000:]
    assert "strict.toml" in page.read_text() and f"summary of the failures: {page}" in out


def test_python_dash_m_lightcheck_from_the_wheel(wheel_site, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(wheel_site))
    proc = subprocess.run(
        [sys.executable, "-m", "lightcheck", "--version"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("lightcheck 0.1.0 (mitsuba ")
    assert (wheel_site / "lightcheck" / "cli" / "__init__.py").is_file()


HELP_END = "-- end of a help text --"
SUBCOMMANDS = ("check", "render", "compare", "ablate", "report")
#: each subcommand's ``--help`` (argv), from the wheel's lightcheck, each ended by HELP_END
HELP_TEXTS = f"""
import sys
import lightcheck.cli
site, commands = sys.argv[1], sys.argv[2:]
assert lightcheck.cli.__file__.startswith(site), lightcheck.cli.__file__  # the wheel's, not the checkout's
for command in commands:
    try:
        lightcheck.cli.main([command, "--help"])
    except SystemExit as exc:
        assert exc.code == 0, (command, exc.code)
    else:
        raise AssertionError(command + " --help did not exit")
    print({HELP_END!r}, flush=True)
"""


def test_the_docs_the_cli_names_ship_in_the_wheel(wheel_site, tmp_path):
    """Every doc of the checkout is in the wheel (``lightcheck/docs``), ``--help`` names that
    folder, and every ``docs/NAME.md`` a ``--help`` text points to is there (docs/architecture.md,
    "Where the docs are")."""
    installed = wheel_site / "lightcheck" / "docs"
    for doc in (ROOT / "docs").rglob("*"):
        if doc.is_file():
            shipped = installed / doc.relative_to(ROOT / "docs")
            assert shipped.is_file() and shipped.read_bytes() == doc.read_bytes(), doc.name
    env = dict(os.environ, PYTHONPATH=str(wheel_site))
    # `lightcheck --help` as a user types it, then the subcommands' in one more interpreter
    # (``main``, as the console script calls it), not one each: five Mitsuba start-ups fewer
    texts = []
    for argv in (["-m", "lightcheck", "--help"], ["-c", HELP_TEXTS, str(wheel_site), *SUBCOMMANDS]):
        proc = subprocess.run(
            [sys.executable, *argv], cwd=tmp_path, capture_output=True, text=True, timeout=60, env=env
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        texts += proc.stdout.split(HELP_END)
    assert texts[-1].strip() == "" and len(texts) == 1 + len(SUBCOMMANDS) + 1, texts[-1][-500:]
    named = set()
    for text in texts[:-1]:
        text = " ".join(text.split())  # argparse wraps lines
        assert f"docs/NAME.md: the documentation, installed in {installed}" in text, text[-500:]
        named |= set(re.findall(r"docs/([\w-]+\.md)", text)) - {"NAME.md"}
    assert "scene-format.md" in named and "limits.md" in named
    for name in named:
        assert (installed / name).is_file(), name


API_SESSION = """
import os, sys
import lightcheck

assert "site" in lightcheck.__file__ and "mitsuba" not in sys.modules  # nothing heavy yet
scene = lightcheck.load("checks/clay.toml")
c = lightcheck.compare(scene, resolution=(32, 24))
page = c._repr_html_()  # what a notebook shows
assert page.count("<img") == 3 and "ssim" in page, page[:500]
written = c.save("saved")
print("passed" if c.passed else "failed", sorted(os.listdir("saved")))
from lightcheck.scene_options import InputError

try:
    lightcheck.render(scene, spp=0)
except InputError as exc:
    print("refused:", exc)
"""


def test_the_new_user_flow_api_and_report_at_three_widths(wheel_site, tmp_path):
    """The rest of issue 24's new-user flow, from the wheel: the API in a plain interpreter (a
    notebook's session: a comparison, its HTML, its files, a bad option refused in one line),
    then ``lightcheck report`` of the project's own scenes (its GLSL shaders included) opened in
    Chromium at 1024, 1280 and 1600 px: no two texts of a card overlap
    (tests/layout_helpers.py, which tests/test_report_layout.py shows can fail)."""
    from playwright.sync_api import sync_playwright

    from layout_helpers import page_overlaps
    from test_browser import ARGS, chromium

    checks = tmp_path / "checks"
    checks.mkdir()
    clay = SPHERE.replace("COLOR", "6.0, 6.0, 6.0").format(expect="[expect]\nssim = 0.5\nflip = 0.5\n")
    (checks / "clay.toml").write_text(clay)
    for name in ("ellipsoid.toml", "blinn_phong.vert", "blinn_phong.frag"):  # the user's own shaders
        shutil.copy(ROOT / "docs" / "examples" / "glsl" / name, checks / name)
    env = dict(os.environ, PYTHONPATH=str(wheel_site), LIGHTCHECK_CACHE=str(tmp_path / "cache"))

    proc = subprocess.run(
        [sys.executable, "-c", API_SESSION],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("passed [") and "'local.exr'" in lines[0] and "'case.json'" in lines[0], lines
    assert lines[1].startswith("refused: ") and "spp" in lines[1] and "\n" not in lines[1], lines

    proc = subprocess.run(
        [sys.executable, "-m", "lightcheck", "report", "checks", "--resolution", "48x36", "--out", "report"]
        + ["--no-fit", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    index = tmp_path / "report" / "index.html"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium(), args=ARGS)
        try:
            for width in (1024, 1280, 1600):
                page = browser.new_page(viewport={"width": width, "height": 900}, device_scale_factor=1)
                page.goto(index.resolve().as_uri())
                page.wait_for_function("document.getElementById('lc-status').dataset.loaded === 'true'")
                status = page.locator("#lc-status")
                assert json.loads(status.get_attribute("data-broken")) == []
                assert page.locator("article.card").count() == 2
                assert page.locator("th.glsl").count() == 1  # the user's shaders' column
                assert page_overlaps(page) == [], width
                page.close()
        finally:
            browser.close()


def test_the_wheel_has_every_module_and_no_test_support(wheel_site, tmp_path):
    """Every module of the checkout's ``lightcheck/`` (its folders: docs/architecture.md, "The
    floors") is in the wheel, the test support (``testkit/``: faults, glsl_agreement) is not, and
    the documented flat paths import from the wheel as the folders' modules."""
    for path in (ROOT / "lightcheck").rglob("*.py"):
        if "__pycache__" not in path.parts:
            assert (wheel_site / path.relative_to(ROOT)).is_file(), path.relative_to(ROOT)
    shipped = {p.name for p in wheel_site.rglob("*.py")}
    assert not (wheel_site / "testkit").exists()
    assert not {"faults.py", "glsl_agreement.py"} & shipped
    code = (
        "import lightcheck, lightcheck.result, lightcheck.store.result, lightcheck.ablate.switches\n"
        "from lightcheck import compare\n"
        "from lightcheck.metrics import compare as metrics_compare\n"
        "from lightcheck.result import Comparison\n"
        "assert lightcheck.result is lightcheck.store.result\n"
        "assert Comparison is lightcheck.store.result.Comparison\n"
        "assert compare.__name__ == 'lightcheck.runs.compare' and callable(compare)\n"
        "assert metrics_compare.__module__ == 'lightcheck.figures.metrics'\n"
        "assert lightcheck.ablate.switches.__name__ == 'lightcheck.runs.ablate.switches'\n"
        "import importlib.util\n"
        "assert importlib.util.find_spec('testkit') is None\n"
        "print('ok')\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, PYTHONPATH=str(wheel_site)),
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]
