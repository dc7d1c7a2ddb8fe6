"""Shader sources to linked programs: ``#include``, ``#define`` switches, and one-line errors.

A shader file is plain GLSL 3.30 core. Two conveniences, both resolved here before the
driver sees the text:

- ``#include "name.glsl"`` (alone on a line) pastes that file, looked up next to the
  including file, then among the built-in shaders;
- the built-in shaders get their switches as ``#define NAME 0|1`` lines after ``#version``.

Every pasted file gets a ``#line 1 K`` directive, so the driver's messages ("K:LINE(COL):
error: ...") are mapped back to the file and line they came from.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from lightcheck.scenes import SceneError

BUILTIN_DIR = Path(__file__).parent / "shaders"
_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_VERSION = re.compile(r"^\s*#\s*version\b")
# Mesa: "0:12(5): error: msg"; NVIDIA: "0(12) : error C1008: msg"; AMD/Intel: "ERROR: 0:12: msg"
_MESSAGE = re.compile(r"(?:ERROR:\s*)?(\d+)[:(](\d+)\)?(?:\(\d+\))?\s*:\s*(?:error|ERROR)?:?\s*(.*)")


class ShaderError(SceneError):
    """A shader cannot be used: ``str(err)`` is one line, ``file:line: reason``."""


@dataclass
class Source:
    """A stage's text for the driver and the files its ``#line`` source numbers stand for."""
    text: str
    files: list = field(default_factory=list)  # source number K -> Path


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ShaderError(f"{path}: cannot read: {exc.strerror or exc}") from None


def assemble(path: Path, defines: dict[str, int] | None = None) -> Source:
    """The text of shader ``path`` with its includes pasted and ``defines`` after ``#version``."""
    path = Path(path)
    source = Source("", [path])
    lines = []
    for number, line in enumerate(_read(path).splitlines(), start=1):
        match = _INCLUDE.match(line)
        if match:
            lines.extend(_include(path, number, match.group(1), source))
            lines.append(f"#line {number + 1} 0")
        elif _VERSION.match(line) and defines:
            lines.append(line)
            lines.extend(f"#define {k} {int(v)}" for k, v in defines.items())
            lines.append(f"#line {number + 1} 0")
        else:
            lines.append(line)
    source.text = "\n".join(lines) + "\n"
    return source


def _include(parent: Path, number: int, name: str, source: Source) -> list[str]:
    for folder in (parent.parent, BUILTIN_DIR):
        candidate = folder / name
        if candidate.is_file():
            break
    else:
        raise ShaderError(f"{parent}:{number}: #include \"{name}\": no such file next to it "
                          "or among the built-in shaders")
    if candidate in source.files:
        raise ShaderError(f"{parent}:{number}: #include \"{name}\": included twice")
    source.files.append(candidate)
    k = len(source.files) - 1
    body = [line for line in _read(candidate).splitlines()]
    if any(_INCLUDE.match(line) for line in body):
        raise ShaderError(f"{candidate}: nested #include is not supported")
    return [f"#line 1 {k}", *body]


_STAGES = {"vertex_shader": "vertex", "fragment_shader": "fragment",
           "geometry_shader": "geometry"}
_LOG_HEADERS = {"Program"}


def compile_error(message: str, sources: dict[str, Source]) -> ShaderError:
    """The driver's compile or link log as one line: file, line and its first message."""
    stage = None
    for line in message.splitlines():
        line = line.strip()
        if line in _STAGES:
            stage = _STAGES[line]
            continue
        match = _MESSAGE.match(line)
        if stage in sources and match:
            k, number, text = int(match.group(1)), match.group(2), match.group(3).strip()
            files = sources[stage].files
            where = files[k] if k < len(files) else files[0]
            return ShaderError(f"{where}:{number}: {stage} shader: {text}")
    # a link error (or a log we cannot parse): name every file, the first line of the log
    detail = next((line.strip() for line in message.splitlines()
                   if line.strip() and line.strip() not in _STAGES
                   and line.strip() not in _LOG_HEADERS and not line.startswith("=") and "Compiler failed" not in line
                   and "Linker failed" not in line), message.strip() or "unknown error")
    names = " + ".join(str(s.files[0]) for s in sources.values())
    return ShaderError(f"{names}: link error: {detail}")


def link(ctx, vertex: Source, fragment: Source, geometry: Source | None = None):
    """A moderngl program from assembled sources; a failure is one :class:`ShaderError` line."""
    import moderngl

    sources = {"vertex": vertex, "fragment": fragment}
    if geometry is not None:
        sources["geometry"] = geometry
    try:
        return ctx.program(vertex_shader=vertex.text, fragment_shader=fragment.text,
                           geometry_shader=geometry.text if geometry is not None else None)
    except moderngl.Error as exc:
        raise compile_error(str(exc), sources) from None
