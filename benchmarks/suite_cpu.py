"""Where the test suite's time goes, in CPU seconds (less load-sensitive than ``--durations``).

A pytest plugin and its report, for docs/benchmarks.md ("The test suite"). As a plugin it
records, for every test, the CPU time (user + system, of the process's threads and of the
child processes it waited for: the subprocesses and pytest runs a test starts) and the wall
time from its setup to its teardown, one JSON line per test into ``$LIGHTCHECK_SUITE_CPU``
(each xdist worker appends its own lines, with its id)::

    LIGHTCHECK_SUITE_CPU=/tmp/suite.jsonl .venv/bin/python -m pytest -n 2 -q -p benchmarks.suite_cpu

A module- or session-scoped fixture counts in the first test that uses it. Then::

    .venv/bin/python benchmarks/suite_cpu.py /tmp/suite.jsonl [--top 30]

prints the totals, the slowest files and tests by CPU, and each worker's busy time (the
distribution's long tail: the worker that finishes last sets the wall time).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import resource
import sys
import time

import pytest

STARTUP = "(start-up and collection)"


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


_T0 = time.time()  # about when this process started (the plugin loads early)


def _write(row: dict) -> None:
    path = os.environ.get("LIGHTCHECK_SUITE_CPU")
    if path:
        row["worker"] = os.environ.get("PYTEST_XDIST_WORKER", "main")
        row["end"] = round(time.time(), 3)
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row) + "\n")


def pytest_collection_finish(session):
    """The process's start-up: interpreter, imports, conftest (the variant) and collection."""
    if session.config.pluginmanager.hasplugin("dsession"):  # xdist's controller collects nothing
        return
    _write({"test": STARTUP, "cpu": round(_cpu(), 3), "wall": round(time.time() - _T0, 3)})


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Setup, call and teardown of one test, in the process that runs it (not xdist's controller)."""
    cpu0, wall0 = _cpu(), time.perf_counter()
    yield
    _write(
        {"test": item.nodeid, "cpu": round(_cpu() - cpu0, 3), "wall": round(time.perf_counter() - wall0, 3)}
    )


def report(rows: list[dict], top: int) -> str:
    lines = []
    cpu = sum(r["cpu"] for r in rows)
    wall = sum(r["wall"] for r in rows)
    lines.append(f"{len(rows)} tests: {cpu:.0f} CPU s, {wall:.0f} s of test wall time (all workers)")
    files: dict[str, list[float]] = collections.defaultdict(lambda: [0.0, 0.0, 0])
    for r in rows:
        f = files[r["test"].split("::")[0]]
        f[0] += r["cpu"]
        f[1] += r["wall"]
        f[2] += 1
    lines.append(f"\nfiles by CPU (top {top}):  CPU s   share  wall s  tests")
    for name, (c, w, n) in sorted(files.items(), key=lambda kv: -kv[1][0])[:top]:
        lines.append(f"  {c:7.1f} {100 * c / cpu:6.1f}% {w:7.1f} {n:6d}  {name}")
    lines.append(f"\ntests by CPU (top {top}):  CPU s   share  wall s")
    for r in sorted(rows, key=lambda r: -r["cpu"])[:top]:
        lines.append(f"  {r['cpu']:7.1f} {100 * r['cpu'] / cpu:6.1f}% {r['wall']:7.1f}  {r['test']}")
    workers: dict[str, list[float]] = collections.defaultdict(lambda: [0.0, 0.0, float("inf"), 0.0])
    for r in rows:
        w = workers[r["worker"]]
        w[0] += r["cpu"]
        w[1] += r["wall"]
        w[2] = min(w[2], r["end"] - r["wall"])
        w[3] = max(w[3], r["end"])
    first = min(w[2] for w in workers.values())
    lines.append(
        "\nworkers:  CPU s  busy wall s  first test starts  last test ends (s after the first start)"
    )
    for name, (c, w, s, e) in sorted(workers.items()):
        lines.append(f"  {name:6} {c:7.1f} {w:12.1f} {s - first:18.1f} {e - first:15.1f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("path", help="the JSON lines the plugin wrote ($LIGHTCHECK_SUITE_CPU)")
    parser.add_argument("--top", type=int, default=30)
    args = parser.parse_args(argv)
    with open(args.path, encoding="utf-8") as fh:
        rows = [json.loads(line) for line in fh if line.strip()]
    print(report(rows, args.top))
    return 0


if __name__ == "__main__":
    sys.exit(main())
