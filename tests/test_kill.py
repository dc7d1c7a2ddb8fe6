"""Killing ``render`` and ``report`` mid-way loses nothing and leaves no temp files.

SIGINT and SIGTERM: exit 130 / 143 with the one line ``lightcheck:
interrupted``, no traceback, the previous output byte for byte as it was, and
no ``.lightcheck-tmp-*`` left. SIGKILL cannot be handled: the previous output
is still intact (outputs are only ever replaced by a rename), its temp file
or folder may be left, and the next run that writes there removes it.

Each command runs as the console script does (``lightcheck.entry.run``) in a
subprocess. The kill lands while the command works: for ``render`` once its
output's temp file exists (a large image takes a while to write), for
``report`` once its temp folder exists, plus a while.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lightcheck.scenes import tempfiles

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

SCENE = """
title = "kill me"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [32, 24]
spp = 1
[materials.red]
kd = [0.6, 0.1, 0.1]
[[objects]]
shape = "sphere"
detail = 8
material = "red"
[[lights]]
type = "point"
position = [2.0, 2.0, 3.0]
[effects]
shadows = false
"""
EXE = [sys.executable, "-c", "from lightcheck.entry import run; run()"]


def _start(args, tmp_path):
    env = dict(os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache"))
    return subprocess.Popen(
        [*EXE, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path
    )


def _temps(folder: Path) -> list[Path]:
    return sorted(folder.glob(tempfiles.PREFIX + "*"))


def _writing(path: Path) -> bool:
    try:
        return path.is_dir() or path.stat().st_size > 0
    except OSError:
        return False


def _wait_for_temp(proc, folder: Path, timeout: float = 90.0, old=()) -> None:
    """Poll until ``proc`` has a temp folder, or a temp file with data, in ``folder``, or fail.

    (``render --out`` first probes its folder with an empty temp file.)
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if any(_writing(p) for p in _temps(folder) if p not in old):
            return
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"finished (rc {proc.returncode}) before it was killed: {err[-500:]}")
        time.sleep(0.001)
    proc.kill()
    pytest.fail("never started writing")


def _snapshot(path: Path) -> dict:
    if path.is_file():
        return {path.name: path.read_bytes()}
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def _check_exit(proc, sig) -> str:
    out, err = proc.communicate(timeout=60)
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig], err
        lines = err.strip().splitlines()
        assert lines and lines[-1].startswith("lightcheck: interrupted"), err
        assert "Traceback" not in err and "Fatal Python error" not in err, err
    return err


SIGNALS = [signal.SIGINT, signal.SIGTERM, signal.SIGKILL]


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_killing_render_keeps_the_old_image(tmp_path, sig):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / "out" / "image.exr"
    out.parent.mkdir()
    out.write_bytes(b"the previous image")
    # 2048 x 1536 at 1 spp: a 36 MB EXR whose write takes long enough to be caught in the act
    proc = _start(["render", str(scene), "--resolution", "2048x1536", "--out", str(out)], tmp_path)
    _wait_for_temp(proc, out.parent)
    proc.send_signal(sig)
    _check_exit(proc, sig)
    assert out.read_bytes() == b"the previous image"
    left = _temps(out.parent)
    if sig != signal.SIGKILL:
        assert left == []
        return
    assert left, "SIGKILL while writing leaves the temp file (nothing can remove it)"
    # the next run writing there removes what the killed one left, and writes the image
    proc = _start(["render", str(scene), "--out", str(out)], tmp_path)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert _temps(out.parent) == [] and out.read_bytes() != b"the previous image"


def _earlier_report(folder: Path) -> None:
    folder.mkdir()
    (folder / "report.json").write_text(json.dumps({"format": "lightcheck-report/1", "note": "old"}))
    (folder / "index.html").write_text("<p>the previous report</p>")


@pytest.mark.slow
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_killing_report_keeps_the_old_report(tmp_path, sig):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    reports = tmp_path / "reports"
    reports.mkdir()
    target = reports / "latest"
    _earlier_report(target)
    before = _snapshot(target)
    args = ["report", str(scene), "--out", str(target), "--resolution", "32x24", "--repeats", "1", "--quiet"]
    proc = _start(args, tmp_path)
    _wait_for_temp(proc, reports)
    time.sleep(0.5)  # into the rendering
    proc.send_signal(sig)
    _check_exit(proc, sig)
    assert _snapshot(target) == before
    if sig != signal.SIGKILL:
        assert _temps(reports) == []
        return
    stale = _temps(reports)
    assert stale, "SIGKILL leaves the half-built report folder"
    # the next run removes it when it starts its own; interrupt that one too: nothing is left
    proc = _start(args, tmp_path)
    _wait_for_temp(proc, reports, old=stale)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    _check_exit(proc, signal.SIGINT)
    assert _temps(reports) == [] and _snapshot(target) == before


#: The console script, telling the test (one line on stderr) once its handlers are in place.
#: Before that the interpreter itself is starting up (a Ctrl-C in its first ~50 ms is
#: CPython's, which prints "Fatal Python error: init_import_site"; nothing of ours has run).
EXE_READY = [
    sys.executable,
    "-c",
    "import sys; from lightcheck import entry, interrupts; interrupts.install(); "
    "sys.stderr.write('ready\\n'); sys.stderr.flush(); entry.run()",
]


@pytest.mark.parametrize("delay", [0.0, 0.1, 0.3, 0.6, 1.0, 1.6, 2.4])
def test_ctrl_c_at_any_moment_is_one_line(tmp_path, delay):
    """Ctrl-C during the imports (pydantic, mitsuba), the kernel compile or the render."""
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / "image.exr"
    env = dict(os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache"))
    proc = subprocess.Popen(
        [*EXE_READY, "render", str(scene), "--renderer", "reference", "--out", str(out)],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert proc.stderr.readline() == "ready\n"
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err and "Fatal Python error" not in err, err
    assert proc.returncode in (0, 130), err
    if proc.returncode == 130:
        assert err.strip().splitlines() == ["lightcheck: interrupted"]
    assert _temps(tmp_path) == []
    if out.exists():
        from lightcheck.store.storage import read_exr

        assert read_exr(out).shape == (24, 32, 3)


def test_stale_temp_names_are_ours_only(tmp_path):
    """Only our own naming is ever removed: a dead process's temps, not a live one's, not others'."""
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    ).stdout.strip()
    host = tempfiles._HOST
    names = {
        f"{tempfiles.PREFIX}{host}+{dead}+abc.exr": True,  # its writer is gone
        f"{tempfiles.PREFIX}{host}+{os.getpid()}+abc.exr": False,  # this live process
        f"{tempfiles.PREFIX}otherhost+{dead}+abc.exr": False,  # another host, recent
        ".latest.tmp-abc": False,
        "notes.txt": False,
        "image.exr": False,
    }
    for name in names:
        (tmp_path / name).write_text("x")
    folder = tmp_path / f"{tempfiles.PREFIX}{host}+{dead}+dir"
    (folder / "sub").mkdir(parents=True)
    removed = {p.name for p in tempfiles.clean_stale(tmp_path)}
    assert removed == {n for n, stale in names.items() if stale} | {folder.name}
    assert all((tmp_path / n).exists() for n, stale in names.items() if not stale)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_a_signal_after_the_work_still_says_interrupted(tmp_path, sig):
    """A signal once the output is in place, at the last moment Python code runs before the
    process exits (the test hook ``LIGHTCHECK_TEST_SIGNAL_AT_EXIT``): ``interrupted``, 130/143.

    Before, the handlers were set to ignore the signals there (Python's finalization would
    reset them to the default): SIGINT 4 s into an ``ablate`` that had just finished gave
    rc 0 and no line.
    """
    from lightcheck.plumbing import interrupts
    from lightcheck.store.storage import read_exr

    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / "image.exr"
    env = dict(
        os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache"), **{interrupts.SIGNAL_AT_EXIT_ENV: sig.name}
    )
    run = subprocess.run(
        [*EXE, "render", str(scene), "--out", str(out)], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert run.returncode == interrupts.EXIT_CODES[sig], run.stderr
    assert run.stderr.strip().splitlines()[-1].startswith("lightcheck: interrupted"), run.stderr
    assert "Traceback" not in run.stderr
    assert read_exr(out).shape == (24, 32, 3)  # the work was done: the output is whole
    assert _temps(tmp_path) == []
    # without the hook the same command exits 0
    env.pop(interrupts.SIGNAL_AT_EXIT_ENV)
    again = subprocess.run([*EXE, "check", str(scene)], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert again.returncode == 0 and "interrupted" not in again.stderr, again.stderr
