"""Where a key of a scene file stands in its TOML text: ``position(text, "lights[0].cutoff")``.

Python's ``tomllib`` (the parser the loader uses) gives no positions, and no
well-kept TOML library does either (``tomlkit`` keeps the layout for
round-trips but no line numbers). So the locator asks ``tomllib`` itself,
which keeps the answer consistent with what was loaded: the key's table
appears in the parsed document from the first line on which the prefix of
the text up to that line parses and holds it. The line is the first one
between the last prefix without the key and that first prefix with it that
names the key (the key's own name, or a ``[table]``/``[[array]]`` header
holding it), so a multi-line array is reported at its ``key =`` line. The
column (1-based) is where that name starts.

A key that is not in the file (``camera.fov`` missing) is reported at the
deepest part of its path that is (the ``[camera]`` header); a path none of
whose parts is in the file gets no position. Items of a multi-line array of
inline tables all share the array's range, so their key is reported at its
first occurrence in that range. Only used on an error: a file of ``n`` lines
costs at most ``n`` parses of a few kB.
"""

from __future__ import annotations

import re
import tomllib

#: A key path as the error lines write it: ``lights[0].cutoff``, ``materials.clay.kd``.
KEY_PATH = re.compile(r"[A-Za-z0-9_\-]+(?:\.[A-Za-z0-9_\-]+|\[\d+\])*")
_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")
#: Files longer than this many lines are not searched (a scene file is ~150 lines).
MAX_LINES = 5000


def split(key: str) -> tuple:
    """``"lights[0].cutoff"`` -> ``("lights", 0, "cutoff")``."""
    return tuple(int(i) if i else name for name, i in _PART.findall(key))


def _holds(data, parts: tuple) -> bool:
    node = data
    for part in parts:
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                return False
        elif not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def _first_line(lines: list[str], parts: tuple) -> tuple[int, int] | None:
    """(first, last) 0-based: the lines between the last parsed prefix without ``parts`` and the
    first with it; None if the whole text does not hold it."""
    start = 0
    for n in range(1, len(lines) + 1):
        try:
            data = tomllib.loads("".join(lines[:n]))
        except (tomllib.TOMLDecodeError, RecursionError, ValueError):
            continue
        if _holds(data, parts):
            return start, n - 1
        start = n
    return None


def _name_in(line: str, name: str) -> int | None:
    """The 0-based column where ``name`` stands as a key (bare or quoted) in ``line``."""
    for quoted in (re.escape(name), re.escape(f'"{name}"'), re.escape(f"'{name}'")):
        match = re.search(rf"(?<![A-Za-z0-9_\-\"']){quoted}(?![A-Za-z0-9_\-\"'])", line)
        if match:
            return match.start()
    return None


def position(text: str, key: str | tuple) -> tuple[int, int] | None:
    """``(line, column)``, both 1-based, of ``key`` (or of the deepest part of it in the file)."""
    parts = split(key) if isinstance(key, str) else tuple(key)
    lines = text.splitlines(keepends=True)
    if len(lines) > MAX_LINES:
        return None
    while parts:
        found = _first_line(lines, parts)
        if found is not None:
            names = [p for p in parts if isinstance(p, str)]
            first, last = found
            for number in range(first, last + 1):
                code = lines[number].split("#", 1)[0] if "#" in lines[number] else lines[number]
                column = _name_in(code, names[-1]) if names else None
                if column is not None:
                    return number + 1, column + 1
            return first + 1, 1 + len(lines[first]) - len(lines[first].lstrip())
        parts = parts[:-1]
    return None
