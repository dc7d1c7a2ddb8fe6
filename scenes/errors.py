"""The one exception of the scene package: a scene breaks a rule, in one line."""


class SceneError(ValueError):
    """A scene file breaks the format; ``str(err)`` is ``file: key.path: rule``."""
