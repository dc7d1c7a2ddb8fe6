"""The report in a real browser: headless Chromium loads it from disk, every image loads,
no script error or console error, and a screenshot is taken.

Chromium is the Debian package ``chromium`` (``.ci/run`` installs it). Without
it this test fails: a report nobody has opened in a browser is not tested.
The page checks itself (report.js): on ``load`` it writes, into ``#lc-status``,
how many images it has, which did not load, and every error and
``console.error`` it saw, and with ``#lc-selftest`` whether a click flips the
local/reference viewer; ``--dump-dom`` gives us that DOM back.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from html.parser import HTMLParser

import pytest

from report_helpers import build_once

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--disable-dev-shm-usage"]

#: Chromium's own warnings are not the page's; console messages from the page look like
#: ``[...:INFO:CONSOLE:12] "Uncaught ReferenceError: ...", source: file:///... (12)``.
CONSOLE = re.compile(r":CONSOLE(?::|\()\d+\)?\]\s*(.*)")
BAD = re.compile(r"uncaught|error|failed|refused|not allowed|exception", re.IGNORECASE)


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.fail("Chromium is not installed: the browser check needs it "
                    "(as root: apt-get install -y chromium; .ci/run installs it)", pytrace=False)
    return path


def run_chromium(args: list[str], profile) -> subprocess.CompletedProcess:
    return subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}", *args],
                          capture_output=True, text=True, timeout=180)


class _Status(HTMLParser):
    def __init__(self):
        super().__init__()
        self.status = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id") == "lc-status":
            self.status = a


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    b = build_once(tmp_path_factory)
    assert b["rc"] == 0, b["stderr"]
    return b


def test_the_report_loads_in_chromium_without_errors(built, tmp_path):
    url = (built["out"] / "index.html").resolve().as_uri()
    dom = run_chromium(["--enable-logging=stderr", "--v=0", "--dump-dom", url + "#lc-selftest"],
                       tmp_path / "p1")
    assert dom.returncode == 0, dom.stderr[-3000:]
    parser = _Status()
    parser.feed(dom.stdout)
    status = parser.status
    assert status is not None, "no #lc-status in the DOM: did the page load?"
    assert status.get("data-loaded") == "true", f"the load handler did not run: {status}"
    broken = json.loads(status["data-broken"])
    errors = json.loads(status["data-errors"])
    assert int(status["data-images"]) >= 15
    assert broken == [], f"images that did not load: {broken}"
    assert errors == [], f"errors on the page: {errors}"
    # a click on the local/reference viewer shows the reference, a second one the local model
    assert status.get("data-flip") == "0,1,0", status.get("data-flip")
    console = [m.group(1) for m in map(CONSOLE.search, dom.stderr.splitlines()) if m]
    assert not [line for line in console if BAD.search(line)], f"console: {console}"

    shot = built["root"] / "screenshot.png"
    res = run_chromium([f"--screenshot={shot}", "--window-size=1280,2000",
                        "--hide-scrollbars", url], tmp_path / "p2")
    assert res.returncode == 0, res.stderr[-3000:]
    assert shot.is_file() and shot.stat().st_size > 20_000
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    print(f"screenshot: {shot}")
