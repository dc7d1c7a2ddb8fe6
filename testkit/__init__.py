"""Test support, not installed (not in the wheel): deliberate local-model faults (``faults``)
and the GLSL-against-local sample-grid agreement (``glsl_agreement``), used by ``tests/``,
``scripts/`` and ``benchmarks/``. It imports lightcheck; lightcheck never imports it.
Reached from the repository root (pytest's ``pythonpath``; scripts and benchmarks put the
root on ``sys.path``)."""
