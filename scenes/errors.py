"""The one exception of the scene package: a scene breaks a rule, in one line."""


class SceneError(ValueError):
    """A scene file breaks the format; ``str(err)`` is ``file: key.path: rule``, or
    ``file:line:column: key.path: rule`` where the loader found the key in the TOML text.

    ``file``, ``line``, ``column``, ``key`` and ``reason`` hold the parts where known (else None;
    ``lightcheck check --json`` reports them)."""

    file = line = column = key = reason = None
