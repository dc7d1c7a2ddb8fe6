"""Writing a whole folder atomically: build it beside its target, then swap it into place.

An interrupted or failed build leaves the previous folder untouched (the
half-built one is removed). The swap is two renames on the same file system;
between them the target is briefly absent, never half-written.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path


@contextlib.contextmanager
def folder(target) -> Path:
    """``with folder("reports/latest") as tmp:`` write into ``tmp``; on success it becomes the target.

    ``tmp`` is a hidden sibling of ``target`` (``.latest.tmp-XXXX``). On any
    exception (KeyboardInterrupt included) it is deleted and the previous
    ``target``, if any, is left as it was.
    """
    target = Path(target).absolute()
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o755)  # mkdtemp makes it 0700; a report folder is for reading
        replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def replace(new: Path, target: Path) -> None:
    """Move folder ``new`` to ``target``, replacing a previous ``target`` (restored on failure)."""
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        os.rmdir(old)
        os.rename(target, old)
    try:
        os.rename(new, target)
    except BaseException:
        if old is not None:
            os.rename(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
