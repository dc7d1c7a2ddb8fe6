"""Importing lightcheck makes flip_evaluator's OpenMP threads wait passively (docs/benchmarks.md,
"make report"), before flip_evaluator's libgomp loads, and keeps a policy the user set."""

from __future__ import annotations

import os
import subprocess
import sys

PROBE = (
    "import os, lightcheck.figures.metrics, flip_evaluator\n"
    "maps = open('/proc/self/maps').read() if os.path.exists('/proc/self/maps') else 'gomp'\n"
    "print(os.environ['OMP_WAIT_POLICY'], 'gomp' in maps)"
)


def _probe(**env) -> list[str]:
    clean = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    done = subprocess.run(
        [sys.executable, "-c", PROBE], env={**clean, **env}, capture_output=True, text=True, check=True
    )
    return done.stdout.split()


def test_passive_unless_the_user_chose():
    assert _probe() == ["PASSIVE", "True"]  # set, and libgomp (which reads it on load) loaded after
    assert _probe(OMP_WAIT_POLICY="ACTIVE") == ["ACTIVE", "True"]
