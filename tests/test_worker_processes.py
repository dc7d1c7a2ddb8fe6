"""A spawned worker ends with the process that spawned it (lightcheck/plumbing/workers.py).

The report's pool (``report.measure_all._Pool``) and the lab's background processes are
``ProcessPoolExecutor`` workers: an idle one waits on its call queue, whose pipe it holds both
ends of, so before ``workers.background`` a report killed with SIGKILL left its two workers
waiting for ever. Here a parent starts the report's real pool, prints its worker's pid, and is
killed; the worker must go too.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PARENT = """
import os, sys, time
from lightcheck.report.measure_all import _Pool
if __name__ == "__main__":
    pool = _Pool(1, sys.argv[1])
    print(pool.submit(os.getpid).result(), flush=True)
    time.sleep(600)
"""


def _alive(pid: int) -> bool:
    """Running (a zombie, which no init here may reap, has ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_the_reports_pool_worker_ends_when_the_report_is_killed(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(PARENT)
    parent = subprocess.Popen(
        [sys.executable, str(script), "llvm_ad_rgb"], stdout=subprocess.PIPE, text=True, cwd=tmp_path
    )
    try:
        worker = int(parent.stdout.readline())
        assert _alive(worker)
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        deadline = time.monotonic() + 30  # catches a worker that never ends, times nothing
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(worker), "the pool's worker outlived the report that spawned it"
    finally:
        parent.kill()
        if "worker" in locals() and _alive(worker):
            os.kill(worker, signal.SIGKILL)
