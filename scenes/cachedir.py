"""Where lightcheck's cache lives: ``cache_root()``, the one rule for every cache below it.

``$LIGHTCHECK_CACHE`` if set (a relative path is relative to the working directory), else the
platform's user cache folder for ``lightcheck`` (``platformdirs.user_cache_dir``:
``~/.cache/lightcheck`` on Linux, or ``$XDG_CACHE_HOME/lightcheck``;
``~/Library/Caches/lightcheck`` on macOS; ``%LOCALAPPDATA%\\lightcheck\\Cache`` on Windows), so
every project and working directory of a user shares one cache. Floor 0 so that the reference
cache (floor 1) and ``lightcheck.storage`` (floor 2) read the same rule (docs/caches.md).
"""

from __future__ import annotations

import os
from pathlib import Path

#: The environment variable that moves the cache.
ENV = "LIGHTCHECK_CACHE"


def default_root() -> Path:
    """The platform's user cache folder for lightcheck."""
    import platformdirs

    return Path(platformdirs.user_cache_dir("lightcheck", appauthor=False))


def cache_root() -> Path:
    """``$LIGHTCHECK_CACHE``, else :func:`default_root`."""
    given = os.environ.get(ENV)
    return Path(given) if given else default_root()
