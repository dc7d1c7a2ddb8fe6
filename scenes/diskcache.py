"""What every on-disk cache of lightcheck shares: bounded reads, validated atomic JSON, hashes.

Four caches live under the cache root (``$LIGHTCHECK_CACHE``, else
``.cache/lightcheck``): the reference images (``lightcheck.reference.cache``),
the accuracy sweeps (``lightcheck.sweeps``), the ladder's remembered figures
(``lightcheck.report.measure.remembering``) and the report's measurement cache
(``lightcheck.report.cards_cache``). Each reads and writes through this module:

* :func:`read_regular` reads a regular file of at most ``limit`` bytes, opened
  once and checked through its descriptor (a link to ``/dev/zero`` or a FIFO is
  never read), allocating only the file's size.
* :func:`load_json` / :func:`store_json`: one JSON value per file, validated on
  the way in (anything damaged is a miss, never an error) and written atomically
  (``tempfiles``: a temp sibling renamed into place). A cache that cannot be
  written is one :func:`warn_once` line on stderr; the run goes on.
* :func:`file_sha256`: the SHA-256 of a file, read in blocks.
* :func:`code_fingerprint`: the SHA-256 of the source of a set of modules or
  packages: the one way a cache says "measured by this code".

It lives on floor 0 because ``reference`` (floor 1) has a cache too and may not
import the ``lightcheck`` layer.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import stat
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from types import ModuleType
from typing import Any

from . import tempfiles
from .cachedir import cache_root  # noqa: F401  (the one rule: scenes.cachedir)

#: A cache's JSON file is at most this long unless its reader says otherwise; longer is damage.
MAX_JSON_BYTES = 1 << 26

_warned: set[str] = set()


def warn_once(message: str) -> None:
    """``lightcheck: warning: MESSAGE`` on stderr, once per message and process.

    A cache is an optimisation, never fatal: what cannot be cached is said once.
    """
    if message not in _warned:
        _warned.add(message)
        print(f"lightcheck: warning: {message}", file=sys.stderr)


def reason(exc: BaseException) -> str:
    """The short reason of an ``OSError`` (its ``strerror``) or the first line of another error."""
    return getattr(exc, "strerror", None) or (str(exc).splitlines() or [type(exc).__name__])[0][:120]


def file_sha256(path) -> str:
    """SHA-256 (hex) of the file at ``path``, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_regular(path, limit: int) -> bytes | None:
    """The bytes of the regular file ``path`` if it holds at most ``limit``; None otherwise.

    Opened once and checked through its descriptor, so a link to ``/dev/zero``
    or a FIFO is never read. Only the file's size (plus one byte, to see a file
    that grew) is read and allocated, whatever ``limit`` is.
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError:
        return None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_size > limit:
            return None
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(min(info.st_size, limit) + 1)
    except OSError:
        return None
    finally:
        os.close(fd)
    return data if len(data) <= limit else None


def load_json(path, parse: Callable[[Any], Any] = lambda value: value, limit: int = MAX_JSON_BYTES) -> Any:
    """``parse(value)`` of the JSON in the regular file ``path``, or None where anything is wrong.

    Wrong is: no such regular file, longer than ``limit``, not UTF-8 JSON, or ``parse``
    raising ``ValueError``, ``TypeError``, ``KeyError`` or ``IndexError`` (its way of
    saying the value is not what this cache writes), or returning None.
    """
    raw = read_regular(path, limit)
    if raw is None:
        return None
    try:
        return parse(json.loads(raw.decode("utf-8")))
    except (ValueError, TypeError, KeyError, IndexError, RecursionError):
        return None


def replace(tmp: Path, path: Path) -> None:
    """Rename the temp path ``tmp`` over ``path``; a folder in ``path``'s place (damage) goes first."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    tempfiles.publish(tmp, path)


def write_json_file(path: Path, value, allow_nan: bool = True) -> bytes:
    """Write ``value`` as JSON to ``path`` atomically (parents created); returns the bytes written.

    ``allow_nan``: NaN and infinities as Python's ``json`` writes and reads them. Raises
    ``OSError``, or ``ValueError`` for a value JSON cannot hold.
    """
    data = json.dumps(value, indent=1, allow_nan=allow_nan).encode()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = tempfiles.new_file(path.parent, ".json")
    try:
        tmp.write_bytes(data)
        replace(tmp, path)
    except BaseException:
        tempfiles.discard(tmp)
        raise
    return data


def store_json(path, value, what: str) -> bool:
    """Write ``value`` to ``path`` (:func:`write_json_file`); True if stored.

    False, after one warning line naming ``what`` (``"the sweep cache"``) and the folder,
    where it cannot be written: the caller goes on without the cache.
    """
    path = Path(path)
    try:
        write_json_file(path, value)
    except (OSError, ValueError) as exc:
        warn_once(f"cannot write {what} {path.parent} ({reason(exc)}); lightcheck goes on without it")
        return False
    return True


def package_sources(name: str, root: Path) -> list[tuple[str, Path]]:
    """(``name/relative path``, file) of every ``*.py`` below the folder ``root`` (no ``__pycache__``)."""
    return [
        (f"{name}/{p.relative_to(root).as_posix()}", p)
        for p in Path(root).rglob("*.py")
        if "__pycache__" not in p.parts
    ]


def _source_files(module: ModuleType) -> list[tuple[str, Path]]:
    """(name, file) of a module's source: its file, or every ``.py`` below a package's folder."""
    file = Path(module.__file__ or "").resolve()
    if file.name != "__init__.py":
        return [(f"{module.__name__}.py", file)]
    return package_sources(module.__name__, file.parent)


def code_fingerprint(modules: Iterable[ModuleType], extra: Iterable[tuple[str, Path]] = ()) -> str:
    """SHA-256 (hex) over the source of ``modules`` and the ``extra`` (name, file) pairs.

    A plain module counts its file, a package every ``*.py`` below its folder
    (``__pycache__`` left out); each file enters as its name and its bytes, in name order.
    A cache keyed by it is measured again after any change to that code.
    """
    files = [pair for m in modules for pair in _source_files(m)] + list(extra)
    return _fingerprint(tuple(sorted((name, str(path)) for name, path in files)))


@functools.cache
def _fingerprint(files: tuple[tuple[str, str], ...]) -> str:
    digest = hashlib.sha256()
    for name, path in files:
        digest.update(f"{name}\0".encode())
        digest.update(Path(path).read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()
