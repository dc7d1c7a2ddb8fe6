"""A case's files: the failing golden beside the other artefacts, a passing case's old folder."""

from __future__ import annotations

import shutil
from pathlib import Path

from lightcheck.store.result import Comparison

from .engine import engine


def refusal(golden: Path) -> str:
    return (
        f"{golden}: not stored: the local render fails its thresholds "
        "(--lightcheck-update-failing stores it anyway)"
    )


def with_golden_images(c: Comparison) -> Comparison:
    """A failing golden check adds golden.png and golden-diff.png (|local - golden|) to the images."""
    check = c.golden
    if check is None or check.passed or c.local is None or not Path(check.path).is_file():
        return c
    eng = engine()
    golden = eng.storage.read_image(check.path, "golden")
    extra = dict(c.extra_images, **{"golden.png": eng.colormaps.srgb8(golden)})
    if golden.shape == c.local.shape:
        diff = abs(c.local.astype("float64") - golden).mean(axis=-1)
        extra["golden-diff.png"] = eng.colormaps.error_map(diff).image
    return c.but(extra_images=extra)


def copy_golden(c: Comparison, folder: Path) -> Comparison:
    """The failing golden itself (linear EXR) beside the other artefacts, as golden.exr."""
    check = c.golden
    if check is None or check.passed or not Path(check.path).is_file():
        return c
    copy = folder / "golden.exr"
    shutil.copyfile(check.path, copy)
    return c.but(artefacts=c.artefacts + (copy,))


def remove_stale_case(folder: Path) -> None:
    """A case that passes now drops the artefacts an earlier failing run left (ours only)."""
    if (folder / "case.json").is_file():
        shutil.rmtree(folder, ignore_errors=True)
