"""Under pytest-xdist: what a worker sends the controller with each test report.

A worker attaches a :class:`Record` to the report (``report.lightcheck``): the golden
files it changed or refused, the paths of its failing comparisons, pickled beside
their artefacts (:data:`PICKLE`), and every case's record (:mod:`.results`); the
controller reads (and removes) them.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from pathlib import Path

from lightcheck.store.result import Comparison, pickled

from .engine import engine


@dataclass
class Record:
    """What one test found, sent from an xdist worker to the controller as ``report.lightcheck``."""

    changes: list = field(default_factory=list)
    refused: list = field(default_factory=list)
    failures: list = field(default_factory=list)  # paths of pickled comparisons
    cases: list = field(default_factory=list)  # every case, as results.case_record

    def as_dict(self) -> dict:
        return {
            "changes": [list(p) for p in self.changes],
            "refused": [list(p) for p in self.refused],
            "failures": list(self.failures),
            "cases": list(self.cases),
        }


#: A failing comparison pickled beside its artefacts by a worker, read (and removed) by the controller.
PICKLE = ".lightcheck-case.pickle"


def pickle_case(c: Comparison, folder: Path) -> Path:
    """Pickle ``c`` (:func:`lightcheck.result.pickled`) to ``folder``; returns the file."""
    return engine().storage.write_bytes(folder / PICKLE, pickled(c))


def unpickle_case(path: str) -> Comparison | None:
    path = Path(path)
    try:
        with path.open("rb") as f:
            c = pickle.load(f)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
        return None
    path.unlink(missing_ok=True)
    return c
