"""Checking a .ply or .obj file before any native loader sees it (plain Python and NumPy).

Mitsuba's loaders trust a file's counts and indices: a PLY face naming vertex
999999 of 3 dies with SIGSEGV inside ``mi.load_dict``, a 227-byte PLY
claiming 2e9 vertices reaches its allocator. :func:`inspect` reads the file
here first: the PLY header's counts against the file's size, every face's
indices (integers, at least 3, each naming a vertex of the file), the OBJ
lines' vertices (3 finite numbers) and face indices (1-based or negative
relative ones naming an existing vertex, texture coordinate or normal), and
counts the triangles a polygon of n vertices makes (n - 2). Anything wrong is
a ValueError of one line (``line 12: ...``, ``face 7: ...``), which the scene
loader prefixes with the scene file and the key.

A file larger than :data:`CHILD_BYTES` is checked in a child process with a time and
memory budget (``scenes.budget``): a huge or hostile file cannot hold this process in a
long NumPy call that a Ctrl-C waits for, nor take all the memory. Smaller files are checked
here (the child's start costs more than their whole check). This module imports nothing of
its package (the child loads it alone, with NumPy).
"""

from __future__ import annotations

import math
import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: The most bytes a PLY header may take (the format's own are a few hundred).
HEADER_BYTES = 64 * 1024

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_INDEX_NAMES = ("vertex_indices", "vertex_index")


class TooLarge(ValueError):
    """The file claims more than the triangle limit (``--allow-large`` lifts it)."""

    def __init__(self, what: str, limit: int):
        super().__init__(what)
        self.what, self.limit = what, limit


@dataclass(frozen=True)
class MeshInfo:
    """What a mesh file holds, counted without a native loader."""

    vertices: int
    triangles: int
    #: the file has texture coordinates (PLY u/v, s/t or texture_u/v properties; OBJ vt lines)
    texcoords: bool = False


def _stat_key(path: Path):
    st = path.stat()
    return (str(path), st.st_size, st.st_mtime_ns, st.st_ino)


_memo: dict = {}

#: Files above this size are checked in a child process (``scenes.budget``); smaller ones here.
CHILD_BYTES = 4 * 2**20
#: The child's time budget (``$LIGHTCHECK_MESH_BUDGET_S`` where set, read when a check starts:
#: ``budget.env_seconds``) and its address space: this much plus 8 bytes per byte of the file
#: (the file itself and its faces as int64).
BUDGET_S, BUDGET_ENV = 60.0, "LIGHTCHECK_MESH_BUDGET_S"
BUDGET_MEMORY = 2 * 2**30


def inspect(path, max_faces: int | None = None) -> MeshInfo:
    """Check ``path`` (.ply or .obj) and count its vertices and triangles; ValueError if malformed.

    A PLY header claiming more than ``max_faces`` faces raises :class:`TooLarge`
    before anything past the header is looked at.

    The answer is kept per (path, size, mtime), so a file used by several
    objects is read once.
    """
    path = Path(path)
    key = _stat_key(path)
    if key in _memo:
        return _memo[key]
    if key[1] <= CHILD_BYTES:
        info = _inspect_here(path, max_faces)
    else:
        info = _inspect_in_child(path, max_faces, key[1])
    if len(_memo) > 64:
        _memo.clear()
    _memo[key] = info
    return info


def _inspect_here(path: Path, max_faces: int | None) -> MeshInfo:
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open
    with open(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ValueError("not a regular file")
        data = fh.read()
    kind = path.suffix.lower()
    return _ply(data, max_faces) if kind == ".ply" else _obj(data)


def _inspect_plain(path: str, max_faces: int | None) -> tuple:
    """:func:`_inspect_here` with built-in types only (the child's answer: its classes are its own)."""
    try:
        info = _inspect_here(Path(path), max_faces)
    except TooLarge as exc:
        return ("large", exc.what, exc.limit)
    except OSError as exc:
        return ("os", exc.errno, exc.strerror, exc.filename)
    except ValueError as exc:
        return ("value", str(exc))
    return ("ok", info.vertices, info.triangles, info.texcoords)


def _inspect_in_child(path: Path, max_faces: int | None, size: int) -> MeshInfo:
    import sys

    from . import budget

    answer = budget.call(
        sys.modules[__name__],
        "_inspect_plain",
        (str(path), max_faces),
        seconds=budget.env_seconds(BUDGET_ENV, BUDGET_S),
        memory=BUDGET_MEMORY + 8 * size,
        what="checking it",
        standalone=True,
    )
    if answer[0] == "large":
        raise TooLarge(answer[1], answer[2])
    if answer[0] == "os":
        raise OSError(answer[1], answer[2], answer[3])
    if answer[0] == "value":
        raise ValueError(answer[1])
    return MeshInfo(answer[1], answer[2], answer[3])


# --- PLY ---------------------------------------------------------------------


@dataclass
class _Element:
    name: str
    count: int
    props: list  # (name, type) for a scalar, (name, (count_type, item_type)) for a list


def _count(text: str, what: str) -> int:
    if not re.fullmatch(r"\d{1,12}", text):
        raise ValueError(f"header: {what} count {text[:20]!r} is not a whole number")
    return int(text)


def _ply_header(data: bytes):
    end = re.search(rb"end_header[ \t]*\r?\n", data[:HEADER_BYTES])
    if not data.startswith(b"ply") or end is None:
        raise ValueError("not a PLY file (no 'ply' ... 'end_header' within 64 KB)")
    try:
        lines = data[: end.start()].decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise ValueError("header: not ASCII text") from None
    fmt, elements = None, []
    for n, line in enumerate(lines[1:], 2):
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) == 3:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3:
            elements.append(_Element(words[1], _count(words[2], words[1]), []))
        elif words[0] == "property" and elements and len(words) == 3 and words[1] in _PLY_TYPES:
            elements[-1].props.append((words[2], _PLY_TYPES[words[1]]))
        elif (
            words[0] == "property"
            and elements
            and len(words) == 5
            and words[1] == "list"
            and words[2] in _PLY_TYPES
            and words[3] in _PLY_TYPES
        ):
            elements[-1].props.append((words[4], (_PLY_TYPES[words[2]], _PLY_TYPES[words[3]])))
        else:
            raise ValueError(f"header line {n}: cannot read {line[:40]!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise ValueError(f"header: unknown format {fmt!r}")
    return fmt, elements, end.end()


def _min_bytes(element: _Element, fmt: str) -> int:
    """The fewest bytes one item of ``element`` can take in ``fmt``."""
    if fmt == "ascii":
        return 2 * len(element.props)  # "0 " per value at least
    return sum(np.dtype(t if isinstance(t, str) else t[0]).itemsize for _, t in element.props)


def _face_lists(element: _Element, fmt: str, body: bytes, offset: int, vertices: int):
    """Counts and indices of the faces (a list of arrays, one per face, or one 2D array)."""
    index = [i for i, (name, _) in enumerate(element.props) if name in _INDEX_NAMES]
    if not index:
        raise ValueError(f"element {element.name!r} has no vertex_indices list")
    kind = element.props[index[0]][1]
    if isinstance(kind, str):
        raise ValueError(f"element {element.name!r}: vertex_indices is not a list")
    if np.dtype(kind[1]).kind == "f" or np.dtype(kind[0]).kind == "f":
        raise ValueError(f"element {element.name!r}: vertex_indices are {kind[1]}, not integers")
    if fmt == "ascii":
        return _ascii_faces(element, index[0], body, offset)
    return _binary_faces(element, index[0], fmt, body, offset)


def _ascii_lines(body: bytes, offset: int, count: int, what: str):
    lines = body[offset:].split(b"\n", count)
    if len(lines) < count or (len(lines) == count and count and not lines[-1].strip()):
        raise ValueError(f"{what}: the file ends after {max(len(lines) - 1, 0)} of {count}")
    rest = lines[count] if len(lines) > count else b""
    return lines[:count], len(body) - len(rest)


def _ascii_faces(element, which, body, offset):
    lines, end = _ascii_lines(body, offset, element.count, f"{element.name} lines")
    faces = []
    for n, line in enumerate(lines):
        tokens, k, found = line.split(), 0, None
        try:
            for i, (_, kind) in enumerate(element.props):
                if isinstance(kind, str):
                    k += 1
                    continue
                m = int(tokens[k])
                if m < 0 or m > len(tokens):
                    raise ValueError
                values = tokens[k + 1 : k + 1 + m]
                if len(values) < m:
                    raise ValueError
                if i == which:
                    found = np.array([int(v) for v in values], np.int64)
                k += 1 + m
        except (ValueError, IndexError):
            raise ValueError(
                f"{element.name} {n}: cannot read {line[:40].decode('latin-1')!r} "
                "as a count and that many integers"
            ) from None
        faces.append(found)
    return faces, end


def _binary_faces(element, which, fmt, body, offset):
    order = "<" if fmt == "binary_little_endian" else ">"

    def scalar(t):
        return np.dtype(t).newbyteorder(order)

    # Fast path: every list as long as in the first face.
    pos, first = offset, []
    for _, kind in element.props:
        if isinstance(kind, str):
            pos += scalar(kind).itemsize
            continue
        ct = scalar(kind[0])
        if pos + ct.itemsize > len(body):
            raise ValueError(f"{element.name}: the file ends inside face 0")
        m = int(np.frombuffer(body, ct, 1, pos)[0])
        first.append(m)
        pos += ct.itemsize + m * scalar(kind[1]).itemsize
    fields: list = []
    j = 0
    for i, (_, kind) in enumerate(element.props):
        if isinstance(kind, str):
            fields.append((f"p{i}", scalar(kind)))
        else:
            fields.append((f"n{i}", scalar(kind[0])))
            fields.append((f"v{i}", scalar(kind[1]), (max(first[j], 0),)) if first[j] > 0 else None)
            j += 1
    dtype = np.dtype([f for f in fields if f is not None])
    need = element.count * dtype.itemsize
    if offset + need <= len(body) and element.count:
        rec = np.frombuffer(body, dtype, element.count, offset)
        lists = [i for i, (_, kind) in enumerate(element.props) if not isinstance(kind, str)]
        if all((rec[f"n{i}"] == first[j]).all() for j, i in enumerate(lists)):
            m = first[lists.index(which)]
            if m <= 0:
                return [np.zeros(0, np.int64)], offset + need
            return np.asarray(rec[f"v{which}"], np.int64).reshape(element.count, m), offset + need
    # Faces of different lengths: walk them (at most the file's size in steps).
    faces, pos = [], offset
    for n in range(element.count):
        for i, (_, kind) in enumerate(element.props):
            if isinstance(kind, str):
                pos += scalar(kind).itemsize
                continue
            ct, it = scalar(kind[0]), scalar(kind[1])
            if pos + ct.itemsize > len(body):
                raise ValueError(f"{element.name}: the file ends inside face {n} of {element.count}")
            m = int(np.frombuffer(body, ct, 1, pos)[0])
            pos += ct.itemsize
            if m < 0 or pos + m * it.itemsize > len(body):
                raise ValueError(f"{element.name}: the file ends inside face {n} of {element.count}")
            if i == which:
                faces.append(np.frombuffer(body, it, m, pos).astype(np.int64))
            pos += m * it.itemsize
    return faces, pos


def _skip(element: _Element, fmt: str, body: bytes, offset: int) -> int:
    """The offset after ``element``'s items (a vertex element: fixed-size records)."""
    if fmt == "ascii":
        return _ascii_lines(body, offset, element.count, f"{element.name} lines")[1]
    if any(not isinstance(t, str) for _, t in element.props):
        faces, end = _binary_faces(
            element,
            next(i for i, (_, t) in enumerate(element.props) if not isinstance(t, str)),
            fmt,
            body,
            offset,
        )
        return end
    end = offset + element.count * _min_bytes(element, fmt)
    if end > len(body):
        raise ValueError(f"{element.name}: the file ends before its {element.count} items")
    return end


def _ply(data: bytes, max_faces: int | None) -> MeshInfo:
    fmt, elements, start = _ply_header(data)
    names = [e.name for e in elements]
    if "vertex" not in names or "face" not in names:
        raise ValueError("needs a 'vertex' and a 'face' element")
    faces_claimed = elements[names.index("face")].count
    if max_faces is not None and faces_claimed > max_faces:  # refused before reading a face
        raise TooLarge(f"the header claims {faces_claimed} faces", max_faces)
    size = len(data) - start
    for e in elements:
        least = e.count * _min_bytes(e, fmt)
        if least > size:
            raise ValueError(
                f"header claims {e.count} {e.name} items (at least {least} bytes), "
                f"but the file has {size} bytes after its header"
            )
    vertices = elements[names.index("vertex")].count
    if vertices == 0:
        raise ValueError("it has no vertices")
    offset, faces = start, None
    for e in elements:
        if e.name == "face":
            faces, offset = _face_lists(e, fmt, data, offset, vertices)
        else:
            offset = _skip(e, fmt, data, offset)
    props = {name for name, _ in elements[names.index("vertex")].props}
    uv = any(
        {u, v} <= props
        for u, v in (("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))
    )
    return MeshInfo(vertices, _check_faces(faces, vertices, "face"), uv)


def _check_faces(faces, vertices: int, what: str) -> int:
    """Validate a 2D index array or a list of index arrays; the triangles they make."""
    if isinstance(faces, np.ndarray):
        if faces.shape[1] < 3:
            raise ValueError(f"{what} 0: {faces.shape[1]} vertices, a face needs at least 3")
        bad = np.nonzero(((faces < 0) | (faces >= vertices)).any(axis=1))[0]
        if len(bad):
            row = faces[bad[0]]
            v = row[(row < 0) | (row >= vertices)][0]
            raise ValueError(f"{what} {bad[0]}: vertex index {v} is outside 0..{vertices - 1}")
        return len(faces) * (faces.shape[1] - 2)
    total = 0
    for n, f in enumerate(faces):
        if len(f) < 3:
            raise ValueError(f"{what} {n}: {len(f)} vertices, a face needs at least 3")
        out = f[(f < 0) | (f >= vertices)]
        if len(out):
            raise ValueError(f"{what} {n}: vertex index {out[0]} is outside 0..{vertices - 1}")
        total += len(f) - 2
    if not total:
        raise ValueError("it has no triangles")
    return total


# --- OBJ ---------------------------------------------------------------------

_INT = re.compile(rb"-?\d{1,10}")


def _obj(data: bytes) -> MeshInfo:
    counts = {b"v": 0, b"vt": 0, b"vn": 0}
    triangles = 0
    for n, line in enumerate(data.split(b"\n"), 1):
        words = line.split()
        if not words:
            continue
        head = words[0]
        if head in counts:
            need = 2 if head == b"vt" else 3
            try:
                values = [float(w) for w in words[1 : need + 1]]
            except ValueError:
                values = []
            if len(values) < need or not all(math.isfinite(x) for x in values):
                raise ValueError(
                    f"line {n}: {head.decode()} needs {need} finite numbers, "
                    f"got {line[:40].decode('latin-1').strip()!r}"
                )
            counts[head] += 1
        elif head == b"f":
            if len(words) < 4:
                raise ValueError(f"line {n}: a face needs at least 3 vertices, got {len(words) - 1}")
            for word in words[1:]:
                for ref, kind in zip(word.split(b"/"), (b"v", b"vt", b"vn")):
                    if not ref and kind != b"v":
                        continue
                    if not _INT.fullmatch(ref):
                        raise ValueError(
                            f"line {n}: face index {ref[:20].decode('latin-1')!r} is not an integer"
                        )
                    i, have = int(ref), counts[kind]
                    if not (1 <= i <= have or -have <= i <= -1):
                        raise ValueError(
                            f"line {n}: face refers to {kind.decode()} {i}, but {have} are defined before it"
                        )
            triangles += len(words) - 3
    if counts[b"v"] == 0:
        raise ValueError("it has no vertices")
    if triangles == 0:
        raise ValueError("it has no triangles")
    return MeshInfo(counts[b"v"], triangles, counts[b"vt"] > 0)
