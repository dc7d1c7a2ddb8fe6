"""Setting up the renderers, once and only when something renders.

Importing lightcheck (or its ``localmodel`` and ``reference`` packages) sets
nothing up. The public API calls :func:`ensure` before it renders; the CLI and
scripts call :func:`start` with the variant the user asked for.
"""

from __future__ import annotations

import mitsuba as mi

from lightcheck import localmodel, reference
from lightcheck.scenes import runtime

#: the appender lightcheck puts in place of Mitsuba's default (kept alive here)
_APPENDER = None

#: Mitsuba's messages that lightcheck already says itself (Ctrl-C: "lightcheck: interrupted")
SAID_BY_LIGHTCHECK = ("Received interrupt signal",)


def route_mitsuba_log() -> None:
    """Mitsuba's log to stderr as plain text, warnings and errors only, less what lightcheck
    says in its own words (:data:`SAID_BY_LIGHTCHECK`).

    Mitsuba's default appender writes to *stdout*, with ANSI colour codes, which broke
    the rule that stdout carries results only (``WARN [MultijitterSampler] Sample count
    rounded up to 120`` in a report's output). Only that default is replaced: a project
    that set up its own appender keeps it. Idempotent.
    """
    global _APPENDER
    logger = mi.logger()
    if logger is None:
        return
    appenders = [logger.appender(i) for i in range(logger.appender_count())]
    if _APPENDER is not None and any(a is _APPENDER for a in appenders):
        return
    if len(appenders) != 1 or type(appenders[0]) is not mi.StreamAppender:
        return  # not Mitsuba's default: someone chose, and their choice stands

    import sys

    class StderrAppender(mi.Appender):
        def append(self, level, text):
            if any(said in text for said in SAID_BY_LIGHTCHECK):
                return  # lightcheck says it in its own words
            sys.stderr.write(f"mitsuba: {text.rstrip()}\n")

        def log_progress(self, progress, name, formatted, eta, ptr=None):
            pass  # lightcheck shows its own progress

    _APPENDER = StderrAppender()
    logger.clear_appenders()
    logger.add_appender(_APPENDER)
    logger.set_log_level(mi.LogLevel.Warn)


def register() -> None:
    """Register the Mitsuba plugins of both renderers for the current variant (idempotent)."""
    localmodel.register()
    reference.register()


def start(variant: str | None = None) -> str:
    """Check LLVM, select ``variant`` (default ``llvm_ad_rgb``), register the plugins; returns it."""
    variant = runtime.init(variant)
    route_mitsuba_log()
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
    route_mitsuba_log()
    register()
    return mi.variant()
