"""Scene files (TOML, docs/scene-format.md) for both renderers: ``scenes.load(path)``.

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
from typing import TYPE_CHECKING

from pydantic import ValidationError

from . import geometry, hints, importers, limits, locate, meshcheck, meshes, textures
from .discover import scene_files
from .errors import SceneError
from .schema import (
    FORMAT,
    MATERIAL_TAGS,
    AreaLight,
    Camera,
    DirectionalLight,
    GltfMaterial,
    Material,
    Object,
    PointLight,
    Scene,
    SpotLight,
    format1_notice,
)

if TYPE_CHECKING:
    from pydantic_core import ErrorDetails

__all__ = [
    "load",
    "loads",
    "from_dict",
    "with_overrides",
    "SceneError",
    "Scene",
    "Material",
    "GltfMaterial",
    "Object",
    "Camera",
    "DirectionalLight",
    "PointLight",
    "SpotLight",
    "AreaLight",
    "library",
    "LIBRARY_DIR",
    "scene_files",
]

LIBRARY_DIR = Path(__file__).parent
#: The light types (``lights[i].type``), in the order error lines list them.
_LIGHT_TAGS = ("directional", "point", "spot", "area")


#: A scene file is text of at most this many bytes (the library's largest is ~5 kB).
MAX_SCENE_BYTES = 16 * 2**20
#: Error lines are cut to this many characters, values quoted in them to ``MAX_VALUE_CHARS``.
MAX_LINE_CHARS, MAX_VALUE_CHARS = 300, 40
#: At most this many errors of one file are listed on its line ("; +N more").
MAX_ERRORS = 3


def shorten(text: str, limit: int = MAX_VALUE_CHARS) -> str:
    """``text`` cut to ``limit`` characters, the cut marked with "..." and the total length."""
    text = escape(str(text))
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


def escape(text: str) -> str:
    """``text`` with control, format and bidi characters written as escapes (NUL -> \\x00,
    ESC -> \\x1b, U+202E -> \\u202e, a newline -> \\n): an error line shows them, never acts on them."""
    import unicodedata

    if text.isprintable():
        return text
    return "".join(
        c
        if c.isprintable() or c == " "
        else (
            repr(c)[1:-1]
            if unicodedata.category(c) == "Cc" or ord(c) < 0x100
            else f"\\u{ord(c):04x}"
            if ord(c) <= 0xFFFF
            else f"\\U{ord(c):08x}"
        )
        for c in text
    )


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


def _choices(expected: str) -> list[str]:
    """``"'a', 'b' or 'c'"`` (pydantic's ``expected``) -> ``["a", "b", "c"]``."""
    return re.findall(r"'([^']*)'", expected)


def _not_one_of(key: str, value, allowed: list[str], what: str) -> str:
    """``key: 'spotlight' is not a light type (directional, point, spot, area); did you mean..."""
    text = f"{key}: {shorten(repr(value))} is not {what} ({', '.join(allowed)})"
    match = hints.closest_value(value, allowed) if isinstance(value, str) else None
    return text + (f"; did you mean {match!r}?" if match else "")


def _array(key: str, loc: tuple, value) -> str:
    """What an array key wants, in words: ``camera.resolution: [width, height], two integers;
    got 3 items`` / ``objects[0].scale: [x, y, z]; got a number: write [1.0, 1.0, 1.0]``."""
    name = next((p for p in reversed(loc) if isinstance(p, str)), "")
    length, wording = hints.array_wanted(name)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{key}: wants an array {wording}; got a number: write [{', '.join([repr(value)] * length)}]"
    if isinstance(value, (list, tuple)):
        return f"{key}: wants an array {wording}; got {len(value)} item(s)"
    return f"{key}: wants an array {wording}; got {_toml_type(value)}"


def _describe(e: ErrorDetails) -> str:
    """One pydantic error as ``key.path: rule`` (an unknown key with a "did you mean" hint)."""
    msg = e["msg"].removeprefix("Value error, ")
    loc = tuple(e["loc"])
    ctx = e.get("ctx") or {}
    if e["type"] == "missing" and loc and isinstance(loc[-1], int):
        return _array(_key_path(loc[:-1]), loc[:-1], e.get("input"))  # a short array
    if e["type"] in ("union_tag_invalid", "union_tag_not_found") and "'type'" in str(
        ctx.get("discriminator")
    ):
        key = f"{_key_path(loc)}.type"
        allowed = _choices(ctx.get("expected_tags", "")) or list(_LIGHT_TAGS)
        if e["type"] == "union_tag_not_found":
            return f"{key}: required key is missing (one of {', '.join(allowed)})"
        return _not_one_of(key, ctx.get("tag"), allowed, "a light type")
    if e["type"] == "literal_error" and "expected" in ctx and isinstance(e.get("input"), str):
        return _not_one_of(_key_path(loc), e["input"], _choices(ctx["expected"]), "an allowed value")
    if e["type"] in ("too_long", "too_short", "tuple_type") and (
        e["type"] != "tuple_type" or not isinstance(e.get("input"), dict)
    ):
        return _array(_key_path(loc), loc, e.get("input"))
    key = _key_path(loc)
    # Validators of a whole table name the offending key first: "file: required ..."
    head, sep, rest = msg.partition(": ")
    if (
        sep
        and head.replace("_", "").replace(".", "").replace("[", "").replace("]", "").isalnum()
        and " " not in head
    ):
        key = f"{key}.{head}" if key and not head.startswith(key) else head
        msg = rest
    if e["type"] == "extra_forbidden":
        msg = "unknown key" + hints.unknown_key_hint(loc)
    elif e["type"] == "missing":
        msg = "required key is missing"
    elif e["type"] in (
        "float_type",
        "int_type",
        "bool_type",
        "string_type",
        "tuple_type",
        "list_type",
        "dict_type",
        "model_type",
    ):
        msg = f"{msg}, got {_toml_type(e.get('input'))}"
    return f"{key}: {shorten(msg, 120)}" if key else shorten(msg, 120)


def _toml_type(value) -> str:
    """What the author wrote, in TOML's words."""
    names = {
        bool: "a boolean",
        int: "an integer",
        float: "a float",
        str: "a string",
        list: "an array",
        tuple: "an array",
        dict: "a table",
    }
    return names.get(type(value), type(value).__name__)


def _describe_all(err: ValidationError) -> str:
    """Every error of a file on one line: the first ``MAX_ERRORS``, then how many more.

    A misspelt key (an unknown key with a "did you mean" hint) comes first: it
    explains the "required key is missing" that follows it."""
    seen: list[str] = []
    for e in hints.misspelt_first(err.errors(include_url=False)):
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


def _located(exc: SceneError, name: str, text: str) -> SceneError:
    """``exc`` with the TOML line and column of its key: ``name:LINE:COL: key: rule``.

    The key is the first part after ``name: `` (``lights[0].cutoff``); a message without one,
    or a key the text does not hold, is kept as it is (``scenes/locate.py``)."""
    message = str(exc)
    rest = message.removeprefix(f"{name}: ")
    key, sep, reason = rest.partition(": ")
    if rest == message or not sep or not locate.KEY_PATH.fullmatch(key):
        return exc
    exc.file, exc.key, exc.reason = name, key, reason
    where = locate.position(text, key)
    if where is None:
        return exc
    located = _error(f"{name}:{where[0]}:{where[1]}: {rest}")
    located.file, located.line, located.column, located.key = name, where[0], where[1], key
    located.reason = reason
    return located


def _toml_position(exc: tomllib.TOMLDecodeError) -> tuple[str, int | None, int | None]:
    """tomllib's message without its "(at line L, column C)", and L, C."""
    match = re.search(r"\s*\(at line (\d+), column (\d+)\)\s*$", str(exc))
    if not match:
        return str(exc), None, None
    return str(exc)[: match.start()], int(match.group(1)), int(match.group(2))


def loads(
    text: str, name: str = "<string>", base_dir: Path | None = None, *, roots: tuple | None = None
) -> Scene:
    """Parse and validate scene TOML ``text``; ``name`` is used in error messages, with the line
    and column of the offending key: ``scenes/a.toml:14:1: lights[0].cutoff: ...``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        reason, line, column = _toml_position(exc)
        if line is None:
            raise _error(f"{name}: invalid TOML: {exc}") from None
        err = _error(f"{name}:{line}:{column}: invalid TOML: {reason}")
        err.file, err.line, err.column, err.reason = name, line, column, f"invalid TOML: {reason}"
        raise err from None
    except RecursionError:
        raise _error(f"{name}: invalid TOML: arrays or tables nested too deeply") from None
    except ValueError:  # int(): "Exceeds the limit (4300 digits) for integer string conversion"
        where = _too_many_digits(text)
        raise _error(
            f"{name}: {where}integer too large (more than {sys.get_int_max_str_digits()} digits)"
        ) from None
    try:
        return _validate(data, name, base_dir or Path.cwd(), roots)
    except SceneError as exc:
        raise _located(exc, name, text) from None


def from_dict(data: dict, name: str = "<dict>", base_dir: Path | None = None) -> Scene:
    """Validate a scene given as a dict (the TOML's tables); ``name`` is used in error messages.

    Mesh ``file`` paths are relative to ``base_dir`` (default: the working directory).
    """
    return _validate(data, name, base_dir or Path.cwd())


#: The files (folder, name) whose format 1 notice this process has printed (one line a file).
_NOTIFIED: set[tuple[str, str]] = set()


def _format1_notice(data: dict, name: str, base_dir: Path) -> None:
    """One stderr line for a format 1 file: the old behaviour it brings and how to move."""
    if data.get("format") != 1 or (str(base_dir), name) in _NOTIFIED:
        return
    _NOTIFIED.add((str(base_dir), name))
    local = data.get("local", {})
    print(f"{name}: {format1_notice(local if isinstance(local, dict) else {})}", file=sys.stderr)


def _relative_to(given: str, base_dir: Path) -> str:
    """`` (paths are relative to the scene file's folder, DIR)`` for a relative ``given``."""
    try:
        if Path(given).is_absolute():
            return ""
    except (TypeError, ValueError):
        return ""
    return f" (paths are relative to the scene file's folder, {shorten(str(base_dir), 80)})"


def roots_of(scene_file: Path) -> tuple:
    """The folders a scene file's paths must stay under: its own folder, and for a scene of
    the library (``scenes/``) the whole library (its stress scenes share ``scenes/meshes``)."""
    folder = Path(scene_file).absolute().parent.resolve()
    library = LIBRARY_DIR.resolve()
    return (folder, library) if folder.is_relative_to(library) else (folder,)


def _inside(path: Path, roots: tuple | None) -> bool:
    return roots is None or limits.outside_allowed() or any(path.is_relative_to(r) for r in roots)


def _outside(where: str, given: str, roots: tuple | None) -> SceneError:
    folder = str(roots[0]) if roots else "."
    return _error(
        f"{where}: {shorten(given)} is outside the scene's folder {shorten(folder, 80)}; "
        f"--allow-outside (or {limits.OUTSIDE_ENV}=1) allows it"
    )


def _scene_file(given: str, where: str, base_dir: Path, roots: tuple | None) -> Path:
    """A file the scene names (a mesh, an asset, a texture, a shader), resolved against the scene
    file's folder: inside ``roots`` (checked before saying whether it exists) and existing, or
    one :class:`SceneError` line naming ``where``."""
    try:
        path = (base_dir / given).resolve()
        is_file = path.is_file()
    except (OSError, ValueError, RuntimeError):  # a name too long, a NUL byte, a loop
        path, is_file = None, False
    if path is not None and not _inside(path, roots):  # before saying whether it exists
        raise _outside(where, given, roots)
    if not is_file:
        raise _error(f"{where}: no such file: {shorten(given)}{_relative_to(given, base_dir)}")
    assert path is not None  # is_file
    return path


def _expand_assets(
    data: dict, name: str, base_dir: Path, roots: tuple | None = None
) -> tuple[dict, list, tuple]:
    """``shape = "mesh"`` with an asset ``file`` (.gltf/.glb, or .obj without ``material``): the
    asset's meshes as objects of their own, with the asset's materials (``STEM-KEY``) unless the
    object names one; the object's transform applies to all of them (docs/import.md)."""
    objects = data.get("objects")
    if not isinstance(objects, list) or not any(
        isinstance(o, dict)
        and isinstance(o.get("file"), str)
        and importers.is_asset(o["file"])
        and (not o["file"].lower().endswith(".obj") or "material" not in o)
        for o in objects
    ):
        return data, [], ()
    materials = dict(data.get("materials") or {}) if isinstance(data.get("materials"), dict) else {}
    out, imported, converted = [], [], []
    for i, obj in enumerate(objects):
        file = obj.get("file") if isinstance(obj, dict) else None
        if not (
            isinstance(file, str)
            and importers.is_asset(file)
            and (not file.lower().endswith(".obj") or "material" not in obj)
        ):
            out.append(obj)
            continue
        path = _scene_file(file, f"{name}: objects[{i}].file", base_dir, roots)
        imp, folder = importers.converted(path)
        imported.append(imp)
        converted.append(folder.resolve())
        for key, material in imp.data["materials"].items():
            for tex_key in geometry.TEXTURE_KEYS:  # the images lie beside the converted meshes
                if tex_key in material:
                    material = {**material, tex_key: str(folder / material[tex_key])}
            materials[f"{importers.prefix(path)}{key}"] = material
        for sub in imp.data["objects"]:
            out.append(
                {
                    **obj,
                    "file": str(folder / sub["file"]),
                    "material": obj.get("material") or f"{importers.prefix(path)}{sub['material']}",
                }
            )
    return {**data, "objects": out, "materials": materials}, imported, tuple(converted)


def _textures(scene: Scene, objects: list, name: str, base_dir: Path, roots: tuple | None) -> dict:
    """The materials with each texture (``geometry.TEXTURE_KEYS``) resolved like a mesh file
    (inside the scene's folder, existing), checked (limits, decodes: ``textures.check``), and
    only on objects whose shape has texture coordinates (a mesh file's are checked when it loads)."""
    materials = dict(scene.materials)
    for key, material in scene.materials.items():
        for tex_key in geometry.TEXTURE_KEYS:
            given = getattr(material, tex_key, None)
            if given is None:
                continue
            where = f"{name}: materials.{key}.{tex_key}"
            path = _scene_file(given, where, base_dir, roots)
            textures.check(path, where)
            materials[key] = materials[key].model_copy(update={tex_key: str(path)})
    for i, obj in enumerate(objects):
        used = geometry.texture_key(materials[obj.material])
        if used is None:
            continue
        if obj.file is None and obj.shape not in meshes.TEXTURED_SHAPES:
            raise _error(
                f"{name}: objects[{i}].shape: a {obj.shape} has no texture coordinates, "
                f"but its material {obj.material} has a {used} (textured: "
                f"{', '.join(meshes.TEXTURED_SHAPES)} and meshes with UVs)"
            )
        if obj.file is not None and not meshcheck.inspect(obj.file).texcoords:
            raise _error(
                f"{name}: objects[{i}].file: {shorten(Path(obj.file).name)} has no texture "
                f"coordinates, but its material {obj.material} has a {used}"
            )
    return materials


def _validate(data: dict, name: str, base_dir: Path, roots: tuple | None = None) -> Scene:
    imported: list = []
    if isinstance(data, dict):  # a mesh object naming an asset: its meshes, converted in the cache
        data, imported, converted = _expand_assets(data, name, base_dir, roots)
        if roots is not None and converted:
            roots = roots + converted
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
            path = _scene_file(obj.file, f"{where}.file", base_dir, roots)
            limits.check_mesh_file(path, f"{where}.file")
            try:  # counts and indices, before any native loader sees the file
                lim = limits.active()
                meshcheck.inspect(path, max_faces=lim.triangles if lim else None)
            except meshcheck.TooLarge as exc:
                raise limits.LimitError(
                    f"{where}.file: {shorten(path.name)}: {exc.what}, above the "
                    f"limit of {exc.limit} triangles in a scene; {limits.LIFT}"
                ) from None
            except (OSError, ValueError) as exc:
                reason = getattr(exc, "strerror", None) or exc
                raise _error(f"{where}.file: cannot read mesh {shorten(path.name)}: {reason}") from None
            obj = obj.model_copy(update={"file": str(path)})
        else:
            obj = obj.model_copy()
        obj._where = where
        objects.append(obj)
    update: dict[str, object] = {
        "objects": objects,
        "materials": _textures(scene, objects, name, base_dir, roots),
    }
    if scene.glsl is not None:  # shader files, like mesh files, are relative to the scene file
        files = {}
        for stage in ("vertex", "fragment"):
            path = _scene_file(getattr(scene.glsl, stage), f"{name}: glsl.{stage}", base_dir, roots)
            files[stage] = str(path)
        update["glsl"] = scene.glsl.model_copy(update=files)
    scene = scene.model_copy(update=update)
    scene._source = name
    scene._written_format = data.get("format", FORMAT)
    scene._roots = roots
    scene._origins = tuple(importers.Origin.of(imp, embedded=True) for imp in imported)
    limits.check_scene(scene, name)
    _format1_notice(data, name, base_dir)
    for imp in imported:  # mesh objects naming assets: the scene's own camera and lights stand
        importers.announce(imp, embedded=True)
    return scene


def _read_text(path: Path) -> str:
    """The UTF-8 text of the scene file ``path`` (a regular file of at most MAX_SCENE_BYTES)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open
        with open(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise _error(f"{path}: not a regular file")
            raw = fh.read(MAX_SCENE_BYTES + 1)
    except OSError as exc:
        raise _error(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_SCENE_BYTES:
        raise _error(
            f"{path}: larger than {MAX_SCENE_BYTES // 2**20} MB; "
            "a scene file is text, meshes go in their own files"
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise _error(f"{path}: not UTF-8 text: byte 0x{raw[exc.start]:02x} at line {line}") from None


def load(path: str | Path) -> Scene:
    """Load and validate the scene file at ``path``; errors name it as given (``scenes/a.toml``).
    An asset (``.gltf``, ``.glb``, ``.obj``) is loaded as if imported (``scenes.importers``,
    docs/import.md)."""
    name = os.fspath(path)
    path = Path(path)
    if importers.is_asset(path):
        imp, folder = importers.converted(path)
        scene = _validate(imp.data, name, folder)
        scene._origins = (importers.Origin.of(imp),)
        importers.announce(imp)
        return scene
    return loads(_read_text(path), name=name, base_dir=path.parent, roots=roots_of(path))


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
            if not re.fullmatch(r"[0-9]+", part):  # ASCII digits: "²".isdigit() is True
                raise _error(
                    f"--set {shorten(key)}: {shorten(here)} is an array, address its "
                    f"items by index 0..{len(node) - 1}, not {shorten(part)!r}"
                )
            if len(part) > 9 or int(part) >= len(node):  # 4301 digits: no int() at all
                raise _error(
                    f"--set {shorten(key)}: {shorten(here)} has {len(node)} item(s), "
                    f"index {shorten(part)} is out of range"
                )
            part = int(part)
        elif not isinstance(node, dict):
            raise _error(f"--set {shorten(key)}: {shorten(here)} is a value, not a table or array")
        if i == len(parts) - 1:
            node[part] = value
        else:
            node = node[part] if isinstance(node, list) else node.setdefault(part, {})


def with_overrides(
    scene: Scene, overrides: dict[str, object], name: str = "--set", base_dir: Path | None = None
) -> Scene:
    """A copy of ``scene`` with dotted keys replaced (``{"local.shading": "flat"}``), re-validated.

    Array items are addressed by index: ``{"objects.0.material": "red"}``. A relative file
    path given (``glsl.vertex``, ``objects.0.file``) is relative to ``base_dir``, like the
    file's own paths: the command line passes the scene file's folder (default: the working
    directory).
    """
    data = _as_lists(scene.model_dump(exclude_none=True))
    for key, value in overrides.items():
        _set(data, key, value)
    out = _validate(data, name, base_dir or Path.cwd(), scene._roots).as_written(scene.written_format)
    out._origins = scene._origins + out._origins  # the assets were expanded when it was loaded
    return out


def library(pattern: str = "*.toml") -> list[Path]:
    """The scene files of the library (``scenes/*.toml``), sorted by name."""
    return sorted(LIBRARY_DIR.glob(pattern))
