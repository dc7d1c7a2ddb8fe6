"""What ``report --out`` may replace: nothing, an empty folder, or an earlier report.

The report itself is written with :func:`lightcheck.storage.atomic_folder`
(built beside its target, then swapped into place).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..scenes import tempfiles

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
        raise NotAReport(f"--out {target}: cannot create a folder in "
                         f"{exc.filename or target.absolute().parent} ({exc.strerror or exc})") from None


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
        raise NotAReport(f"--out {target}: exists and is not a folder; "
                         "a report is written only to a new, empty or earlier report folder")
    if not os.access(target.absolute().parent, os.W_OK | os.X_OK):
        raise NotAReport(f"--out {target}: cannot replace it, {target.absolute().parent} is not writable")
    try:
        entries = [e for e in os.listdir(target)]
    except OSError as exc:
        raise NotAReport(f"--out {target}: cannot read it ({exc.strerror})") from None
    if not entries:
        return
    marker = target / MARKER
    try:
        with open(marker, "rb") as f:
            head = f.read(1 << 26)  # report.json is a few MB at most
        fmt = json.loads(head.decode("utf-8")).get("format", "")
    except (OSError, ValueError, AttributeError, UnicodeDecodeError):
        fmt = ""
    if not (isinstance(fmt, str) and fmt.startswith(MARKER_FORMAT)):
        raise NotAReport(f"--out {target}: is a folder with other files in it and no lightcheck "
                         f"{MARKER}; refusing to replace it (choose a new or empty folder)")
