"""Sub-commands beyond render/check, each registering itself with the parser."""

from __future__ import annotations

REGISTER: list = []
