"""Setting up the renderers, once and only when something renders.

Importing lightcheck (or its ``localmodel`` and ``reference`` packages) sets
nothing up. The public API calls :func:`ensure` before it renders; the CLI and
scripts call :func:`start` with the variant the user asked for.
"""

from __future__ import annotations

import mitsuba as mi

from lightcheck import localmodel, reference
from lightcheck.scenes import runtime


def register() -> None:
    """Register the Mitsuba plugins of both renderers for the current variant (idempotent)."""
    localmodel.register()
    reference.register()


def start(variant: str | None = None) -> str:
    """Check LLVM, select ``variant`` (default ``llvm_ad_rgb``), register the plugins; returns it."""
    variant = runtime.init(variant)
    register()
    return variant


def ensure(variant: str | None = None) -> str:
    """The variant in use: the one already set (a project's own choice wins), else :func:`start`.

    A variant set before that the renderers cannot run on (``scalar_rgb``...) is
    refused with :class:`lightcheck.scenes.runtime.RuntimeSetupError` (one line).
    """
    if mi.variant() is None:
        return start(variant)
    runtime.check_variant(mi.variant())
    register()
    return mi.variant()
