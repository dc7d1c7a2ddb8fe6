"""A spawned worker process's set-up, the same for the report's pool and the lab's background
processes (docs/architecture.md, "plumbing"): :func:`background` is the first thing their
pool initializers call.

* It ends with the process that spawned it. A ``ProcessPoolExecutor``'s idle worker waits on
  its call queue, whose pipe it holds both ends of, so it never sees its parent go: a report
  or a lab killed with SIGKILL, or ended with ``os._exit`` (the interrupt handlers'
  way, ``interrupts``), left its workers waiting for ever. A daemon thread waits on the
  parent's sentinel and ends the worker (``os._exit``) when the parent is gone.
* Ctrl-C is the parent's to answer (the process group gets it; the parent ends its workers),
  so a worker ignores SIGINT and prints no traceback of its own.
* It runs ``nice`` steps lower in priority (0: the parent's).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
import threading


def _end_with(sentinel) -> None:
    multiprocessing.connection.wait([sentinel])
    os._exit(0)


def background(nice: int) -> None:
    """Set up this spawned worker (the module's text): it ends with its parent, ignores
    SIGINT, and runs ``nice`` steps lower."""
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_end_with, args=(parent.sentinel,), daemon=True).start()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if nice:
        os.nice(nice)
