"""The plugin object: one per pytest run, holding its settings, what its tests found, and its hooks."""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from lightcheck.store.result import Comparison

from . import options as opts
from . import results as res
from .artefacts import copy_golden, refusal, remove_stale_case, with_golden_images
from .diagnosis import with_diagnosis
from .engine import engine
from .fixtures import RUNNER, FakeRequest, SceneRunner
from .items import SceneFile, looks_like_scene
from .options import SUMMARY_DIR
from .stash import PLUGIN
from .xdist import Record, pickle_case, unpickle_case


@dataclass(eq=False)  # compared and hashed by identity, as pluggy keeps its plugins
class LightcheckPlugin:
    """The run's plugin object (registered as ``"lightcheck-plugin"``): its settings, what
    its tests found (failures, golden changes and refusals), and its hooks.

    Made from the options by :meth:`from_config` in ``pytest_configure``; found from a
    ``config`` with :func:`.stash.plugin_of`. On a pytest-xdist worker it reports what
    each test found with the test's report (:mod:`.xdist`); on the controller (or in a
    single process) it gathers those reports and writes the failure page and the summary.
    """

    config: object
    scene_dirs: list[Path]
    results: Path
    goldens: Path | None
    update: bool
    update_failing: bool
    ztest: bool
    ztest_spp: int | None
    max_width: int | None
    defaults: tuple
    renderer: str | None = None  # --lightcheck-renderer: that one only
    diagnose: bool = False  # --lightcheck-diagnose: fit a failing image
    failures: list = field(default_factory=list)  # result.Comparison
    changes: list = field(default_factory=list)  # (case name, line)
    refused: list = field(default_factory=list)  # (case name, line): goldens not stored
    folders: set = field(default_factory=set)
    by_node: dict = field(default_factory=dict)  # nodeid -> what a test found (xdist.Record)
    cases: list = field(default_factory=list)  # every case's record (results.case_record)
    outcomes: dict = field(default_factory=dict)  # nodeid -> pytest's outcome (results.outcome_of)
    summary_written: Path | None = None
    summary_error: str | None = None

    @property
    def is_worker(self) -> bool:
        """A pytest-xdist worker: it reports to the controller, which writes the summaries."""
        return hasattr(self.config, "workerinput")

    def options(self, max_width=None, ztest=None):
        return engine().regression.SceneOptions(
            goldens_dir=self.goldens,
            max_width=max_width or self.max_width,
            ztest=self.ztest if ztest is None else bool(ztest),
            ztest_spp=self.ztest_spp,
            defaults=self.defaults,
        )

    def folder_for(self, label: str) -> Path:
        base = engine().storage.safe_name(label)
        name, i = base, 2
        while name in self.folders:
            name, i = f"{base}-{i}", i + 1
        self.folders.add(name)
        return self.results / name

    def record(self, nodeid: str) -> Record:
        return self.by_node.setdefault(nodeid, Record())

    def changed(self, nodeid: str, name: str, lines) -> None:
        pairs = [(name, line) for line in lines]
        self.changes += pairs
        self.record(nodeid).changes += pairs

    def refuse(self, nodeid: str, name: str, line: str) -> None:
        self.refused.append((name, line))
        self.record(nodeid).refused.append((name, line))

    def may_store(self, c: Comparison) -> bool:
        """--lightcheck-update stores a local render only if it passes its thresholds
        (or --lightcheck-update-failing says to store it anyway)."""
        return self.update_failing or c.thresholds_passed

    def finish(
        self, c: Comparison, label: str, nodeid: str, update_scene: bool = False, ztest: bool = False
    ) -> Comparison:
        """Record ``c``: update goldens (with the flag), write the artefacts of a failure."""
        eng = engine()
        c = c.but(nodeid=nodeid)
        if self.update and update_scene:
            c, lines = eng.regression.update_goldens(c, ztest=ztest, store_failing=self.update_failing)
            self.changed(nodeid, c.name, lines)
            if not c.thresholds_passed:
                c = c.but(
                    notes=c.notes
                    + (
                        "--lightcheck-update rewrites goldens, not thresholds: "
                        "the local model or the scene's [expect] must change",
                    )
                )
            if c.goldens is not None and (c.golden is None or not c.golden.passed):
                self.refuse(nodeid, c.name, refusal(c.goldens.local))
                c = c.but(notes=c.notes + (refusal(c.goldens.local),))
        self.record(nodeid).cases.append(res.case_record(c))  # every case: results.json, JUnit
        folder = self.folder_for(label)
        if c.passed:
            remove_stale_case(folder)
            return c
        if self.diagnose:
            c = with_diagnosis(c)
        c = with_golden_images(c)
        c = c.but(artefacts=tuple(eng.storage.write_artefacts(folder, c)))
        c = copy_golden(c, folder)
        self.failures.append(c)
        if self.is_worker:
            self.record(nodeid).failures.append(str(pickle_case(c, folder)))
        return c

    def finish_all(self, cases, label: str, nodeid: str, **kwargs) -> tuple:
        """:meth:`finish` each renderer's case of one test (the first under ``label``, another
        renderer's under ``label-<renderer>``)."""
        return tuple(
            self.finish(c, label if i == 0 else f"{label}-{c.renderer}", nodeid, **kwargs)
            for i, c in enumerate(cases)
        )

    @property
    def summary_path(self) -> Path:
        return self.results / SUMMARY_DIR / "index.html"

    # -- set-up

    @classmethod
    def from_config(cls, config) -> "LightcheckPlugin":
        """The plugin of this run, from its command line and ini options (:mod:`.options`)."""
        results = config.getoption("lightcheck_results") or config.getini("lightcheck_results")
        goldens = config.getoption("lightcheck_goldens")
        return cls(
            config=config,
            scene_dirs=opts.scene_dirs(config),
            results=opts.resolve(config, results),
            goldens=opts.resolve(config, goldens) if goldens else None,
            update=config.getoption("lightcheck_update"),
            update_failing=config.getoption("lightcheck_update_failing"),
            ztest=config.getoption("lightcheck_ztest"),
            ztest_spp=config.getoption("lightcheck_ztest_spp"),
            max_width=config.getoption("lightcheck_max_width"),
            defaults=opts.defaults(config),
            renderer=opts.renderer_option(config),
            diagnose=config.getoption("lightcheck_diagnose"),
        )

    def register(self) -> None:
        """Keep the plugin in ``config.stash``, register its hooks, and collect the scene
        folders even where the command line and testpaths do not reach."""
        self.config.stash[PLUGIN] = self
        self.config.pluginmanager.register(self, "lightcheck-plugin")
        args = [Path(a.split("::")[0]).resolve() for a in self.config.args]
        for path in self.scene_dirs:
            if not any(path == a or a in path.parents for a in args):
                self.config.args.append(str(path))

    # -- the scene-folder mode

    def pytest_collect_file(self, file_path, parent):
        if file_path.suffix.lower() not in (".toml", ".gltf", ".glb", ".obj") or not self.scene_dirs:
            return None
        resolved = file_path.resolve()
        if any(d == resolved.parent or d in resolved.parents for d in self.scene_dirs) and looks_like_scene(
            resolved
        ):
            return SceneFile.from_parent(parent, path=file_path)
        return None

    # -- the marker

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_call(self, item):
        result = yield
        marker = item.get_closest_marker("lightcheck")
        if marker is not None and isinstance(item, pytest.Function):
            runner = item.stash.get(RUNNER, None)
            if runner is None:
                runner = SceneRunner(FakeRequest(item))
            if not runner.done:
                runner()
        return result

    # -- reporting

    def pytest_sessionstart(self, session):
        """The results folder shows this run's failures only: drop the case folders of the last run."""
        if not self.results.is_dir() or self.is_worker:
            return
        for child in self.results.iterdir():
            if child.is_dir() and child.name != SUMMARY_DIR:
                remove_stale_case(child)

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_makereport(self, item, call):
        """Attach what the test found to its report: every case's figures as JUnit XML
        properties (``item.user_properties``, which the teardown report carries), and on an
        xdist worker the whole record, for the controller (in one process: the case records)."""
        report = yield
        record = self.by_node.pop(item.nodeid, None)
        if record is not None:
            for case in record.cases:
                item.user_properties.extend(res.properties(case))
            report.lightcheck = record.as_dict() if self.is_worker else {"cases": record.cases}
        return report

    def pytest_runtest_logreport(self, report):
        """On the controller (or in one process): each test's outcome as pytest counts it, and
        the records attached to its reports (from a worker: the golden changes and failures too)."""
        if self.is_worker:
            return
        if report.when == "call" or (report.when == "setup" and not report.passed):
            self.outcomes[report.nodeid] = res.outcome_of(report)
        data = getattr(report, "lightcheck", None)
        if not isinstance(data, dict):
            return
        self.cases += [dict(c) for c in data.get("cases", [])]
        self.changes += [tuple(p) for p in data.get("changes", [])]
        self.refused += [tuple(p) for p in data.get("refused", [])]
        for path in data.get("failures", []):
            case = unpickle_case(path)
            if case is not None:
                self.failures.append(case)

    def outcome(self, nodeid: str | None) -> str:
        return self.outcomes.get(nodeid or "", "passed")

    def failing(self) -> list:
        """The failing comparisons of tests pytest counts as failed (not those of xfailed tests)."""
        return [c for c in self.failures if self.outcome(c.nodeid) != "xfailed"]

    def write_results(self) -> None:
        """``results.json``: every case of the run with its figures, thresholds and outcome."""
        path = self.results / res.RESULTS_FILE
        if not self.cases:
            path.unlink(missing_ok=True)  # last run's; no lightcheck case ran now
            return
        for case in self.cases:
            case["outcome"] = self.outcome(case.get("nodeid"))
        engine().storage.write_text(path, res.results_text(self.cases))

    def pytest_sessionfinish(self, session, exitstatus):
        """The failure page, written once: by the controller under xdist, never by a worker."""
        if self.is_worker:
            return
        try:
            self.write_results()
        except Exception as exc:  # a convenience too
            self.summary_error = f"results file: {type(exc).__name__}: {exc}"
        summary_dir = self.results / SUMMARY_DIR
        if not self.failures:
            if (summary_dir / "index.html").is_file():
                shutil.rmtree(summary_dir, ignore_errors=True)  # last run's page; nothing fails now
            return
        try:
            from lightcheck import report  # matplotlib and Jinja: only when something failed

            self.summary_written = report.failure_summary(
                self.failures,
                summary_dir,
                title="lightcheck: failed cases",
                outcomes={c.nodeid: self.outcome(c.nodeid) for c in self.failures if c.nodeid},
            )
        except Exception as exc:  # the summary is a convenience: never hide the test results
            self.summary_error = f"{type(exc).__name__}: {exc}"

    def pytest_terminal_summary(self, terminalreporter, exitstatus, config):
        if self.is_worker or not (self.failures or self.changes or self.refused or self.cases):
            return
        tr = terminalreporter
        tr.write_sep("-", "lightcheck")
        if self.cases:
            tr.write_line(
                f"{len(self.cases)} case(s): {res.counts(self.cases)}; figures of every "
                f"case in {self.results / res.RESULTS_FILE}"
            )
            rows = [r for r in res.worst(self.cases) if r[2]]
            if rows:
                tr.write_line("worst margins (figure minus threshold, on the passing side):")
                for row in rows:
                    tr.write_line(res.worst_line(*row))
        if self.changes:
            tr.write_line(f"--lightcheck-update changed {len(self.changes)} golden file(s):")
            for name, line in sorted(self.changes, key=lambda p: p[0]):
                tr.write_line(f"  {name}: {line}")
        if self.refused:
            tr.write_line(f"--lightcheck-update refused {len(self.refused)} golden file(s):")
            for name, line in sorted(self.refused, key=lambda p: p[0]):
                tr.write_line(f"  {name}: {line}")
        if self.failures:
            xfailed = len(self.failures) - len(self.failing())
            tail = f" and {xfailed} of xfailed tests" if xfailed else ""
            tr.write_line(f"{len(self.failing())} failing case(s){tail}; images in {self.results}/:")
            for case in sorted(self.failures, key=lambda c: c.nodeid or c.name):
                first = case.failure_lines()[0] if case.failure_lines() else "failed"
                where = f"{case.directory.name}/" if case.directory else case.name
                mark = " (xfailed)" if self.outcome(case.nodeid) == "xfailed" else ""
                tr.write_line(f"  {where}  {first}{mark}")
            if self.summary_written:
                tr.write_line(f"summary of the failures: {self.summary_written}")
            elif self.summary_error:
                tr.write_line(f"could not write the HTML summary: {self.summary_error}")

    def pytest_report_header(self, config):
        if not self.scene_dirs:
            return None
        extra = []
        if self.update:
            extra.append("update goldens")
        if self.ztest:
            extra.append("z-test")
        tail = f" ({', '.join(extra)})" if extra else ""
        return f"lightcheck: scenes from {', '.join(map(str, self.scene_dirs))}{tail}"
