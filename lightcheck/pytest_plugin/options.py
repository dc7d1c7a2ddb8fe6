"""The plugin's options: the command line (``--lightcheck-*``) and the ini file (``lightcheck_*``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lightcheck.store.result import DEFAULT_FLIP, DEFAULT_SSIM

RESULTS_DEFAULT = "lightcheck-results"
SUMMARY_DIR = "summary"


def add_options(parser) -> None:
    """The ``--lightcheck-*`` options and the ``lightcheck_*`` ini keys (docs/pytest-plugin.md)."""
    group = parser.getgroup("lightcheck", "lightcheck: shading model vs. physically based reference")
    group.addoption(
        "--lightcheck-scenes",
        action="append",
        default=[],
        metavar="DIR",
        help="turn every scene file (*.toml) under DIR into a test (repeatable)",
    )
    group.addoption(
        "--lightcheck-results",
        metavar="DIR",
        default=None,
        help=f"write failing cases' images here, one folder per case, and "
        f"{SUMMARY_DIR}/index.html (default: ./{RESULTS_DEFAULT})",
    )
    group.addoption(
        "--lightcheck-goldens",
        metavar="DIR",
        default=None,
        help="keep the goldens of scene files here instead of next to each scene file",
    )
    group.addoption(
        "--lightcheck-update",
        action="store_true",
        default=False,
        help="rewrite the goldens of failing (or missing) cases and print what changed",
    )
    group.addoption(
        "--lightcheck-update-failing",
        action="store_true",
        default=False,
        help="with --lightcheck-update: store local renders that fail their thresholds "
        "as goldens too (refused otherwise)",
    )
    group.addoption(
        "--lightcheck-ztest",
        action="store_true",
        default=False,
        help="z-test a fresh low-spp reference against the stored one and its variance",
    )
    group.addoption(
        "--lightcheck-ztest-spp",
        type=int,
        default=None,
        metavar="N",
        help="spp of the fresh render of --lightcheck-ztest (default: 2e6 samples / pixels)",
    )
    group.addoption(
        "--lightcheck-max-width",
        type=int,
        default=None,
        metavar="PX",
        help="render scenes at most PX wide (aspect kept), e.g. for a fast CI",
    )
    group.addoption(
        "--lightcheck-renderer",
        default=None,
        metavar="NAME",
        help="check scenes with this renderer only, e.g. local (default: the local "
        "model, and GLSL where a scene has a [glsl] table)",
    )
    group.addoption(
        "--lightcheck-diagnose",
        action="store_true",
        default=False,
        help="a failing GLSL image or golden: fit the local model's materials to it "
        "and say which parameters it looks like it used (seconds per failure)",
    )
    group.addoption(
        "--lightcheck-variant",
        default=None,
        metavar="VARIANT",
        help="Mitsuba variant, if the project has not set one (default llvm_ad_rgb)",
    )
    parser.addini(
        "lightcheck_default_ssim",
        f"SSIM threshold where none is set (default {DEFAULT_SSIM})",
        default=str(DEFAULT_SSIM),
    )
    parser.addini(
        "lightcheck_default_flip",
        f"FLIP threshold where none is set (default {DEFAULT_FLIP})",
        default=str(DEFAULT_FLIP),
    )
    parser.addini(
        "lightcheck_results", f"default of --lightcheck-results ({RESULTS_DEFAULT})", default=RESULTS_DEFAULT
    )


def resolve(config, value: str) -> Path:
    path = Path(value)
    return path if path.is_absolute() else Path(config.invocation_params.dir) / path


def renderer_option(config) -> str | None:
    """``--lightcheck-renderer``, checked against the registry (imported only when it is given)."""
    name = config.getoption("lightcheck_renderer")
    if name is None:
        return None
    from lightcheck.runs import renderers

    if name not in renderers.under_test_names():
        raise pytest.UsageError(
            f"--lightcheck-renderer {name}: unknown; known: {', '.join(renderers.under_test_names())}"
        )
    return name


def scene_dirs(config) -> list[Path]:
    """The folders of ``--lightcheck-scenes``, resolved; a missing one is a usage error."""
    dirs = []
    for value in config.getoption("lightcheck_scenes") or []:
        path = resolve(config, value).resolve()
        if not path.is_dir():
            raise pytest.UsageError(f"--lightcheck-scenes {value}: no such folder")
        dirs.append(path)
    return dirs


def defaults(config) -> tuple[float, float]:
    """(SSIM, FLIP) where a scene sets none: the ini options, else the library's defaults."""
    try:
        return (
            float(config.getini("lightcheck_default_ssim")),
            float(config.getini("lightcheck_default_flip")),
        )
    except ValueError as exc:
        raise pytest.UsageError(f"lightcheck_default_ssim / lightcheck_default_flip: {exc}") from None
