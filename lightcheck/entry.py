"""The ``lightcheck`` console script and ``python -m lightcheck``: signal handlers first.

The handlers (``interrupts``) go in before anything heavy is imported, so a
Ctrl-C while Mitsuba and Dr.Jit load still prints one line and exits 130.
"""

from __future__ import annotations

import signal
import sys

from .plumbing import interrupts


def _short_of_memory(exc: BaseException) -> None:
    """Under an address-space limit (``ulimit -v``) an import, a plugin or LLVM that cannot be
    mapped is one line and exit 3 (docs/limits.md, "Memory"); without a limit, return."""
    try:
        from .scenes import runtime

        limit = runtime.address_space_limit()
    except BaseException:
        return
    if limit is None:
        return
    what = " ".join(str(exc).split())[:160] or "out of memory"
    print(f"lightcheck: {runtime.short_of_memory(limit, f'{type(exc).__name__}: {what}')}", file=sys.stderr)
    interrupts.exit(3)


def _check_address_space() -> None:
    """Below the address space lightcheck needs (``runtime.needed_address_space``), refuse at
    once in one line, exit 3: under such a limit a library fails where it cannot say so (an
    OpenEXR writer thread deadlocked, Mesa's llvmpipe crashed with SIGSEGV at 1 GB)."""
    try:
        from .scenes import runtime

        limit, needed = runtime.address_space_limit(), runtime.needed_address_space()
    except (MemoryError, ImportError) as exc:
        _short_of_memory(exc)
        raise
    if limit is not None and limit < needed:
        print(f"lightcheck: {runtime.short_of_memory(limit, 'below what lightcheck needs')}", file=sys.stderr)
        interrupts.exit(3)


def run(argv: list[str] | None = None) -> None:
    """Install the handlers, import the CLI, run it, and exit with its status."""
    interrupts.install()
    _check_address_space()
    try:
        from .cli import main

        code = main(argv)
    except KeyboardInterrupt:  # a Ctrl-C before the handler was in place
        interrupts.finish(signal.SIGINT)
    except (MemoryError, ImportError, RuntimeError) as exc:  # a library that cannot load
        _short_of_memory(exc)
        raise
    # The command is done, its outputs are in place. Python's finalization would reset our
    # handlers to the default (a late Ctrl-C then killed the process with no status of
    # ours); ``interrupts.exit`` keeps them to the end: a late signal says "interrupted".
    interrupts.exit(code)
