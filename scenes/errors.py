"""The one exception of the scene package: a scene breaks a rule, in one line."""

from __future__ import annotations


class SceneError(ValueError):
    """A scene file breaks the format; ``str(err)`` is ``file: key.path: rule``, or
    ``file:line:column: key.path: rule`` where the loader found the key in the TOML text.

    ``file``, ``line``, ``column``, ``key`` and ``reason`` hold the parts where known (else None;
    ``lightcheck check --json`` reports them)."""

    file: str | None = None
    line: int | None = None
    column: int | None = None
    key: str | None = None
    reason: str | None = None
