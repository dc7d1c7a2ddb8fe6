"""Where a run's plugin object is kept: ``config.stash`` (one per pytest run)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import pytest

if TYPE_CHECKING:  # the plugin module imports the modules that import this one
    from .plugin import LightcheckPlugin

PLUGIN = pytest.StashKey["LightcheckPlugin"]()


def plugin_of(config) -> "LightcheckPlugin":
    """The run's :class:`~lightcheck.pytest_plugin.plugin.LightcheckPlugin`."""
    return config.stash[PLUGIN]
