"""lightcheck: compares the local lighting model with the Mitsuba reference.

Metrics, timing, ablations, reports, the CLI and the pytest plugin.
"""

__version__ = "0.1.0"
