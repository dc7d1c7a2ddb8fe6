"""The HTML comparison report (``lightcheck report``) and the failure page for pytest.

- :func:`build` -- the full report for a list of scene files: per scene the
  comparison, the ablation ladder and the accuracy-vs-time sweep
  (:mod:`.measure`); writes ``index.html``, ``report.json`` and the images
  into one folder, atomically (:mod:`.builder`); returns a :class:`Summary`.
- :func:`failure_summary` -- ``index.html`` for a list of failed
  :class:`lightcheck.result.Comparison` (the pytest plugin's page), with the
  same scene cards (:mod:`.cards`).
"""

from .builder import Summary, build
from .failures import failure_summary

__all__ = ["Summary", "build", "failure_summary"]
