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

from .builder import Summary, build, merge
from .failures import failure_summary
from .shards import Shard

__all__ = ["Summary", "build", "merge", "Shard", "failure_summary"]
