"""Mutants of the library's scene files, for the fuzz test (test_fuzz_scenes.py).

A mutant is a scene file with one or two faults of the kinds an author (or an
attacker) makes: a deleted key, a wrong type, NaN, inf, a huge, tiny or
denormal number, a long string, deep nesting, an unknown key, bad bytes or a
truncated file. Data-level mutants are written back as TOML by ``dumps``
(tables inline); byte-level ones change the file's text.
"""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

from lightcheck import scenes


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # ASCII with \uXXXX escapes: a valid TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dumps(data: dict) -> str:
    """TOML text for ``data`` (every value on one line, tables inline)."""
    return "".join(f"{json.dumps(str(k))} = {_value(v)}\n" for k, v in data.items())


def library_scenes() -> list[Path]:
    root = scenes.LIBRARY_DIR
    return sorted([*root.glob("*.toml"), *root.glob("calibration/*.toml"), *root.glob("stress/*.toml")])


def load_data(path: Path) -> dict:
    """The scene's TOML data with mesh paths made absolute (mutants live elsewhere)."""
    import tomllib

    data = tomllib.loads(path.read_text(encoding="utf-8"))
    for obj in data.get("objects", []):
        if "file" in obj:
            obj["file"] = str((path.parent / obj["file"]).resolve())
    return data


def _paths(node, prefix=()):
    """Every (path, value) below ``node``, tables and arrays included."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        yield prefix + (k,), v
        if isinstance(v, (dict, list)):
            yield from _paths(v, prefix + (k,))


def _parent(data, path):
    node = data
    for k in path[:-1]:
        node = node[k]
    return node


def _nested(depth: int):
    v = 1.0
    for _ in range(depth):
        v = [v]
    return v


ODD_VALUES = [
    float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 1e38, 3.5e38, 1e-320, 5e-324,
    -0.0, 0.0, -1.0, 1e-45, 2**31, 2**40, -(2**31), 2**63 - 1, 10**30, 0, 1, True, False,
    "32", "yes", "", "x" * 100_000, [], [1.0], [1.0, 2.0], [True, False, 0], ["a", "b", "c"],
    [1e300, 1e300, 1e300], [0.0, 0.0, 0.0], [1e-320, 1e-320, 1e-320], {}, {"x": 1},
    [[1.0] * 4] * 4, "phong", "mesh", "area", 1e6, 1e12, 4097, 100_000,
]


def mutate_data(data: dict, rng: random.Random) -> tuple[dict, str]:
    """One data-level mutation of a deep copy of ``data``; returns (mutant, what was done)."""
    data = json.loads(json.dumps(data))
    paths = list(_paths(data))
    path, value = rng.choice(paths)
    parent, key = _parent(data, path), path[-1]
    where = ".".join(map(str, path))
    numbers = [(p, v) for p, v in paths if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if numbers and rng.random() < 0.35:  # an in-range nudge: mostly accepted, then rendered
        path, value = rng.choice(numbers)
        parent, key = _parent(data, path), path[-1]
        new = rng.choice([0, 0.0, -value, value * 0.5, value * 2, value * 1e3, value * 1e-3,
                          5e-324 if isinstance(value, float) else 1, value + 1e-7])
        parent[key] = new
        return data, f"{'.'.join(map(str, path))} = {_value(new)}"
    kind = rng.choice(["delete", "odd", "odd", "odd", "scale", "nest", "unknown", "empty", "dup"])
    if kind == "delete":
        del parent[key]
        return data, f"delete {where}"
    if kind == "odd":
        new = rng.choice(ODD_VALUES)
        parent[key] = new
        return data, f"{where} = {_value(new)[:40]}"
    if kind == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
        factor = rng.choice([1e6, 1e-6, 1e30, 1e-30, -1, 1e300, 10**12])
        parent[key] = value * factor
        return data, f"{where} *= {factor}"
    if kind == "nest":
        depth = rng.choice([50, 200, 600])
        parent[key] = _nested(depth)
        return data, f"{where} nested {depth} deep"
    if kind == "unknown" and isinstance(value, dict):
        value[rng.choice(["zoom", "colour", "x" * 5000, "type"])] = 1
        return data, f"unknown key in {where}"
    if kind == "empty" and isinstance(value, (list, dict)):
        parent[key] = type(value)()
        return data, f"{where} emptied"
    if kind == "dup" and isinstance(value, list) and value:
        value.extend(value * rng.choice([1, 100]))
        return data, f"{where} repeated"
    parent[key] = rng.choice(ODD_VALUES)
    return data, f"{where} = odd"


def mutate_bytes(text: bytes, rng: random.Random) -> tuple[bytes, str]:
    """One byte-level mutation: bad bytes, a cut, deep nesting or a huge integer in the text."""
    kind = rng.choice(["bad", "cut", "deep", "digits", "nul", "flip"])
    at = rng.randrange(len(text))
    if kind == "bad":
        return text[:at] + rng.choice([b"\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\x80"]) + text[at:], "bad byte"
    if kind == "cut":
        return text[:at], f"cut at {at}"
    if kind == "deep":
        return text + b"\ndeep = " + b"[" * 500 + b"]" * 500 + b"\n", "500-deep array"
    if kind == "digits":
        return text + b"\nhuge = " + b"7" * 5001 + b"\n", "5001-digit integer"
    if kind == "nul":
        return text[:at] + b"\x00" + text[at:], "NUL byte"
    flipped = bytes([text[at] ^ (1 << rng.randrange(8))])
    return text[:at] + flipped + text[at + 1:], f"bit flip at {at}"


def mutants(rng: random.Random, per_scene: int):
    """(name, bytes, what) for ``per_scene`` mutants of every library scene."""
    for path in library_scenes():
        data = load_data(path)
        base = dumps(data).encode()
        for i in range(per_scene):
            name = f"{path.stem}-{i:03d}.toml"
            if rng.random() < 0.2:
                blob, what = mutate_bytes(base, rng)
            else:
                mutant, what = mutate_data(data, rng)
                if rng.random() < 0.3:
                    mutant, more = mutate_data(mutant, rng)
                    what += "; " + more
                try:
                    blob = dumps(mutant).encode()
                except RecursionError:
                    continue
            yield name, blob, f"{path.name}: {what}"
