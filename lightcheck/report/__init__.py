"""The HTML comparison report (``lightcheck report``) and the failure page for pytest.

- :func:`build` -- the full report for a list of scene files: per scene the
  comparison, the ablation ladder and the accuracy-vs-time sweep; writes
  ``index.html``, ``report.json`` and the images into one folder, atomically.
- :func:`failure_summary` -- ``index.html`` for a list of failed
  comparisons (the pytest plugin's page), with the same scene cards.

The renderers (Mitsuba, Dr.Jit) are imported only when something renders.
"""

from .builder import build
from .failures import failure_summary

__all__ = ["build", "failure_summary"]
