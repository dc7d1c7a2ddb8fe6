"""Scene files (TOML, format v1, docs/scene-format.md) for both renderers: ``scenes.load(path)``.

``load``, ``loads`` (TOML text) and ``from_dict`` (a table built in code)
return a validated, frozen :class:`Scene`. A file that breaks a rule
raises :class:`SceneError` whose message is one line: ``file: key.path: rule``.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from pydantic import ValidationError

from . import hints
from .schema import (AreaLight, Camera, DirectionalLight, Material, Object, PointLight,
                     Scene, SpotLight)

__all__ = ["load", "loads", "from_dict", "with_overrides", "SceneError", "Scene", "Material", "Object",
           "Camera", "DirectionalLight", "PointLight", "SpotLight", "AreaLight",
           "library", "LIBRARY_DIR"]

LIBRARY_DIR = Path(__file__).parent
_LIGHT_TAGS = {"directional", "point", "spot", "area"}


class SceneError(ValueError):
    """A scene file breaks the format; ``str(err)`` is ``file: key.path: rule``."""


def _key_path(loc: tuple) -> str:
    parts: list[str] = []
    for i, item in enumerate(loc):
        if isinstance(item, int):
            parts.append(f"[{item}]")
        elif i > 0 and isinstance(loc[i - 1], int) and item in _LIGHT_TAGS:
            continue  # the discriminator tag pydantic adds for lights[i]
        else:
            parts.append(("." if parts else "") + str(item))
    return "".join(parts)


def _first_error(err: ValidationError) -> str:
    e = hints.first_to_show(err.errors())
    msg = e["msg"].removeprefix("Value error, ")
    loc = tuple(e["loc"])
    if e["type"] == "missing" and loc and isinstance(loc[-1], int):
        return f"{_key_path(loc[:-1])}: has too few items"  # a short array, not a missing key
    key = _key_path(loc)
    # Validators of a whole table name the offending key first: "file: required ..."
    head, sep, rest = msg.partition(": ")
    if sep and head.replace("_", "").replace(".", "").replace("[", "").replace("]", "").isalnum() \
            and " " not in head:
        key = f"{key}.{head}" if key and not head.startswith(key) else head
        msg = rest
    if e["type"] == "extra_forbidden":
        msg = "unknown key" + hints.unknown_key_hint(loc)
    elif e["type"] == "missing":
        msg = "required key is missing"
    return f"{key}: {msg}" if key else msg


def loads(text: str, name: str = "<string>", base_dir: Path | None = None) -> Scene:
    """Parse and validate scene TOML ``text``; ``name`` is used in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{name}: invalid TOML: {exc}") from None
    return _validate(data, name, base_dir or Path.cwd())


def from_dict(data: dict, name: str = "<dict>", base_dir: Path | None = None) -> Scene:
    """Validate a scene given as a dict (the TOML's tables); ``name`` is used in error messages.

    Mesh ``file`` paths are relative to ``base_dir`` (default: the working directory).
    """
    return _validate(data, name, base_dir or Path.cwd())


def _validate(data: dict, name: str, base_dir: Path) -> Scene:
    try:
        scene = Scene.model_validate(data)
    except ValidationError as exc:
        raise SceneError(f"{name}: {_first_error(exc)}") from None
    # Mesh files are resolved relative to the scene file and must exist.
    objects = []
    for i, obj in enumerate(scene.objects):
        if obj.file is not None:
            path = (base_dir / obj.file).resolve()
            if not path.is_file():
                raise SceneError(f"{name}: objects[{i}].file: no such file: {obj.file}")
            obj = obj.model_copy(update={"file": str(path)})
        objects.append(obj)
    update = {"objects": objects}
    if scene.glsl is not None:  # shader files, like mesh files, are relative to the scene file
        files = {}
        for stage in ("vertex", "fragment"):
            path = (base_dir / getattr(scene.glsl, stage)).resolve()
            if not path.is_file():
                raise SceneError(f"{name}: glsl.{stage}: no such file: {getattr(scene.glsl, stage)}")
            files[stage] = str(path)
        update["glsl"] = scene.glsl.model_copy(update=files)
    return scene.model_copy(update=update)


def load(path: str | Path) -> Scene:
    """Load and validate the scene file at ``path``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return loads(text, name=path.name, base_dir=path.parent)


def parse_override(assignment: str) -> tuple[str, object]:
    """``"local.shading=gouraud"`` -> ``("local.shading", "gouraud")``; values are TOML."""
    key, sep, value = assignment.partition("=")
    if not sep or not key.strip():
        raise SceneError(f"--set {assignment}: expected KEY=VALUE, e.g. local.shading=gouraud")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    return key.strip(), parsed


def with_overrides(scene: Scene, overrides: dict[str, object], name: str = "--set") -> Scene:
    """A copy of ``scene`` with dotted keys replaced (``{"local.shading": "flat"}``), re-validated."""
    data = scene.model_dump(exclude_none=True)
    for key, value in overrides.items():
        node = data
        *parents, leaf = key.split(".")
        for part in parents:
            if isinstance(node, list):
                node = node[int(part)]
            else:
                node = node.setdefault(part, {})
        if isinstance(node, list):
            node[int(leaf)] = value
        else:
            node[leaf] = value
    return _validate(data, name, Path.cwd())


def library(pattern: str = "*.toml") -> list[Path]:
    """The scene files of the library (``scenes/*.toml``), sorted by name."""
    return sorted(LIBRARY_DIR.glob(pattern))
