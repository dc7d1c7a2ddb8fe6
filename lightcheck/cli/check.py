"""``lightcheck check``: validate scene files (and compile their ``[glsl]`` shaders).

One line per bad file on stderr, ``path:line:column: key: reason`` (the path as given, the
line and column of the offending key where the file has it: the format editors and CI
annotators read); warnings the same way. A folder stands for the scene files under it
(``scenes.scene_files``). ``--json``: one JSON record per file per line on stdout
(JSON Lines): ``file``, ``ok``, ``errors`` and ``warnings`` (each ``line``, ``column``,
``key``, ``message``) and ``glsl`` (``"compiled"``, ``"none"`` or ``"not compiled: why"``).
"""

from __future__ import annotations

import json
import sys

from lightcheck import scenes
from lightcheck.scenes import locate

from .options import EXIT_INPUT, add_allow_large


def _problem(message: str, *, line=None, column=None, key=None, reason=None) -> dict:
    return {"line": line, "column": column, "key": key, "message": reason or message, "text": message}


def _error_record(exc: scenes.SceneError) -> dict:
    return _problem(str(exc), line=exc.line, column=exc.column, key=exc.key, reason=exc.reason)


def _warnings(path: str, scene) -> list[dict]:
    """kd + ks > 1: allowed, rendered as given, but not energy-conserving."""
    out, text = [], None
    for name, material in scene.materials.items():
        if not material.albedo_exceeds_one:
            continue
        if text is None:
            try:
                text = open(path, encoding="utf-8").read()
            except OSError:
                text = ""
        key = f"materials.{name}"
        where = locate.position(text, ("materials", name)) if text else None
        head = f"{path}:{where[0]}:{where[1]}" if where else path
        total = max(d + s for d, s in zip(material.kd, material.ks))
        reason = f"warning: kd + ks = {total:g} > 1, the surface can reflect more light than it receives"
        out.append(
            _problem(
                f"{head}: {key}: {reason}",
                line=where and where[0],
                column=where and where[1],
                key=key,
                reason=reason,
            )
        )
    return out


def _glsl(scene, errors: list, warnings: list) -> str:
    """Compile the scene's own shaders: an error if they do not build, a warning without OpenGL."""
    if scene.glsl is None:
        return "none"
    from lightcheck import glsl

    try:
        glsl.check_shaders(scene)
    except glsl.ShaderError as exc:
        errors.append(_problem(str(exc), key="glsl"))
        return "failed"
    except glsl.GlslSetupError as exc:
        reason = f"warning: shaders not compiled: {exc}"
        warnings.append(_problem(f"{scene._source}: glsl: {reason}", key="glsl", reason=reason))
        return f"not compiled: {exc}"
    return "compiled"


def check_file(path: str) -> dict:
    """The record of one scene file (``--json``'s line)."""
    errors, warnings, shaders = [], [], "none"
    try:
        scene = scenes.load(path)
    except scenes.SceneError as exc:
        errors.append(_error_record(exc))
    else:
        warnings += _warnings(path, scene)
        shaders = _glsl(scene, errors, warnings)
    return {"file": path, "ok": not errors, "errors": errors, "warnings": warnings, "glsl": shaders}


def _records(given: list[str]):
    """Each file's record; a folder without scene files is a bad record of its own."""
    for arg in given:
        try:
            paths = scenes.scene_files([arg])
        except scenes.SceneError as exc:
            yield {"file": arg, "ok": False, "errors": [_error_record(exc)], "warnings": [], "glsl": "none"}
            continue
        for path in paths:
            yield check_file(path)


def run(args) -> int:
    bad = count = 0
    for record in _records(args.scenes):
        count += 1
        bad += not record["ok"]
        if args.json:
            print(json.dumps(record), flush=True)
            continue
        for problem in record["errors"] + record["warnings"]:
            print(problem["text"], file=sys.stderr)
    if not bad and not args.json:
        print(f"{count} scene file(s) OK")
    return EXIT_INPUT if bad else 0


def register(sub):
    p = sub.add_parser(
        "check",
        help="validate scene files and compile their shaders "
        "(one line per problem: file:line:column: key: reason)",
    )
    p.add_argument(
        "scenes", nargs="+", metavar="SCENE", help="scene files, or folders (every scene *.toml under them)"
    )
    p.add_argument(
        "--json", action="store_true", help="one JSON record per file per line on stdout (JSON Lines)"
    )
    add_allow_large(p)
    p.set_defaults(func=run)
    return p
