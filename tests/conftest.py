"""Test set-up: the CPU variant (CI has no GPU) and small helpers shared by the tests."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from lightcheck.runs import session
from lightcheck.scenes import runtime

VARIANT = os.environ.get("LIGHTCHECK_TEST_VARIANT", "llvm_ad_rgb")
session.start(VARIANT)  # the variant, and both renderers' Mitsuba plugins registered

ROOT = Path(__file__).resolve().parent.parent

# The suite never writes to the user's cache (the default, scenes.cachedir): its references,
# sweeps and measured cards go to the repository's own .cache/lightcheck (warm from run to run,
# removed by `make clean`), or to $LIGHTCHECK_TEST_CACHE; a test that needs an empty cache
# points LIGHTCHECK_CACHE at its tmp_path. Set before anything reads it, and inherited by the
# subprocesses the tests start (docs/caches.md).
os.environ["LIGHTCHECK_CACHE"] = os.environ.get("LIGHTCHECK_TEST_CACHE", str(ROOT / ".cache" / "lightcheck"))


@pytest.fixture
def scene_from():
    """Build a validated scene from TOML text: ``scene_from(text)``."""
    from lightcheck import scenes

    def make(text: str, name: str = "test.toml"):
        return scenes.loads(text, name=name)

    return make


#: The address space (``RLIMIT_AS``) every regression case of issue 25 runs in
#: (docs/limits.md, "Memory": what lightcheck needs, measured): 4 GB, or what lightcheck
#: needs on a machine of many cores (``runtime.needed_address_space``) plus 1 GB, if more.
ADDRESS_SPACE = max(4 << 30, runtime.needed_address_space() + (1 << 30))


def _vm_size() -> int:
    """This process's address space now, in bytes (Linux; 0 elsewhere)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


@pytest.fixture
def address_space():
    """Run the test under an address-space limit of :data:`ADDRESS_SPACE`: this process (the
    soft ``RLIMIT_AS``, put back afterwards), so in-process ``main()`` calls, and every child
    it starts (they inherit it). ``pytestmark = pytest.mark.usefixtures("address_space")``
    puts a module's tests under it. A 16 GiB read buffer, say, then fails the test."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = ADDRESS_SPACE if hard == resource.RLIM_INFINITY else min(ADDRESS_SPACE, hard)
    used = _vm_size()
    assert used < limit - (512 << 20), (
        f"this pytest process already holds {used >> 20} MB of address space; "
        f"the limit of {limit >> 20} MB leaves a test too little"
    )
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield limit
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


#: The options of every pytest run a test starts in a subprocess (a user's project, through
#: ``pytester.runpytest_subprocess`` or ``python -m pytest``): no cache folder, and without
#: hypothesis's pytest plugin, which is this suite's and not the user's (lightcheck does not
#: install it) and imports all of hypothesis at the end of every run: 0.8 of the 2.5 CPU
#: seconds of a one-scene run (docs/benchmarks.md, "The test suite"). Nor anyio's plugin: anyio
#: comes with the lab's server (starlette), so a user has it, but it has nothing to do with
#: lightcheck's and importing it is 0.2 of the 0.5 CPU seconds of a bare pytest start;
#: :data:`INNER_PYTEST_USER_PLUGINS` keeps it, for the test that the plugin loads beside
#: whatever else the user's environment installs (tests/test_pytest_plugin.py).
INNER_PYTEST_USER_PLUGINS = ("-p", "no:cacheprovider", "-p", "no:hypothesispytest")
INNER_PYTEST = (*INNER_PYTEST_USER_PLUGINS, "-p", "no:anyio")


# -- the distribution over xdist's workers (docs/benchmarks.md, "The test suite") -----------
#
# `pytest -n 2` runs with `--dist loadgroup` (pyproject's addopts): tests are handed out one by
# one, except those of one xdist_group, which go to one worker together. A module whose tests
# use a module-scoped fixture of its own (a report built once, a browser, an installed wheel)
# is one group, so its fixture is built once and not once per worker; the modules that share
# report_helpers.build_once (one report per process) are one group too. Then the ungrouped
# tests marked slow go first, so that the last test to end is a short one (xdist hands out
# the groups first, the largest first, then the rest in the order collected).

BUILD_ONCE_GROUP = "report_helpers.build_once"


def _group_of(item: pytest.Item) -> str | None:
    if item.get_closest_marker("xdist_group"):
        return None  # a test's own group stands
    module = getattr(item, "module", None)
    if module is None:
        return None
    shared = getattr(module, "build_once", None)
    if getattr(shared, "__module__", None) == "report_helpers":
        return BUILD_ONCE_GROUP
    info = getattr(item, "_fixtureinfo", None)
    for defs in info.name2fixturedefs.values() if info else ():
        for d in defs:
            if d.scope in ("module", "package", "session") and getattr(d, "baseid", "").endswith(".py"):
                return item.nodeid.split("::")[0]  # a fixture of a test module, shared by its tests
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    grouped = set()
    for item in items:
        if "browser" in getattr(item, "fixturenames", ()):  # a Chromium through Playwright
            item.add_marker(pytest.mark.slow)
        group = _group_of(item)
        if group:
            item.add_marker(pytest.mark.xdist_group(group))
            grouped.add(item.nodeid)
    if os.environ.get("PYTEST_XDIST_WORKER"):  # every worker collects, in the same order
        items.sort(key=lambda it: not (it.get_closest_marker("slow") and it.nodeid not in grouped))


def pytest_collection_finish(session: pytest.Session) -> None:
    """What collection left alive (the modules, Mitsuba's and Dr.Jit's bindings, the test
    items: the objects of the whole session) moves to the garbage collector's permanent
    generation, so the full collections during the tests walk only what the tests create.
    A worker spent 4-7% of its CPU in the collector, about half of it walking those
    (docs/benchmarks.md, "The test suite")."""
    import gc

    gc.collect()  # the garbage of collection itself is freed, not frozen
    gc.freeze()
