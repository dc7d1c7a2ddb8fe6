"""The suite's own bookkeeping (issue 26): the xdist groups and slow marks tests/conftest.py
gives, and benchmarks/suite_cpu.py, which records where the suite's CPU time goes."""

from __future__ import annotations

import json

import pytest

from benchmarks import suite_cpu
from conftest import BUILD_ONCE_GROUP

pytest_plugins = ("pytester",)


@pytest.fixture(scope="module")
def shared():
    return object()


@pytest.fixture
def browser():  # named like the Chromium fixtures: the name is the rule
    return None


def _group(request) -> str | None:
    mark = request.node.get_closest_marker("xdist_group")
    return mark.args[0] if mark else None


def test_a_test_on_a_module_fixture_is_in_its_module_s_group(shared, request):
    assert _group(request) == "tests/test_suite_cpu.py"
    assert request.node.get_closest_marker("slow") is None


def test_a_test_without_one_is_handed_out_alone(request):
    assert _group(request) is None


def test_a_test_on_a_browser_is_slow(browser, request):
    assert request.node.get_closest_marker("slow") is not None


def test_the_modules_of_build_once_are_one_group():
    import test_browser
    import test_report
    import test_viewer_page
    from conftest import _group_of

    class Item:  # what _group_of reads of an item
        def __init__(self, module):
            self.module, self.nodeid, self._fixtureinfo = module, module.__name__ + ".py::t", None

        def get_closest_marker(self, name):
            return None

    assert {_group_of(Item(m)) for m in (test_report, test_browser, test_viewer_page)} == {BUILD_ONCE_GROUP}


def test_the_plugin_records_every_test_and_the_report_sums_them(pytester, monkeypatch, tmp_path):
    log = tmp_path / "cpu.jsonl"
    monkeypatch.setenv("LIGHTCHECK_SUITE_CPU", str(log))
    pytester.makepyfile(
        test_a="""
        import time

        def test_busy():
            end = time.process_time() + 0.2
            while time.process_time() < end:
                pass

        def test_idle():
            time.sleep(0.2)
        """
    )
    pytester.runpytest_inprocess(
        "-p",
        "benchmarks.suite_cpu",
        "-p",
        "no:cacheprovider",
        "-W",
        "ignore::pytest.PytestAssertRewriteWarning",
    ).assert_outcomes(passed=2)
    rows = {r["test"]: r for r in map(json.loads, log.read_text().splitlines())}
    assert set(rows) == {suite_cpu.STARTUP, "test_a.py::test_busy", "test_a.py::test_idle"}
    busy, idle = rows["test_a.py::test_busy"], rows["test_a.py::test_idle"]
    assert busy["cpu"] >= 0.19 and idle["cpu"] < 0.15 and idle["wall"] >= 0.19
    text = suite_cpu.report(list(rows.values()), top=5)
    ranked = text.split("tests by CPU")[1]
    assert "3 tests:" in text and ranked.index("test_a.py::test_busy") < ranked.index("test_a.py::test_idle")
