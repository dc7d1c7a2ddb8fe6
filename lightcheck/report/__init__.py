"""The HTML comparison report (``lightcheck report``) and the failure page for pytest.

- :func:`build` -- the full report for a list of scene files: per scene the
  comparison, the ablation ladder and the accuracy-vs-time sweep
  (:mod:`.measure`); writes ``index.html``, ``report.json`` and the images
  into one folder, atomically (:mod:`.builder`); returns a :class:`Summary`.
  ``build(..., shard=Shard(i, n))`` measures one shard; :func:`merge` writes one
  page from the shards without rendering (:mod:`.shards`).
- :func:`failure_summary` -- ``index.html`` for a list of failed
  :class:`lightcheck.result.Comparison` (the pytest plugin's page), with the
  same scene cards (:mod:`.cards`).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .builder import Summary, build, merge
    from .failures import failure_summary
    from .shards import Shard

__all__ = ["Summary", "build", "merge", "Shard", "failure_summary"]

#: where each name of ``__all__`` lives: imported when first read (PEP 562), so that a module
#: of the package (``cards_cache``, ``atomic``, ``shards``) loads without matplotlib and Jinja,
#: which ``builder`` and ``failures`` bring (``lightcheck cache``, ``render`` and ``check`` start
#: faster; docs/architecture.md, "The report")
_HOME = {
    "Summary": "builder",
    "build": "builder",
    "merge": "builder",
    "failure_summary": "failures",
    "Shard": "shards",
}


def __getattr__(name: str):
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
