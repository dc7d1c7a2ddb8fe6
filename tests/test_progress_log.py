"""Progress in a CI log: without a terminal, long commands write whole lines (a line per
scene for ``report``, at most one a minute otherwise; ``$LIGHTCHECK_PROGRESS_INTERVAL``), never
a bar's carriage returns; a short run writes nothing."""

from __future__ import annotations

import io

from lightcheck.cli import main
from lightcheck.plumbing.progress import INTERVAL_ENV, bar
from test_compare_cli import project  # noqa: F401  (the fixture)


def test_report_writes_a_line_per_scene_and_no_carriage_returns(project, capsys, tmp_path):
    code = main(["report", "a.toml", "b.toml", "--out", str(tmp_path / "rep")])
    assert code == 0
    err = capsys.readouterr().err
    assert "\r" not in err and "\x1b" not in err
    lines = [line for line in err.splitlines() if line.startswith("report:")]
    assert [line.split(",")[0] for line in lines] == [
        "report: 1/2 scenes (a.toml)",
        "report: 2/2 scenes (b.toml)",
    ]


def test_compare_is_silent_when_quick_and_writes_lines_when_asked(project, capsys, monkeypatch):
    assert main(["compare", "a.toml"]) in (0, 1)
    assert capsys.readouterr().err == ""  # shorter than a minute: nothing
    monkeypatch.setenv(INTERVAL_ENV, "0")
    assert main(["compare", "a.toml"]) in (0, 1)
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.splitlines()
    assert lines[0].startswith("compare a.toml: 1/3 steps (") and lines[-1].endswith(", done")


def test_a_log_gets_a_line_a_minute_and_a_terminal_a_bar(monkeypatch):
    log = io.StringIO()
    with bar(desc="ablate", total=5, stream=log) as b:
        for _ in range(5):
            b.update(1)
    assert log.getvalue() == ""  # within the minute
    monkeypatch.setenv(INTERVAL_ENV, "not a number")  # the default, 60 s
    with bar(desc="ablate", total=2, stream=log) as b:
        b.update(2)
    assert log.getvalue() == ""

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty = Terminal()
    with bar(desc="ablate", total=2, stream=tty) as b:
        b.update(2)
    assert "\r" in tty.getvalue()  # tqdm's bar
