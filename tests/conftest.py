"""Test set-up: the CPU variant (CI has no GPU) and small helpers shared by the tests."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from lightcheck.runs import session

VARIANT = os.environ.get("LIGHTCHECK_TEST_VARIANT", "llvm_ad_rgb")
session.start(VARIANT)  # the variant, and both renderers' Mitsuba plugins registered

ROOT = Path(__file__).resolve().parent.parent

# The suite never writes to the user's cache (the default, scenes.cachedir): its references,
# sweeps and measured cards go to the repository's own .cache/lightcheck (warm from run to run,
# removed by `make clean`), or to $LIGHTCHECK_TEST_CACHE; a test that needs an empty cache
# points LIGHTCHECK_CACHE at its tmp_path. Set before anything reads it, and inherited by the
# subprocesses the tests start (docs/caches.md).
os.environ["LIGHTCHECK_CACHE"] = os.environ.get("LIGHTCHECK_TEST_CACHE", str(ROOT / ".cache" / "lightcheck"))


@pytest.fixture
def scene_from():
    """Build a validated scene from TOML text: ``scene_from(text)``."""
    from lightcheck import scenes

    def make(text: str, name: str = "test.toml"):
        return scenes.loads(text, name=name)

    return make
