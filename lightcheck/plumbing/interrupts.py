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

Once the command is done, ``exit`` ends the process without Python's own
finalization (which resets the handlers to the default, so that a late signal
would kill the process with no status of ours): the handlers stay in place to
the last moment, so a signal that arrives after the outputs are written but
before the process is gone still says ``interrupted`` and exits 130 / 143.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

#: exit status per signal: 128 + the signal number, the shell's convention
EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}

#: Where our temp files are tracked; imported only once the handlers are in place (importing
#: ``lightcheck.scenes`` takes a while, and a Ctrl-C then must reach our handler already).
_TEMPFILES = "lightcheck.scenes.tempfiles"


def _tempfiles():
    return sys.modules.get(_TEMPFILES)


def finish(signum: int) -> None:
    """Clean up and end the process now (no exception: nothing unwinds through native code)."""
    try:
        tempfiles = _tempfiles()
        if tempfiles is not None:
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
    tempfiles = _tempfiles()
    if tempfiles is not None and tempfiles.deferring():
        tempfiles.defer(signum)
        return
    finish(signum)


def install() -> dict:
    """Install the handlers for SIGINT and SIGTERM; returns the previous ones (for ``restore``)."""
    old = {}
    for signum in EXIT_CODES:
        try:
            old[signum] = signal.signal(signum, _handler)
        except ValueError:  # not the main thread: leave signals alone
            pass
    from ..scenes import tempfiles  # after the handlers: a Ctrl-C here is ours

    tempfiles.on_pending(finish)
    return old


#: Test hook: ``LIGHTCHECK_TEST_SIGNAL_AT_EXIT=SIGINT`` (or ``SIGTERM``) makes ``exit`` send
#: this process that signal after the command's work is done, at the last moment Python code
#: runs (tests/test_kill.py); the window a late Ctrl-C falls into.
SIGNAL_AT_EXIT_ENV = "LIGHTCHECK_TEST_SIGNAL_AT_EXIT"


def exit(code) -> None:
    """End the process with the command's status ``code``, the handlers in place to the end.

    Runs the ``atexit`` functions and flushes stdout and stderr, then ``os._exit``: Python's
    finalization (module teardown, Dr.Jit's shutdown) is skipped. It resets SIGINT and SIGTERM
    to the default, so a signal in it killed the process with no line and no status of ours,
    and it frees what the OS frees anyway. A command joins its own threads before it returns.
    """
    import atexit

    if code is None:
        code = 0
    elif not isinstance(code, int):  # sys.exit's convention: a message, status 1
        try:
            print(code, file=sys.stderr)
        except BaseException:
            pass
        code = 1
    try:
        atexit._run_exitfuncs()
    except BaseException:
        pass
    hook = os.environ.get(SIGNAL_AT_EXIT_ENV, "")
    if hook in ("SIGINT", "SIGTERM"):
        signal.raise_signal(getattr(signal, hook))  # our handler runs here and ends the process
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BaseException:  # a closed pipe: nothing more can be said there
            pass
    os._exit(code & 0xFF)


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
    """A block that a signal does not cut in half (see ``lightcheck.scenes.tempfiles.deferred``)."""
    from ..scenes import tempfiles

    with tempfiles.deferred():
        yield
