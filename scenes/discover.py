"""Which files of a folder are scenes: ``scene_files(["scenes/", "extra.toml"])``.

One rule for ``lightcheck check DIR`` and ``lightcheck report DIR`` (and the pytest plugin's
``--lightcheck-scenes DIR``): every ``*.toml`` under the folder, sub-folders included, that
looks like a scene (:func:`looks_like_scene`), and every asset (:func:`looks_like_asset`: a
``.gltf``, ``.glb``, or an ``.obj`` that names an MTL file), sorted by path. A file named on its
own is always taken.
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


#: The asset file suffixes a scene path may have (read as if imported, docs/import.md).
ASSET_SUFFIXES = (".gltf", ".glb", ".obj")


def looks_like_asset(path) -> bool:
    """An asset in a folder of scenes: a .gltf or .glb, or an .obj that names an MTL file
    (a bare .obj there is more likely a TOML scene's mesh)."""
    path = Path(path)
    if path.suffix.lower() in (".gltf", ".glb"):
        return True
    if path.suffix.lower() != ".obj":
        return False
    try:
        with open(path, "rb") as fh:
            head = fh.read(1 << 16)
    except OSError:
        return False
    return b"mtllib" in head


def looks_like_scene_or_asset(path: Path) -> bool:
    """:func:`looks_like_scene` for a ``.toml``, :func:`looks_like_asset` for the rest."""
    if path.suffix == ".toml":
        return looks_like_scene(path)
    return path.suffix.lower() in ASSET_SUFFIXES and looks_like_asset(path)


def scene_files(paths) -> list[str]:
    """``paths`` with every folder replaced by the scene files under it (as given, plus the
    relative path below it: ``scenes/sub/a.toml``). A folder without any is a SceneError."""
    out: list[str] = []
    for given in paths:
        folder = Path(given)
        if not folder.is_dir():
            out.append(str(given))
            continue
        found = [str(p) for p in sorted(folder.rglob("*")) if p.is_file() and looks_like_scene_or_asset(p)]
        if not found:
            raise SceneError(f"{given}: no scene files (*.toml) or assets (.gltf, .glb, .obj) in this folder")
        out += found
    return out
