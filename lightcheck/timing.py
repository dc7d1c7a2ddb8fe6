"""Timing renders: cold (first call, JIT compilation included) and warm (median of repeats).

Dr.Jit compiles a kernel the first time it meets it (and caches it in
``~/.drjit``), so the two are reported apart. Clocks stop after
``dr.sync_thread()``; comparisons are ratios measured in one process.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Timing:
    cold_ms: float
    warm_ms: float         # median of the warm runs
    warm_runs: tuple       # every warm run, ms

    def as_dict(self) -> dict:
        return asdict(self)


def timed(fn) -> tuple[object, float]:
    """Run ``fn()``, synchronize Dr.Jit, return (result, milliseconds)."""
    import drjit as dr

    start = time.perf_counter()
    result = fn()
    dr.sync_thread()
    return result, (time.perf_counter() - start) * 1e3


def cold_and_warm(fn, repeats: int = 5) -> tuple[object, Timing]:
    """The first call's time and the median of ``repeats`` more; returns the last result."""
    result, cold = timed(fn)
    warm = []
    for _ in range(repeats):
        result, ms = timed(fn)
        warm.append(ms)
    return result, Timing(cold, statistics.median(warm) if warm else cold, tuple(warm))


def kernel_operations(fn) -> tuple[object, list[dict]]:
    """Run ``fn()`` with Dr.Jit's kernel history on; returns (result, [per-kernel records]).

    Each record has the kernel's ``operation_count`` and its size; only
    JIT kernels (not memory copies) are listed.
    """
    import drjit as dr

    dr.kernel_history()  # reading the history clears it
    previous = dr.flag(dr.JitFlag.KernelHistory)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        result = fn()
        dr.sync_thread()
        history = dr.kernel_history()
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, previous)
    kernels = [{"operation_count": int(k["operation_count"]), "size": int(k["size"])}
               for k in history if k["type"] == dr.KernelType.JIT]
    return result, kernels
