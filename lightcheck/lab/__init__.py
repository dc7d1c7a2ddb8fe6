"""``lightcheck lab``: the local model live in a browser, against the reference (docs/lab.md).

:class:`Lab` is the server (``lab.server``), :class:`~lightcheck.lab.engine.Page` one tab's
state and render loop (``lab.engine``), ``lab.controls`` the controls read from the scene
schema and the local model's config space. A front door (floor 4, beside ``lightcheck.cli``).
"""

from __future__ import annotations

from .engine import RESOLUTION
from .server import Lab

__all__ = ["Lab", "RESOLUTION"]
