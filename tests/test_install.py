"""A non-editable install works in a project that has packages named like lightcheck's folders.

The repository keeps ``scenes/``, ``localmodel/`` and ``reference/`` at its top
level, but they are installed as ``lightcheck.scenes``, ``lightcheck.localmodel``
and ``lightcheck.reference`` (pyproject's ``package-dir``). A user project with
its own ``scenes`` / ``reference`` / ``localmodel`` packages must keep them and
still run the pytest plugin: the failure this guards against was
``INTERNALERROR> ModuleNotFoundError: No module named 'scenes.runtime'``.

The checkout is built into a folder with ``pip install --no-deps --target``
(a real wheel, not the editable install), which goes first on ``PYTHONPATH``
of a pytest run inside the user's project.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from test_pytest_plugin import SPHERE

ROOT = Path(__file__).resolve().parent.parent

USER_TEST = '''
import numpy as np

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
'''


@pytest.fixture(scope="module")
def wheel_site(tmp_path_factory) -> Path:
    site = tmp_path_factory.mktemp("site")
    build = tmp_path_factory.mktemp("build")
    # a copy of the sources: setuptools' build/ folder must not go stale in the checkout
    source = build / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "*.egg-info", "reports", ".cache", "golden", "__pycache__",
        "node_modules"))
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
         "--target", str(site), str(source)],
        capture_output=True, text=True, timeout=300, env=dict(os.environ, TMPDIR=str(build)))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (site / "lightcheck" / "scenes" / "runtime.py").is_file()
    assert not (site / "scenes").exists() and not (site / "reference").exists()
    return site


def test_a_user_project_with_its_own_scenes_package(wheel_site, tmp_path):
    for name in ("scenes", "reference", "localmodel"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text('OWNER = "the user\'s project"\n')
    (tmp_path / "test_user.py").write_text(USER_TEST)
    (tmp_path / "checks").mkdir()
    (tmp_path / "checks" / "clay.toml").write_text(
        SPHERE.replace("COLOR", "6.0, 6.0, 6.0").format(expect="[expect]\nssim = 0.5\nflip = 0.5\n"))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(wheel_site), str(tmp_path)]))
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", str(tmp_path),
         "--lightcheck-scenes", "checks", "test_user.py"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
    out = proc.stdout + proc.stderr
    assert "INTERNALERROR" not in out, out[-3000:]
    assert proc.returncode == 0, out[-3000:]
    assert "4 passed" in out, out[-3000:]
