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
first occurrence in that range. Only used on an error: a bisection over the
lines, so a file of ``n`` lines costs about ``log2(n)`` parses (plus the lines of a
multi-line value); files over :data:`MAX_LINES` lines or :data:`MAX_BYTES` get no position.
"""

from __future__ import annotations

import re
import tomllib

#: A key path as the error lines write it: ``lights[0].cutoff``, ``materials.clay.kd``.
KEY_PATH = re.compile(r"[A-Za-z0-9_\-]+(?:\.[A-Za-z0-9_\-]+|\[\d+\])*")
_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")
#: Files longer than this many lines or bytes are not searched (a scene file is ~150 lines).
MAX_LINES, MAX_BYTES = 20000, 1 << 20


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
    """(first, last) 0-based: the lines between the last parsing prefix without ``parts`` and
    the first with it; None if the whole text does not hold it.

    A bisection over ``n``, the number of lines, of "the first prefix of at least ``n`` lines
    that parses holds ``parts``": false then true, since a longer prefix that parses holds
    every key a shorter one holds (a prefix inside a multi-line value does not parse and is
    passed over)."""
    parsed: dict[int, object] = {}

    def data(n):  # the document of the first n lines, or None if they do not parse
        if n not in parsed:
            try:
                parsed[n] = tomllib.loads("".join(lines[:n]))
            except (tomllib.TOMLDecodeError, RecursionError, ValueError):
                parsed[n] = None
        return parsed[n]

    def parsing_from(n):  # the first prefix of at least n lines that parses (the whole text does)
        return next(m for m in range(n, len(lines) + 1) if m == len(lines) or data(m) is not None)

    def holds(n):
        found = data(parsing_from(n))
        return found is not None and _holds(found, parts)

    if not holds(len(lines)):
        return None
    lo, hi = 0, len(lines)  # holds(0) is false: the empty prefix holds no key
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if holds(mid):
            hi = mid
        else:
            lo = mid
    end = parsing_from(hi)
    start = next(m for m in range(end - 1, -1, -1) if m == 0 or data(m) is not None)
    return start, end - 1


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
    if len(lines) > MAX_LINES or len(text) > MAX_BYTES:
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
