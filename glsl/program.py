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

import os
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


#: The largest shader file (the lecture's are a few KB); larger is refused before it is read.
MAX_SHADER_BYTES = 1 << 20
#: The most elements a literal array size in a shader may ask for (the lecture's arrays hold
#: a few lights; Mesa's linker spent over 10 minutes on ``uniform vec3 x[100000000];``).
MAX_ARRAY_ELEMENTS = 4096
_ARRAY = re.compile(r"\[\s*(0[xX][0-9a-fA-F]+|\d+)\s*[uU]?\s*\]")  # decimal, octal (0...), hex


def _literal(text: str) -> int:
    """A GLSL integer literal's value (at most 20 digits are looked at: larger is huge anyway)."""
    digits = text[:22]
    if digits[:2] in ("0x", "0X"):
        return int(digits, 16)
    return (
        int(digits, 8)
        if len(digits) > 1 and digits[0] == "0" and digits.isdigit() and set(digits) <= set("01234567")
        else int(digits)
    )


def read_shader(path: Path) -> str:
    """The UTF-8 text of a shader file: a regular file (a FIFO does not block) of at most
    MAX_SHADER_BYTES; anything else is one :class:`ShaderError` line naming the file."""
    import stat

    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with open(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise ShaderError(f"{path}: not a regular file")
            raw = fh.read(MAX_SHADER_BYTES + 1)
    except OSError as exc:
        raise ShaderError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_SHADER_BYTES:
        raise ShaderError(f"{path}: larger than {MAX_SHADER_BYTES // 1024} KB; a shader is text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ShaderError(f"{path}:{line}: not UTF-8 text: byte 0x{raw[exc.start]:02x}") from None
    for number, line in enumerate(text.splitlines(), start=1):
        for size in _ARRAY.findall(line):
            if len(size) > 12 or _literal(size) > MAX_ARRAY_ELEMENTS:
                raise ShaderError(
                    f"{path}:{number}: an array of {size[:20]} elements, above the "
                    f"limit of {MAX_ARRAY_ELEMENTS} (docs/limits.md)"
                )
    return text


def assemble(path: Path, defines: dict[str, int] | None = None) -> Source:
    """The text of shader ``path`` with its includes pasted and ``defines`` after ``#version``."""
    path = Path(path)
    source = Source("", [path])
    lines = []
    for number, line in enumerate(read_shader(path).splitlines(), start=1):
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
    from lightcheck.scenes import limits

    for folder in (parent.parent, BUILTIN_DIR):
        candidate = folder / name
        if (
            folder == parent.parent
            and not limits.outside_allowed()
            and not candidate.resolve().is_relative_to(folder.resolve())
        ):
            raise ShaderError(
                f'{parent}:{number}: #include "{name}": outside the shader\'s folder; '
                f"--allow-outside (or {limits.OUTSIDE_ENV}=1) allows it"
            )
        if candidate.is_file():
            break
    else:
        raise ShaderError(
            f'{parent}:{number}: #include "{name}": no such file next to it or among the built-in shaders'
        )
    if candidate in source.files:
        raise ShaderError(f'{parent}:{number}: #include "{name}": included twice')
    source.files.append(candidate)
    k = len(source.files) - 1
    body = [line for line in read_shader(candidate).splitlines()]
    if any(_INCLUDE.match(line) for line in body):
        raise ShaderError(f"{candidate}: nested #include is not supported")
    return [f"#line 1 {k}", *body]


_STAGES = {"vertex_shader": "vertex", "fragment_shader": "fragment", "geometry_shader": "geometry"}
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
    detail = next(
        (
            line.strip()
            for line in message.splitlines()
            if line.strip()
            and line.strip() not in _STAGES
            and line.strip() not in _LOG_HEADERS
            and not line.startswith("=")
            and "Compiler failed" not in line
            and "Linker failed" not in line
        ),
        message.strip() or "unknown error",
    )
    names = " + ".join(str(s.files[0]) for s in sources.values())
    return ShaderError(f"{names}: link error: {detail}")


def link(ctx, vertex: Source, fragment: Source, geometry: Source | None = None):
    """A moderngl program from assembled sources; a failure is one :class:`ShaderError` line."""
    import moderngl

    sources = {"vertex": vertex, "fragment": fragment}
    if geometry is not None:
        sources["geometry"] = geometry
    try:
        return ctx.program(
            vertex_shader=vertex.text,
            fragment_shader=fragment.text,
            geometry_shader=geometry.text if geometry is not None else None,
        )
    except moderngl.Error as exc:
        raise compile_error(str(exc), sources) from None


#: Seconds the driver may take to compile and link a user's shaders (a trial in a child process).
#: (``$LIGHTCHECK_SHADER_BUDGET_S`` where set, read at each trial: ``budget.env_seconds``)
COMPILE_BUDGET_S, COMPILE_BUDGET_ENV = 60.0, "LIGHTCHECK_SHADER_BUDGET_S"
#: Address space of that child (its own Mesa/LLVM included).
COMPILE_MEMORY = 16 * 2**30


def trial_link(vertex: Source, fragment: Source, budget_s: float | None = None) -> None:
    """Compile and link a user's shaders once in a child process with a time and memory budget.

    The driver runs in native code that no signal interrupts (Mesa spent over 10 minutes
    on ``uniform vec3 x[N]`` with a huge N given by a macro, deaf to SIGINT and SIGTERM).
    The child is killed when the budget is spent (or dies with this process, on Ctrl-C);
    a compile error is the usual :class:`ShaderError` line, and the real link in this
    process follows only a trial that succeeded.
    """
    from lightcheck.scenes import budget as child

    from . import trial

    seconds = child.env_seconds(COMPILE_BUDGET_ENV, COMPILE_BUDGET_S) if budget_s is None else budget_s
    names = f"{vertex.files[0]} + {fragment.files[0]}"
    try:
        error = child.call(
            trial,
            "link",
            (vertex.text, fragment.text),
            seconds=seconds,
            memory=COMPILE_MEMORY,
            what=f"{names}: the driver",
            standalone=True,
        )
    except child.BudgetError as exc:
        if exc.kind == "time":
            raise ShaderError(
                f"{names}: the driver took more than {seconds:g} s to compile and link "
                "them (stopped); arrays or macros too large? (docs/limits.md)"
            ) from None
        reason = exc.reason or f"more than {COMPILE_MEMORY >> 30} GB of memory"
        raise ShaderError(f"{names}: the driver failed compiling them ({reason[:120]})") from None
    if error is not None:
        raise compile_error(error, {"vertex": vertex, "fragment": fragment})
