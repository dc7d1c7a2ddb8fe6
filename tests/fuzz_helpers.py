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
    float("nan"),
    float("inf"),
    -float("inf"),
    1e300,
    -1e300,
    1e38,
    3.5e38,
    1e-320,
    5e-324,
    -0.0,
    0.0,
    -1.0,
    1e-45,
    2**31,
    2**40,
    -(2**31),
    2**63 - 1,
    10**30,
    0,
    1,
    True,
    False,
    "32",
    "yes",
    "",
    "x" * 100_000,
    [],
    [1.0],
    [1.0, 2.0],
    [True, False, 0],
    ["a", "b", "c"],
    [1e300, 1e300, 1e300],
    [0.0, 0.0, 0.0],
    [1e-320, 1e-320, 1e-320],
    {},
    {"x": 1},
    [[1.0] * 4] * 4,
    "phong",
    "mesh",
    "area",
    1e6,
    1e12,
    4097,
    100_000,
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
        new = rng.choice(
            [
                0,
                0.0,
                -value,
                value * 0.5,
                value * 2,
                value * 1e3,
                value * 1e-3,
                5e-324 if isinstance(value, float) else 1,
                value + 1e-7,
            ]
        )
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
        return text[:at] + rng.choice([b"\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\x80"]) + text[
            at:
        ], "bad byte"
    if kind == "cut":
        return text[:at], f"cut at {at}"
    if kind == "deep":
        return text + b"\ndeep = " + b"[" * 500 + b"]" * 500 + b"\n", "500-deep array"
    if kind == "digits":
        return text + b"\nhuge = " + b"7" * 5001 + b"\n", "5001-digit integer"
    if kind == "nul":
        return text[:at] + b"\x00" + text[at:], "NUL byte"
    flipped = bytes([text[at] ^ (1 << rng.randrange(8))])
    return text[:at] + flipped + text[at + 1 :], f"bit flip at {at}"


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


# -- mesh files and shaders (issue 25) -------------------------------------------------

_PLY_HEAD = (
    "ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
    "property float z\nelement face {nf}\nproperty list {ct} {it} vertex_indices\nend_header\n"
)
_CODES = {"int": "i", "uint": "I", "short": "h", "uchar": "B", "float": "f"}


def _grid(rng: random.Random):
    n = rng.randint(1, 6)
    vertices = [(x, y, 0.0) for y in range(n + 1) for x in range(n + 1)]
    faces = [
        (y * (n + 1) + x, y * (n + 1) + x + 1, (y + 1) * (n + 1) + x) for y in range(n) for x in range(n)
    ]
    return vertices, faces


def _ply(vertices, faces, rng, fmt, nv=None, nf=None, it="int", ct="uchar") -> bytes:
    import struct

    head = _PLY_HEAD.format(
        fmt=fmt, nv=len(vertices) if nv is None else nv, nf=len(faces) if nf is None else nf, ct=ct, it=it
    ).encode()
    if fmt == "ascii":
        body = "".join(" ".join(repr(c) for c in v) + "\n" for v in vertices)
        body += "".join(f"{len(f)} " + " ".join(str(i) for i in f) + "\n" for f in faces)
        return head + body.encode()
    code = _CODES[it]
    body = b"".join(struct.pack("<3f", *v) for v in vertices)
    for f in faces:
        f = [max(min(int(i) if code != "f" else i, 2**31 - 1), -(2**31)) for i in f]
        if code in "IB":
            f = [i % (256 if code == "B" else 2**32) for i in f]
        if code == "h":
            f = [max(min(i, 32767), -32768) for i in f]
        body += struct.pack(f"<{_CODES[ct]}{len(f)}{code}", len(f) % 256, *f)
    return head + body


def mesh_mutant(rng: random.Random) -> tuple[str, bytes, str]:
    """One mutated mesh file: (name, bytes, what was done). About half are valid-looking."""
    vertices, faces = _grid(rng)
    kind = rng.choice(["ply-ascii", "ply-binary", "obj"])
    fault = rng.choice(
        [
            "none",
            "index",
            "negative",
            "huge",
            "count-vertices",
            "count-faces",
            "count-words",
            "nan",
            "truncate",
            "flip",
            "two",
            "float-type",
            "polygon",
            "empty-face",
            "short-type",
        ]
    )
    nv = nf = None
    it = "int"
    faces = [list(f) for f in faces]
    vertices = [list(v) for v in vertices]
    if fault == "index":
        faces[rng.randrange(len(faces))][rng.randrange(3)] = len(vertices) + rng.choice([0, 1, 999999])
    elif fault == "negative":
        faces[rng.randrange(len(faces))][rng.randrange(3)] = -rng.randint(1, 10)
    elif fault == "huge":
        faces[0][0] = rng.choice([2**31 - 1, 2**32 - 1, 10**12])
    elif fault == "count-vertices":
        nv = rng.choice([0, len(vertices) + 1, 2 * 10**9, len(vertices) - 1])
    elif fault == "count-faces":
        nf = rng.choice([0, len(faces) + 1, 5 * 10**6, 2 * 10**9])
    elif fault == "nan":
        vertices[rng.randrange(len(vertices))][rng.randrange(3)] = rng.choice([math.nan, math.inf])
    elif fault == "two":
        faces[rng.randrange(len(faces))] = faces[0][:2]
    elif fault == "float-type":
        it = "float"
    elif fault == "short-type":
        it = rng.choice(["short", "uint", "uchar"])
    elif fault == "polygon":
        faces[0] = faces[0] + [rng.randrange(len(vertices) + 2) for _ in range(rng.randint(1, 5))]
    elif fault == "empty-face":
        faces[0] = []
    if kind == "obj":
        lines = [f"v {' '.join(repr(c) for c in v)}" for v in vertices]
        lines += ["f " + " ".join(str(i + 1 if i >= 0 else i) for i in f) for f in faces]
        if fault == "count-words":
            lines[rng.randrange(len(lines))] += " " + rng.choice(["x", "1.5", "9" * 30, "//", "1/2/3"])
        blob = ("\n".join(lines) + "\n").encode()
        name = "m.obj"
    else:
        fmt = "ascii" if kind == "ply-ascii" else "binary_little_endian"
        if fault == "count-words":
            nv = rng.choice(["-3", "x", "1e9", "9" * 40])
        blob = _ply(vertices, faces, rng, fmt, nv=nv, nf=nf, it=it)
        name = "m.ply"
    if fault == "truncate":
        blob = blob[: rng.randrange(1, len(blob))]
    elif fault == "flip":
        data = bytearray(blob)
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        blob = bytes(data)
    return name, blob, f"{kind}/{fault}"


def shader_mutant(rng: random.Random) -> tuple[bytes, str]:
    """A fragment shader with one fault: size, arrays, macros, encodings, includes."""
    base = "#version 330 core\nout vec4 colour;\nuniform vec3 light[{n}];\nvoid main() {{ colour = vec4(1.0); }}\n"
    fault = rng.choice(
        [
            "none",
            "array",
            "blank-lines",
            "latin1",
            "nul",
            "include-abs",
            "include-up",
            "huge",
            "macro",
            "bom",
            "two-outs",
        ]
    )
    text = base.format(n=rng.choice([1, 4, 64]))
    if fault == "array":
        text = base.format(n=rng.choice([4097, 100000000, "99999999999999999999", "0x7fffffff"]))
    elif fault == "blank-lines":
        text = text.replace("out vec4", "\n" * 50000 + "out vec4")
    elif fault == "latin1":
        return text.replace("void", "// caf\xe9\nvoid").encode("latin-1"), fault
    elif fault == "nul":
        return text.encode().replace(b"void", b"\x00void"), fault
    elif fault == "include-abs":
        text = text.replace("void", '#include "/etc/passwd"\nvoid')
    elif fault == "include-up":
        text = text.replace("void", '#include "../../../../etc/hostname"\nvoid')
    elif fault == "huge":
        text = text + "//" + "x" * (1 << 20) + "\n"
    elif fault == "macro":
        text = text.replace("void", "#define A(x) x x\n#define B A(A(A(A(A(A(1))))))\nvoid")
    elif fault == "bom":
        return b"\xef\xbb\xbf" + text.encode(), fault
    elif fault == "two-outs":
        text = text.replace("out vec4 colour;", "out vec4 colour;\nout vec3 other;")
    return text.encode(), fault
