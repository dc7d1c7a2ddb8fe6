"""What ``report --out`` may replace: nothing, an empty folder, or an earlier report.

The report is built in a temp folder beside its target (:func:`report_folder`).
It records a manifest, :data:`MANIFEST`: every file it wrote and its SHA-256.
A new or empty target is replaced by one rename. Into a folder that holds
anything else, the new report's files are moved one by one and the earlier
report's files (those of its manifest, still as it wrote them) are removed;
every other file is left in place, byte for byte (a file saved there while
the report ran, ``MY_NOTES.txt`` added to an earlier report, another
command's outputs). A name the new report must write that is taken by a file
not in the earlier manifest (or changed since) is refused in one line naming
it, and nothing is changed. docs/limits.md, "Outputs".
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
from pathlib import Path

from ..scenes import tempfiles
from ..store import storage

#: The file that marks a folder as a lightcheck report, and the prefix of its ``format`` key.
MARKER, MARKER_FORMAT = "report.json", "lightcheck-report/"


class NotAReport(ValueError):
    """``--out`` names something a report must not replace (a file, a folder of other things)."""


def _check_writable(target: Path) -> None:
    """The report is built in a temp folder beside ``target``: can one be made there?"""
    try:
        tempfiles.probe_writable(target)
    except NotADirectoryError as exc:
        raise NotAReport(f"--out {target}: {exc.filename} is not a folder") from None
    except OSError as exc:
        raise NotAReport(
            f"--out {target}: cannot create a folder in "
            f"{exc.filename or target.absolute().parent} ({exc.strerror or exc})"
        ) from None


def check_replaceable(target) -> None:
    """Refuse (``NotAReport``, one line) to replace anything but nothing, an empty folder or a report.

    A report folder is recognised by its ``report.json`` whose ``format`` key
    starts with ``lightcheck-report/``. Anything else (a regular file, a folder
    holding other files, the project itself) is left alone: the user asked for
    a report there, not for their files to be deleted.
    """
    target = Path(target)
    _check_writable(target)
    if not target.exists() and not target.is_symlink():
        parent = target.absolute().parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise NotAReport(f"--out {target}: {parent} is not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise NotAReport(f"--out {target}: cannot create it, {parent} is not writable")
        return
    if not target.is_dir() or target.is_symlink():
        raise NotAReport(
            f"--out {target}: exists and is not a folder; "
            "a report is written only to a new, empty or earlier report folder"
        )
    if not os.access(target.absolute().parent, os.W_OK | os.X_OK):
        raise NotAReport(f"--out {target}: cannot replace it, {target.absolute().parent} is not writable")
    try:
        entries = [e for e in os.listdir(target)]
    except OSError as exc:
        raise NotAReport(f"--out {target}: cannot read it ({exc.strerror})") from None
    if not entries:
        return
    try:
        head = _read_regular(target / MARKER, 1 << 26)  # report.json is a few MB at most
        fmt = json.loads(head.decode("utf-8")).get("format", "")
    except (OSError, ValueError, AttributeError, UnicodeDecodeError):
        fmt = ""
    if not (isinstance(fmt, str) and fmt.startswith(MARKER_FORMAT)):
        raise NotAReport(
            f"--out {target}: is a folder with other files in it and no lightcheck "
            f"{MARKER}; refusing to replace it (choose a new or empty folder)"
        )


#: The manifest of a report folder: ``{"format": ..., "files": {relative path: sha256}}``.
MANIFEST, MANIFEST_FORMAT = ".lightcheck-manifest.json", "lightcheck-manifest/1"


def _read_regular(path: Path, limit: int) -> bytes:
    """Up to ``limit`` bytes of ``path`` if it is a regular file (a FIFO does not block: O_NONBLOCK)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
    with open(fd, "rb") as fh:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise OSError(f"{path} is not a regular file")
        return fh.read(min(limit, st.st_size + 1))  # by size: read(huge) reserves it all


def _sha(path: Path) -> str | None:
    """SHA-256 of a regular file (no link followed), or None."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
        with open(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                return None
            return hashlib.file_digest(fh, "sha256").hexdigest()
    except OSError:
        return None


def _files(folder: Path) -> dict[str, str]:
    """Every regular file under ``folder`` (relative POSIX path) and its SHA-256."""
    out = {}
    for root, _, names in os.walk(folder):
        for name in names:
            path = Path(root) / name
            out[path.relative_to(folder).as_posix()] = _sha(path)
    return out


def _manifest(target: Path) -> dict[str, str] | None:
    """The earlier report's manifest in ``target`` (None: there is none, or it is damaged)."""
    try:
        data = json.loads(_read_regular(target / MANIFEST, 1 << 26).decode("utf-8"))
        files = data["files"] if data.get("format") == MANIFEST_FORMAT else None
    except (OSError, ValueError, AttributeError, KeyError, TypeError, UnicodeDecodeError):
        return None
    if not isinstance(files, dict):
        return None
    return {k: v for k, v in files.items() if isinstance(k, str) and isinstance(v, str) and _safe(k)}


def _safe(rel: str) -> bool:
    """A relative path inside the folder: no '..', no absolute path, no temp name."""
    parts = rel.split("/")
    return (
        bool(rel)
        and not rel.startswith("/")
        and all(
            p not in ("", ".", "..") and not p.startswith(tempfiles.PREFIX) and "\0" not in p for p in parts
        )
    )


def _clear_path(target: Path, rel: str) -> bool:
    """Is every folder on the way to ``target/rel`` a real folder (no link, no file)?"""
    here = target
    for part in rel.split("/")[:-1]:
        here = here / part
        try:
            mode = os.lstat(here).st_mode
        except FileNotFoundError:
            return True
        if not stat.S_ISDIR(mode):
            return False
    return True


def _merge(new: Path, target: Path) -> None:
    """Move the report in ``new`` into the non-empty folder ``target``, keeping foreign files."""
    files = _files(new)
    old = _manifest(target)
    legacy = old is None  # an earlier report without a manifest: its files are the ones we rewrite

    def ours(rel: str) -> bool:
        path = target / rel
        if not os.path.lexists(path):
            return True
        if not _clear_path(target, rel):
            return False
        if legacy or rel == MANIFEST:
            return os.path.isfile(path) and not os.path.islink(path)
        return rel in old and _sha(path) == old[rel]

    for rel in sorted(files):
        if not _clear_path(target, rel) or not ours(rel):
            raise NotAReport(
                f"--out {target}: {rel} is not a file of an earlier report (or was "
                "changed since); refusing to replace it (move it, or choose another folder)"
            )
    for rel in sorted(set(old or ()) - set(files), reverse=True):
        path = target / rel
        if _clear_path(target, rel) and _sha(path) == old[rel]:
            with contextlib.suppress(OSError):
                path.unlink()
            parent = path.parent
            while parent != target:  # folders the report made, now empty
                try:
                    parent.rmdir()
                except OSError:
                    break
                parent = parent.parent
    for rel in sorted(files, key=lambda r: r == MANIFEST):  # the manifest last
        dest = target / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(new / rel, dest)
    tempfiles.discard(new)


@contextlib.contextmanager
def report_folder(target):
    """``with report_folder("reports/latest") as tmp:`` fill ``tmp``; on success it is published.

    A new or empty ``target`` becomes ``tmp`` by one rename; otherwise the
    files are merged in (:func:`_merge`): an earlier report's files are
    replaced, nobody else's. On any exception (or Ctrl-C) ``tmp`` is removed
    and ``target`` is left as it was.
    """
    target = Path(target).absolute()
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = tempfiles.new_folder(target.parent)
    try:
        with storage.naming_target(tmp, target):  # a full disk names the report's file
            yield tmp
        files = _files(tmp)
        files.pop(MANIFEST, None)
        manifest = {"format": MANIFEST_FORMAT, "files": dict(sorted(files.items()))}
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
        os.chmod(tmp / MANIFEST, 0o666 & ~tempfiles.umask())
        os.chmod(tmp, 0o777 & ~tempfiles.umask())
        with tempfiles.deferred():  # a signal waits until the swap is done
            try:
                os.rename(tmp, target)  # new, or an empty folder: one rename
            except OSError:
                if not target.is_dir() or target.is_symlink():
                    raise NotAReport(f"--out {target}: exists and is not a folder") from None
                _merge(tmp, target)
            tempfiles.untrack(tmp)
    except BaseException:
        tempfiles.discard(tmp)
        raise
