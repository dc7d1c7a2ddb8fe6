"""Temp files and folders of our own naming: created beside their target, renamed into place.

Every temp path is ``.lightcheck-tmp-HOST+PID+XXXXXXXX[suffix]`` in the
target's folder, so a run can tell its own leftovers from anything else:

* ``publish(tmp, path)`` gives ``tmp`` the mode the umask allows
  (``0o666 & ~umask`` for files, ``0o777 & ~umask`` for folders; ``mkstemp``
  and ``mkdtemp`` make them 0600/0700) and renames it over ``path``.
* A temp path is removed when its block fails, and by ``interrupts`` on
  Ctrl-C or SIGTERM (``remove_live``).
* A process killed with SIGKILL cannot clean up; the next run that writes to
  the same folder removes temp paths of this host whose process is gone
  (and any older than a day, from other hosts): ``clean_stale``.
* ``deferred()`` marks a step that a signal must not cut in half (creating and
  tracking a temp path, a rename): ``lightcheck.interrupts`` acts on a signal
  that arrives inside it when the block ends.

It lives in the bottom floor (``lightcheck.scenes``) because the reference's
cache writes files too, and ``reference`` may not import the ``lightcheck`` layer.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import socket
import tempfile
import time
from pathlib import Path

PREFIX = ".lightcheck-tmp-"
_HOST = re.sub(r"[^A-Za-z0-9.-]", "", socket.gethostname())[:40] or "host"
_NAME = re.compile(r"^\.lightcheck-tmp-(?P<host>[A-Za-z0-9.-]*)\+(?P<pid>\d+)\+")
#: A temp path of another host counts as stale after this many seconds.
STALE_AFTER_S = 24 * 3600
#: No process id is above this (Linux's PID_MAX_LIMIT, 2^22): a name with a larger one,
#: or with 0, is not one of ours and goes by its age, like another host's.
MAX_PID = 2**22

_live: set[Path] = set()  # temp paths of this process not yet published or removed

_deferring = 0  # depth of deferred() blocks
_pending: int | None = None  # a signal that arrived inside one
_on_pending = None  # what to do with it when the block ends (set by lightcheck.interrupts)


def deferring() -> bool:
    """Is a ``deferred()`` block running? (A signal handler then calls :func:`defer`.)"""
    return _deferring > 0


def defer(signum: int) -> None:
    """Remember ``signum`` until the running ``deferred()`` block ends."""
    global _pending
    _pending = signum


def on_pending(callback) -> None:
    """Call ``callback(signum)`` when a deferred signal's block ends (``lightcheck.interrupts``)."""
    global _on_pending
    _on_pending = callback


@contextlib.contextmanager
def deferred():
    """A block that a signal does not cut in half: it is handled when the block ends."""
    global _deferring, _pending
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1
        if not _deferring and _pending is not None:
            signum, _pending = _pending, None
            if _on_pending is not None:
                _on_pending(signum)


def _prefix() -> str:
    return f"{PREFIX}{_HOST}+{os.getpid()}+"


def umask() -> int:
    """The process's umask (read without changing it for long)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # it exists (another user's)
    return True


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


def is_stale(name: str, mtime: float, now: float | None = None) -> bool:
    """A temp name of ours whose writer is gone (this host) or that is older than a day."""
    match = _NAME.match(name)
    if not match:
        return name.startswith(PREFIX) and (now or time.time()) - mtime > STALE_AFTER_S
    digits = match["pid"]
    if match["host"] == _HOST and len(digits) <= 7 and 0 < int(digits) <= MAX_PID:
        return not _alive(int(digits))
    return (now or time.time()) - mtime > STALE_AFTER_S


def clean_stale(directory) -> list[Path]:
    """Remove the stale temp paths of ``directory`` (see :func:`is_stale`); returns them."""
    removed: list[Path] = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(PREFIX):
            continue
        try:
            mtime = entry.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        if is_stale(entry.name, mtime):
            _remove(Path(entry.path))
            removed.append(Path(entry.path))
    return removed


def new_file(directory, suffix: str = "") -> Path:
    """An empty temp file in ``directory`` (stale ones there cleared first), tracked until published."""
    clean_stale(directory)
    with deferred():  # a signal between creating and tracking it would leave it behind
        fd, tmp = tempfile.mkstemp(prefix=_prefix(), suffix=suffix, dir=directory)
        os.close(fd)
        _live.add(Path(tmp))
    return Path(tmp)


def new_folder(directory) -> Path:
    """An empty temp folder in ``directory`` (stale ones there cleared first), tracked until published."""
    clean_stale(directory)
    with deferred():
        tmp = Path(tempfile.mkdtemp(prefix=_prefix(), dir=directory))
        _live.add(tmp)
    return tmp


def publish(tmp: Path, path) -> None:
    """Give ``tmp`` the mode the umask allows and rename it over ``path``."""
    tmp = Path(tmp)
    os.chmod(tmp, (0o777 if tmp.is_dir() else 0o666) & ~umask())
    with deferred():
        os.replace(tmp, path)
        _live.discard(tmp)


def discard(tmp: Path) -> None:
    """Remove temp path ``tmp`` (a failed write)."""
    _remove(Path(tmp))
    _live.discard(Path(tmp))


def untrack(path: Path) -> None:
    _live.discard(Path(path))


def remove_live() -> None:
    """Remove every temp path of this process (on Ctrl-C or SIGTERM, before exiting)."""
    for path in list(_live):
        _remove(path)
    _live.clear()


def probe_writable(path) -> Path:
    """The folder in which ``path`` would be created (its nearest existing ancestor folder),
    after checking that a temp file can really be made there; ``OSError`` if not.

    ``os.access`` is not enough: root passes it on read-only mounts and ``/proc``. Nothing is
    left behind, and no folder is created.
    """
    ancestor = Path(path).absolute().parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise NotADirectoryError(20, "not a folder", str(ancestor))
    try:
        discard(new_file(ancestor))
    except OSError as exc:  # name the folder, not the temp file that could not be made
        raise OSError(exc.errno, exc.strerror, str(ancestor)) from None
    return ancestor


@contextlib.contextmanager
def writing(path, suffix: str | None = None):
    """``with writing("out.exr") as tmp:`` write ``tmp``; on success it replaces ``out.exr``."""
    path = Path(path)
    tmp = new_file(path.parent, path.suffix if suffix is None else suffix)
    try:
        yield tmp
        publish(tmp, path)
    except BaseException:
        discard(tmp)
        raise
