"""The ``lightcheck`` console script and ``python -m lightcheck``: signal handlers first.

The handlers (``interrupts``) go in before anything heavy is imported, so a
Ctrl-C while Mitsuba and Dr.Jit load still prints one line and exits 130.
"""

from __future__ import annotations

import signal

from . import interrupts


def run(argv: list[str] | None = None) -> None:
    """Install the handlers, import the CLI, run it, and exit with its status."""
    interrupts.install()
    try:
        from .cli import main

        code = main(argv)
    except KeyboardInterrupt:  # a Ctrl-C before the handler was in place
        interrupts.finish(signal.SIGINT)
    # The command is done, its outputs are in place. Python's finalization would reset our
    # handlers to the default (a late Ctrl-C then killed the process with no status of
    # ours); ``interrupts.exit`` keeps them to the end: a late signal says "interrupted".
    interrupts.exit(code)
