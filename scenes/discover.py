"""Which files of a folder are scenes: ``scene_files(["scenes/", "extra.toml"])``.

One rule for ``lightcheck check DIR`` and ``lightcheck report DIR`` (and the same rule as the
pytest plugin's ``--lightcheck-scenes DIR``): every ``*.toml`` under the folder, sub-folders
included, sorted by path, that looks like a scene (:func:`looks_like_scene`). A file named on
its own is always taken.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from . import hints
from .errors import SceneError


def looks_like_scene(path: Path) -> bool:
    """A TOML file in a scene folder is a scene if it has a table of the scene format (other than
    ``title`` / ``description``) or a near miss of one (``[camra]``, ``[[object]]``: it then
    fails with the scene error), or does not parse at all; ``pyproject.toml`` never is."""
    if path.name == "pyproject.toml":
        return False
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError):
        return False
    except (tomllib.TOMLDecodeError, RecursionError, ValueError):
        return True  # a broken scene file: loading it reports it
    tables = [k for k in hints.top_level_keys() if k not in ("title", "description")]
    return any(key in tables or hints.closest(key, tables) for key in data)


def scene_files(paths) -> list[str]:
    """``paths`` with every folder replaced by the scene files under it (as given, plus the
    relative path below it: ``scenes/sub/a.toml``). A folder without any is a SceneError."""
    out: list[str] = []
    for given in paths:
        folder = Path(given)
        if not folder.is_dir():
            out.append(str(given))
            continue
        found = [str(p) for p in sorted(folder.rglob("*.toml"))
                 if p.is_file() and looks_like_scene(p)]
        if not found:
            raise SceneError(f"{given}: no scene files (*.toml) in this folder")
        out += found
    return out
