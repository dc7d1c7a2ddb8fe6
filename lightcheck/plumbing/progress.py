"""Progress on stderr: a tqdm bar on a terminal, plain lines in a log (docs/ci.md).

Without a terminal (a CI log, a pipe, a file) a bar's carriage returns make one unreadable
line; there :func:`bar` gives :class:`LogLines` instead, which writes whole lines and no
control characters: one per finished item where the caller says so (``per_update``: the
report's scenes), else at most one a minute (``$LIGHTCHECK_PROGRESS_INTERVAL`` seconds;
``0``: one per step), and a last line when a run that printed any finishes. A run shorter
than the interval prints nothing.
"""

from __future__ import annotations

import os
import sys
import time

#: Seconds between two lines in a log (``$LIGHTCHECK_PROGRESS_INTERVAL`` overrides it).
INTERVAL_ENV = "LIGHTCHECK_PROGRESS_INTERVAL"
DEFAULT_INTERVAL_S = 60.0


def interval_s() -> float:
    """``$LIGHTCHECK_PROGRESS_INTERVAL`` as seconds (a value that is not a number >= 0: the
    default, 60)."""
    try:
        value = float(os.environ.get(INTERVAL_ENV, DEFAULT_INTERVAL_S))
    except ValueError:
        return DEFAULT_INTERVAL_S
    return value if value >= 0 else DEFAULT_INTERVAL_S


def is_terminal(stream) -> bool:
    return hasattr(stream, "isatty") and stream.isatty()


class LogLines:
    """tqdm's few methods that lightcheck uses (``update``, ``set_postfix_str``, ``refresh``,
    ``close``, ``total``, a context manager), written as whole lines: ``desc: 3/21 scenes (name), 42 s``."""

    def __init__(self, desc: str, total: int | None, unit: str, stream, per_update: bool):
        self.desc, self.total, self.unit, self.stream = desc.strip(), total, unit, stream
        self.per_update, self.interval = per_update, interval_s()
        self.n, self.postfix = 0, ""
        self.start = self.last = time.monotonic()
        self.printed = False

    def _line(self, done: bool = False) -> None:
        count = f"{self.n}/{self.total}" if self.total else f"{self.n}"
        unit = self.unit if self.n == 1 and not self.total else f"{self.unit}s"
        what = f" ({self.postfix})" if self.postfix and not done else ""
        tail = ", done" if done else ""
        self.stream.write(f"{self.desc}: {count} {unit}{what}, {time.monotonic() - self.start:.0f} s{tail}\n")
        self.stream.flush()
        self.printed, self.last = True, time.monotonic()

    def update(self, n: int = 1) -> None:
        self.n += n
        if self.per_update or time.monotonic() - self.last >= self.interval:
            self._line()

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        self.postfix = str(text)

    def refresh(self) -> None:
        """tqdm redraws its bar; a log writes nothing until the next line is due."""

    def close(self) -> None:
        if self.printed and not self.per_update:
            self._line(done=True)
        self.printed = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def bar(
    *,
    desc: str,
    total: int | None = None,
    unit: str = "step",
    enabled: bool = True,
    per_update: bool = False,
    leave: bool = False,
    stream=None,
):
    """Progress of ``total`` steps on ``stream`` (stderr): a tqdm bar on a terminal, else
    :class:`LogLines` (``per_update``: a line per step, else at most one a minute);
    nothing at all unless ``enabled``."""
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    if not enabled:
        return tqdm(total=total, desc=desc, unit=unit, disable=True)
    if is_terminal(stream):
        return tqdm(total=total, desc=desc, unit=unit, file=stream, dynamic_ncols=True, leave=leave)
    return LogLines(desc, total, unit, stream, per_update)
