"""Ctrl-C and SIGTERM: remove our temp files, print one line, exit 130 (SIGINT) or 143 (SIGTERM).

The handlers are installed first thing (``run`` is the console script; it
installs them before importing the rest of lightcheck), so a signal during
imports, inside a Dr.Jit kernel or inside a Python callback that Dr.Jit calls
(``drjit.custom``) never unwinds a traceback through C++: the handler does
not raise, it removes the temp paths this process owns (``tempfiles``),
prints ``lightcheck: interrupted`` and ends the process with ``os._exit``.
Outputs are only ever replaced by a rename, so an interrupted run leaves the
previous output as it was.

A few steps must not be cut in half (swapping a report folder into place is
two renames); they run inside ``deferred()``: a signal arriving there is
acted on when the block ends.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

#: exit status per signal: 128 + the signal number, the shell's convention
EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}

_deferring = 0
_pending: int | None = None


def _finish(signum: int) -> None:
    """Clean up and end the process now (no exception: nothing unwinds through native code)."""
    try:
        from . import tempfiles

        tempfiles.remove_live()
    except BaseException:
        pass
    try:
        sys.stdout.flush()
    except BaseException:
        pass
    name = "" if signum == signal.SIGINT else " (SIGTERM)"
    try:
        os.write(2, f"lightcheck: interrupted{name}\n".encode())
    except OSError:
        pass
    os._exit(EXIT_CODES.get(signum, 128 + int(signum)))


def _handler(signum, frame) -> None:
    global _pending
    if _deferring:
        _pending = signum
        return
    _finish(signum)


def install() -> dict:
    """Install the handlers for SIGINT and SIGTERM; returns the previous ones (for ``restore``)."""
    old = {}
    for signum in EXIT_CODES:
        try:
            old[signum] = signal.signal(signum, _handler)
        except ValueError:  # not the main thread: leave signals alone
            pass
    return old


def restore(old: dict) -> None:
    for signum, handler in old.items():
        signal.signal(signum, handler)


@contextlib.contextmanager
def handled():
    """``with handled():`` run a command with the handlers installed (restored afterwards)."""
    old = install()
    try:
        yield
    finally:
        restore(old)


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
            _finish(signum)


def run() -> None:
    """The ``lightcheck`` console script: handlers first, then the imports, then ``main``."""
    install()
    try:
        from .cli import main

        code = main()
    except KeyboardInterrupt:  # a Ctrl-C before the handler was in place
        _finish(signal.SIGINT)
    # The command is done, its outputs are in place. Python's finalization (Dr.Jit's
    # shutdown among it) resets our handlers to the default, which would let a late
    # Ctrl-C kill the process with no status of ours; it leaves ignored signals alone.
    with deferred():
        for signum in EXIT_CODES:
            signal.signal(signum, signal.SIG_IGN)
    sys.exit(code)
