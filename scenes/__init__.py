"""Scene files (TOML, format v1, docs/scene-format.md) for both renderers: ``scenes.load(path)``.

``load``, ``loads`` (TOML text) and ``from_dict`` (a table built in code)
return a validated, frozen :class:`Scene`. A file that breaks a rule
raises :class:`SceneError` whose message is one line: ``file: key.path: rule``.
"""

from __future__ import annotations

import os
import re
import stat
import sys
import tomllib
from pathlib import Path

from pydantic import ValidationError

from . import hints, importers, limits
from .errors import SceneError
from .schema import (MATERIAL_TAGS, AreaLight, Camera, DirectionalLight, GltfMaterial, Material,
                     Object, PointLight, Scene, SpotLight)

__all__ = ["load", "loads", "from_dict", "with_overrides", "SceneError", "Scene", "Material", "GltfMaterial", "Object",
           "Camera", "DirectionalLight", "PointLight", "SpotLight", "AreaLight",
           "library", "LIBRARY_DIR"]

LIBRARY_DIR = Path(__file__).parent
_LIGHT_TAGS = {"directional", "point", "spot", "area"}


#: A scene file is text of at most this many bytes (the library's largest is ~5 kB).
MAX_SCENE_BYTES = 16 * 2**20
#: Error lines are cut to this many characters, values quoted in them to ``MAX_VALUE_CHARS``.
MAX_LINE_CHARS, MAX_VALUE_CHARS = 300, 40
#: At most this many errors of one file are listed on its line ("; +N more").
MAX_ERRORS = 3


def shorten(text: str, limit: int = MAX_VALUE_CHARS) -> str:
    """``text`` cut to ``limit`` characters, the cut marked with "..." and the total length."""
    text = str(text)
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


def _error(message: str) -> SceneError:
    """A SceneError whose message is one short line."""
    line = " ".join(str(message).split())
    return SceneError(shorten(line, MAX_LINE_CHARS) if len(line) > MAX_LINE_CHARS else line)


def _key_path(loc: tuple) -> str:
    parts: list[str] = []
    for i, item in enumerate(loc):
        if isinstance(item, int):
            parts.append(f"[{item}]")
        elif i > 0 and isinstance(loc[i - 1], int) and item in _LIGHT_TAGS:
            continue  # the discriminator tag pydantic adds for lights[i]
        elif i >= 2 and loc[i - 2] == "materials" and item in MATERIAL_TAGS:
            continue  # the tag pydantic adds for materials.NAME (phong or gltf)
        else:
            parts.append(("." if parts else "") + shorten(item))
    return "".join(parts)


def _describe(e: dict) -> str:
    """One pydantic error as ``key.path: rule`` (an unknown key with a "did you mean" hint)."""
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
    elif e["type"] in ("float_type", "int_type", "bool_type", "string_type", "tuple_type",
                       "list_type", "dict_type", "model_type"):
        msg = f"{msg}, got {_toml_type(e.get('input'))}"
    return f"{key}: {shorten(msg, 120)}" if key else shorten(msg, 120)


def _toml_type(value) -> str:
    """What the author wrote, in TOML's words."""
    names = {bool: "a boolean", int: "an integer", float: "a float", str: "a string",
             list: "an array", tuple: "an array", dict: "a table"}
    return names.get(type(value), type(value).__name__)


def _describe_all(err: ValidationError) -> str:
    """Every error of a file on one line: the first ``MAX_ERRORS``, then how many more.

    A misspelt key (an unknown key with a "did you mean" hint) comes first: it
    explains the "required key is missing" that follows it."""
    seen: list[str] = []
    for e in hints.misspelt_first(err.errors(include_url=False, include_context=False)):
        line = _describe(e)
        if line not in seen:
            seen.append(line)
    text = "; ".join(seen[:MAX_ERRORS])
    if len(seen) > MAX_ERRORS:
        text += f"; +{len(seen) - MAX_ERRORS} more"
    return text


def _too_many_digits(text: str) -> str:
    """Where an integer too long for Python's int() sits: ``line N: key``."""
    match = re.search(r"[0-9_]{%d,}" % (sys.get_int_max_str_digits() or 4300), text)
    if not match:
        return ""
    line_no = text.count("\n", 0, match.start()) + 1
    line = text.splitlines()[line_no - 1]
    key = line.partition("=")[0].strip()
    return f"line {line_no}: {shorten(key)}: " if key and "=" in line else f"line {line_no}: "


def loads(text: str, name: str = "<string>", base_dir: Path | None = None) -> Scene:
    """Parse and validate scene TOML ``text``; ``name`` is used in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _error(f"{name}: invalid TOML: {exc}") from None
    except RecursionError:
        raise _error(f"{name}: invalid TOML: arrays or tables nested too deeply") from None
    except ValueError:  # int(): "Exceeds the limit (4300 digits) for integer string conversion"
        where = _too_many_digits(text)
        raise _error(f"{name}: {where}integer too large (more than "
                     f"{sys.get_int_max_str_digits()} digits)") from None
    return _validate(data, name, base_dir or Path.cwd())


def from_dict(data: dict, name: str = "<dict>", base_dir: Path | None = None) -> Scene:
    """Validate a scene given as a dict (the TOML's tables); ``name`` is used in error messages.

    Mesh ``file`` paths are relative to ``base_dir`` (default: the working directory).
    """
    return _validate(data, name, base_dir or Path.cwd())


def _expand_assets(data: dict, name: str, base_dir: Path) -> dict:
    """``shape = "mesh"`` with an asset ``file`` (.gltf/.glb, or .obj without ``material``): the
    asset's meshes as objects of their own, with the asset's materials (``STEM-KEY``) unless the
    object names one; the object's transform applies to all of them (docs/import.md)."""
    objects = data.get("objects")
    if not isinstance(objects, list) or not any(
            isinstance(o, dict) and isinstance(o.get("file"), str) and importers.is_asset(o["file"])
            and (not o["file"].lower().endswith(".obj") or "material" not in o) for o in objects):
        return data, []
    materials = dict(data.get("materials") or {}) if isinstance(data.get("materials"), dict) else {}
    out, imported = [], []
    for i, obj in enumerate(objects):
        file = obj.get("file") if isinstance(obj, dict) else None
        if not (isinstance(file, str) and importers.is_asset(file)
                and (not file.lower().endswith(".obj") or "material" not in obj)):
            out.append(obj)
            continue
        try:
            path = (base_dir / file).resolve()
            is_file = path.is_file()
        except (OSError, ValueError, RuntimeError):
            is_file = False
        if not is_file:
            raise _error(f"{name}: objects[{i}].file: no such file: {shorten(file)}")
        imp, folder = importers.converted(path)
        imported.append(imp)
        for key, material in imp.data["materials"].items():
            materials[f"{importers.prefix(path)}{key}"] = material
        for sub in imp.data["objects"]:
            out.append({**obj, "file": str(folder / sub["file"]),
                        "material": obj.get("material") or f"{importers.prefix(path)}{sub['material']}"})
    return {**data, "objects": out, "materials": materials}, imported


def _validate(data: dict, name: str, base_dir: Path) -> Scene:
    data, imported = _expand_assets(data, name, base_dir) if isinstance(data, dict) else (data, [])
    try:
        scene = Scene.model_validate(data)
    except ValidationError as exc:
        raise _error(f"{name}: {_describe_all(exc)}") from None
    except RecursionError:
        raise _error(f"{name}: values nested too deeply") from None
    # Mesh files are resolved relative to the scene file and must exist.
    objects = []
    for i, obj in enumerate(scene.objects):
        where = f"{name}: objects[{i}]"
        if obj.file is not None:
            try:
                path = (base_dir / obj.file).resolve()
                is_file = path.is_file()
            except (OSError, ValueError, RuntimeError):  # a name too long, a NUL byte, a loop
                is_file = False
            if not is_file:
                raise _error(f"{where}.file: no such file: {shorten(obj.file)}")
            limits.check_mesh_file(path, f"{where}.file")
            obj = obj.model_copy(update={"file": str(path)})
        else:
            obj = obj.model_copy()
        obj._where = where
        objects.append(obj)
    update = {"objects": objects}
    if scene.glsl is not None:  # shader files, like mesh files, are relative to the scene file
        files = {}
        for stage in ("vertex", "fragment"):
            given = getattr(scene.glsl, stage)
            try:
                path = (base_dir / given).resolve()
                is_file = path.is_file()
            except (OSError, ValueError, RuntimeError):
                is_file = False
            if not is_file:
                raise _error(f"{name}: glsl.{stage}: no such file: {shorten(given)}")
            files[stage] = str(path)
        update["glsl"] = scene.glsl.model_copy(update=files)
    scene = scene.model_copy(update=update)
    scene._source = name
    limits.check_scene(scene, name)
    for imp in imported:
        importers.announce(imp)
    return scene


def _read_text(path: Path) -> str:
    """The UTF-8 text of the scene file ``path`` (a regular file of at most MAX_SCENE_BYTES)."""
    try:
        with open(path, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise _error(f"{path}: not a regular file")
            raw = fh.read(MAX_SCENE_BYTES + 1)
    except OSError as exc:
        raise _error(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_SCENE_BYTES:
        raise _error(f"{path.name}: larger than {MAX_SCENE_BYTES // 2**20} MB; "
                     "a scene file is text, meshes go in their own files")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise _error(f"{path.name}: not UTF-8 text: byte 0x{raw[exc.start]:02x} "
                     f"at line {line}") from None


def load(path: str | Path) -> Scene:
    """Load and validate the scene file at ``path``; an asset (``.gltf``, ``.glb``, ``.obj``) is
    loaded as if imported (``scenes.importers``, docs/import.md)."""
    path = Path(path)
    if importers.is_asset(path):
        imp, folder = importers.converted(path)
        scene = _validate(imp.data, path.name, folder)
        importers.announce(imp)
        return scene
    return loads(_read_text(path), name=path.name, base_dir=path.parent)


def parse_override(assignment: str) -> tuple[str, object]:
    """``"local.shading=gouraud"`` -> ``("local.shading", "gouraud")``; values are TOML.

    Keys are dotted paths; an array item is addressed by its index
    (``objects.0.material=red``, ``camera.eye.1=2``). A value that is not
    valid TOML is taken as a string.
    """
    key, sep, value = assignment.partition("=")
    if not sep or not key.strip():
        raise _error(f"--set {shorten(assignment)}: expected KEY=VALUE, e.g. local.shading=gouraud")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    except (RecursionError, ValueError):
        raise _error(f"--set {shorten(assignment)}: value nested too deeply or too large") from None
    return key.strip(), parsed


def _as_lists(value):
    """``model_dump`` output with tuples turned into lists (so items can be replaced)."""
    if isinstance(value, dict):
        return {k: _as_lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_lists(v) for v in value]
    return value


def _set(data: dict, key: str, value) -> None:
    """``data["a"]["b"][0] = value`` for ``key = "a.b.0"``; a SceneError where the path cannot be."""
    parts, node = key.split("."), data
    for i, part in enumerate(parts):
        here = ".".join(parts[:i]) or "the scene"
        if not part:
            raise _error(f"--set {shorten(key)}: empty key part (write keys like camera.eye.1)")
        if isinstance(node, list):
            if not part.isdigit():
                raise _error(f"--set {shorten(key)}: {shorten(here)} is an array, address its "
                             f"items by index 0..{len(node) - 1}, not {shorten(part)!r}")
            if int(part) >= len(node):
                raise _error(f"--set {shorten(key)}: {shorten(here)} has {len(node)} item(s), "
                             f"index {shorten(part)} is out of range")
            part = int(part)
        elif not isinstance(node, dict):
            raise _error(f"--set {shorten(key)}: {shorten(here)} is a value, not a table or array")
        if i == len(parts) - 1:
            node[part] = value
        else:
            node = node[part] if isinstance(node, list) else node.setdefault(part, {})


def with_overrides(scene: Scene, overrides: dict[str, object], name: str = "--set") -> Scene:
    """A copy of ``scene`` with dotted keys replaced (``{"local.shading": "flat"}``), re-validated.

    Array items are addressed by index: ``{"objects.0.material": "red"}``.
    """
    data = _as_lists(scene.model_dump(exclude_none=True))
    for key, value in overrides.items():
        _set(data, key, value)
    return _validate(data, name, Path.cwd())


def library(pattern: str = "*.toml") -> list[Path]:
    """The scene files of the library (``scenes/*.toml``), sorted by name."""
    return sorted(LIBRARY_DIR.glob(pattern))
