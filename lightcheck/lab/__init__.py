"""``lightcheck lab``: the local model live in a browser, against the reference (docs/lab.md).

:class:`Lab` is the server (``lab.server``), :class:`~lightcheck.lab.engine.Page` one tab's
state and render loop (``lab.engine``), ``lab.background`` the work of its background
processes, ``lab.controls`` the controls read from the scene schema and the local model's
config space. A front door (floor 4, beside ``lightcheck.cli``).

``Lab`` and ``RESOLUTION`` are imported when first asked for: the figures process imports
``lab.background`` and so this package, and needs neither Mitsuba nor the server.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .engine import RESOLUTION
    from .server import Lab

__all__ = ["Lab", "RESOLUTION"]
_WHERE = {"Lab": ".server", "RESOLUTION": ".engine"}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
