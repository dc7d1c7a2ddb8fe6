"""Starting the renderers: one call that checks the machine and selects the variant."""

from __future__ import annotations

from lightcheck.scenes import runtime


def start(variant: str | None = None) -> str:
    """Check LLVM, set the Mitsuba variant, register the plugins; returns the variant."""
    variant = runtime.init(variant)
    from lightcheck import localmodel  # noqa: F401  (registers the ``localmodel`` integrator)
    return variant
