"""lightcheck's rendering side, imported the first time a lightcheck test runs."""

from __future__ import annotations

import functools
import types

import pytest


@functools.cache
def engine():
    """lightcheck's rendering side, imported on first use (Mitsuba, Dr.Jit, FLIP: about 0.4 s of
    CPU). Not the report (matplotlib, Jinja): the failure page imports it when there is one."""
    from lightcheck import localmodel
    from lightcheck.figures import colormaps
    from lightcheck.runs import regression, session
    from lightcheck.store import goldens, storage

    return types.SimpleNamespace(
        colormaps=colormaps,
        goldens=goldens,
        localmodel=localmodel,
        regression=regression,
        session=session,
        storage=storage,
    )


def ensure_variant(config) -> str:
    """Set Mitsuba's variant if nobody has (the project's choice wins); return it.

    A variant the renderers cannot run on here (``cuda_ad_rgb`` without a GPU,
    ``scalar_rgb``...) fails the test with the one line that says why."""
    from lightcheck.scenes.runtime import RuntimeSetupError

    try:
        return engine().session.ensure(config.getoption("lightcheck_variant") or None)
    except RuntimeSetupError as exc:
        pytest.fail(f"lightcheck: {exc}", pytrace=False)
