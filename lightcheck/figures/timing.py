"""Timing renders: cold (first call, JIT compilation included) and warm (median of repeats).

Dr.Jit compiles a kernel the first time it meets it (and caches it in
``~/.drjit``), so the two are reported apart. Clocks stop after
``dr.sync_thread()``; comparisons are ratios measured in one process.
"""

from __future__ import annotations

import contextlib
import statistics
import time
from dataclasses import asdict, dataclass

import drjit as dr


@dataclass(frozen=True)
class Timing:
    cold_ms: float
    warm_ms: float  # median of the warm runs
    warm_runs: tuple  # every warm run, ms

    def as_dict(self) -> dict:
        return asdict(self)


def timed(fn) -> tuple[object, float]:
    """Run ``fn()``, synchronize Dr.Jit, return (result, milliseconds)."""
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


@contextlib.contextmanager
def kernel_history():
    """``with kernel_history() as kernels:`` the JIT kernels Dr.Jit launched in the block.

    ``kernels`` is a list, filled when the block ends, of Dr.Jit's history
    records of type JIT (not memory copies): ``operation_count``, ``size``,
    ``codegen_time``, ``backend_time``, ``cache_hit``... The history flag is
    restored afterwards.
    """
    kernels: list[dict] = []
    dr.kernel_history()  # reading the history clears it
    previous = dr.flag(dr.JitFlag.KernelHistory)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        yield kernels
        dr.sync_thread()
        kernels.extend(k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT)
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, previous)


def kernel_operations(fn) -> tuple[object, list[dict]]:
    """Run ``fn()`` with Dr.Jit's kernel history on; returns (result, [per-kernel records]).

    Each record has the kernel's ``operation_count`` and its size.
    """
    with kernel_history() as history:
        result = fn()
    return result, [{"operation_count": int(k["operation_count"]), "size": int(k["size"])} for k in history]


def timed_with_compile(fn) -> tuple[object, float, float]:
    """``timed(fn)`` plus the milliseconds Dr.Jit spent compiling kernels during it."""
    with kernel_history() as history:
        result, ms = timed(fn)
    compile_ms = sum(
        float(k.get("codegen_time", 0.0)) + float(k.get("backend_time", 0.0))
        for k in history
        if not k.get("cache_hit", False)
    )
    return result, ms, compile_ms
