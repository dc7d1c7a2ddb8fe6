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
