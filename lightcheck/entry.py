"""The ``lightcheck`` console script and ``python -m lightcheck``: signal handlers first.

The handlers (``interrupts``) go in before anything heavy is imported, so a
Ctrl-C while Mitsuba and Dr.Jit load still prints one line and exits 130.
"""

from __future__ import annotations

import signal
import sys

from .plumbing import interrupts


def run(argv: list[str] | None = None) -> None:
    """Install the handlers, import the CLI, run it, and exit with its status."""
    interrupts.install()
    try:
        from .cli import main

        code = main(argv)
    except KeyboardInterrupt:  # a Ctrl-C before the handler was in place
        interrupts.finish(signal.SIGINT)
    # The command is done, its outputs are in place. Python's finalization (Dr.Jit's
    # shutdown among it) resets our handlers to the default, which would let a late
    # Ctrl-C kill the process with no status of ours; it leaves ignored signals alone.
    with interrupts.deferred():
        for signum in interrupts.EXIT_CODES:
            signal.signal(signum, signal.SIG_IGN)
    sys.exit(code)
