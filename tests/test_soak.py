"""Soak: renders, compares and reports into one folder and one cache at once, killed at random.

Processes run the console script (``lightcheck.entry.run``) in waves of four, all writing
into one ``--out`` folder that holds the user's own files and an earlier report, and into
one reference cache. Most are sent SIGKILL, SIGTERM or SIGINT at a random moment. Then:

* every file of the user's is there, byte for byte;
* every output present is whole (an EXR that reads, a PNG that decodes, JSON that parses,
  the report's manifest naming files that are there), and no process printed a traceback;
  one stopped by SIGINT or SIGTERM says ``interrupted`` and exits 130 / 143;
* after the next run (a report, a compare and a render that are not killed, one of them
  with a reference not yet cached) no ``.lightcheck-tmp-*`` is left in the folder or the cache;
* the cache still works: a compare finds its reference there, the same as a fresh one.

The schedule (which command, which signal, when) is drawn from a fixed seed and from a
random one, printed (``LIGHTCHECK_SOAK_SEED`` replays it), like the fuzzers.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lightcheck.scenes import tempfiles
from lightcheck.store.storage import read_exr
from test_kill import EXE  # the console script, as the kill tests start it

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

FIXED_SEED = 20261221
RANDOM_SEED = int(os.environ.get("LIGHTCHECK_SOAK_SEED") or random.SystemRandom().randrange(2**32))
PER_SEED = 4  # processes drawn from each seed
AT_ONCE = 4

SCENE = """
title = "soak"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [16, 12]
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
#: The console script, saying "ready" on stderr once its handlers are in place: a signal in the
#: interpreter's own start-up before that is CPython's (docs/limits.md), not aimed at here.
EXE_READY = [
    sys.executable,
    "-c",
    "import sys; from lightcheck import entry, interrupts; interrupts.install(); "
    "sys.stderr.write('ready\\n'); sys.stderr.flush(); entry.run()",
]
SIGNALS = [signal.SIGKILL, signal.SIGTERM, signal.SIGINT]


def _jobs(out: Path) -> dict[str, list[str]]:
    return {
        "render-0": ["render", "s.toml", "--out", str(out / "image-0.exr")],
        "render-1": ["render", "s.toml", "--out", str(out / "image-1.exr")],
        "render-reference": ["render", "s.toml", "--renderer", "reference", "--out", str(out / "ref.exr")],
        "compare": ["compare", "s.toml", "--out", str(out)],
        "report": ["report", "s.toml", "--out", str(out), "--repeats", "1", "--quiet", "--no-fit"],
    }


def _schedule(seed: int, jobs: dict) -> list[tuple[str, signal.Signals | None, float]]:
    rng = random.Random(seed)
    plan = []
    for _ in range(PER_SEED):
        name = rng.choice(sorted(jobs))
        # a report is always stopped (one run to its end takes long); the others at 3 in 4
        sig = rng.choice(SIGNALS) if name == "report" or rng.random() < 0.75 else None
        plan.append((name, sig, rng.uniform(0.05, 5.0)))
    return plan


def _user_files(out: Path) -> dict[str, bytes]:
    rng = np.random.default_rng(7)
    files = {
        "thesis.tex": b"\\documentclass{article}\n",
        "MY_NOTES.txt": b"notes beside an earlier report\n",
        "photos/cat.jpg": rng.bytes(5000),
        "image-2.exr": b"the user's own image, not ours",
    }
    for rel, data in files.items():
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_bytes(data)
    # an earlier report (an old one, without a manifest): the folder may be written into
    (out / "report.json").write_text(json.dumps({"format": "lightcheck-report/1", "note": "old"}))
    return files


def _temps(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob(tempfiles.PREFIX + "*"))


def _whole(out: Path) -> None:
    """Every output in ``out`` is complete."""
    from PIL import Image

    for path in sorted(out.rglob("*")):
        rel = path.relative_to(out)
        if not path.is_file() or rel.parts[0] in ("photos",) or path.name.startswith(tempfiles.PREFIX):
            continue
        if any(part.startswith(tempfiles.PREFIX) for part in rel.parts):
            continue  # inside a killed process's temp folder (removed by the next run)
        if path.suffix == ".exr" and path.name != "image-2.exr":
            assert read_exr(path).shape == (12, 16, 3), rel
        elif path.suffix == ".png":
            with Image.open(path) as image:
                image.load()
        elif path.suffix == ".json":
            json.loads(path.read_text())
    manifest = out / ".lightcheck-manifest.json"
    if manifest.exists():
        for rel in json.loads(manifest.read_text())["files"]:
            assert (out / rel).is_file(), f"the manifest names {rel}, which is not there"


def _start(args, cwd: Path, env: dict):
    return subprocess.Popen(
        [*EXE_READY, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd, env=env
    )


def _finish(proc, name: str, sig, context: str) -> str:
    out, err = proc.communicate(timeout=300)
    where = f"{context}, {name}, {sig.name if sig else 'not killed'}: rc {proc.returncode}: {err[-600:]}"
    assert "Traceback" not in err and "Fatal Python error" not in err, where
    if sig == signal.SIGKILL and proc.returncode == -signal.SIGKILL:
        return "killed"
    if sig in (signal.SIGINT, signal.SIGTERM) and proc.returncode in (130, 143):
        assert proc.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig], where
        assert err.strip().splitlines()[-1].startswith("lightcheck: interrupted"), where
        return "interrupted"
    assert proc.returncode in (0, 1), where  # finished before the signal came (or none was sent)
    return "finished"


@pytest.mark.slow
def test_soak_one_folder_one_cache_random_kills(tmp_path):
    print(
        f"\n[soak] seeds {FIXED_SEED} and {RANDOM_SEED} (replay: LIGHTCHECK_SOAK_SEED={RANDOM_SEED})",
        flush=True,
    )
    (tmp_path / "s.toml").write_text(SCENE)
    out = tmp_path / "out"
    out.mkdir()
    cache = tmp_path / "cache"
    env = dict(os.environ, LIGHTCHECK_CACHE=str(cache))
    user = _user_files(out)
    jobs = _jobs(out)
    plan = [(FIXED_SEED, *p) for p in _schedule(FIXED_SEED, jobs)] + [
        (RANDOM_SEED, *p) for p in _schedule(RANDOM_SEED, jobs)
    ]
    outcomes: dict[str, int] = {}
    for start in range(0, len(plan), AT_ONCE):
        wave = plan[start : start + AT_ONCE]
        procs = [(_start(jobs[name], tmp_path, env), seed, name, sig, at) for seed, name, sig, at in wave]
        for proc, *_ in procs:
            assert proc.stderr.readline() == "ready\n"
        began = time.monotonic()
        pending = sorted(((at, i) for i, (_, _, _, sig, at) in enumerate(procs) if sig is not None))
        for at, i in pending:
            proc, _, _, sig, _ = procs[i]
            time.sleep(max(0.0, began + at - time.monotonic()))
            if proc.poll() is None:
                proc.send_signal(sig)
        for proc, seed, name, sig, _ in procs:
            kind = _finish(proc, name, sig, f"seed {seed}")
            outcomes[kind] = outcomes.get(kind, 0) + 1
        for rel, data in user.items():  # nothing of the user's is lost, at any time
            assert (out / rel).read_bytes() == data, f"{rel} changed (after wave {start // AT_ONCE})"
        _whole(out)
    print(f"[soak] {len(plan)} processes: {outcomes}", flush=True)

    # the next run: not killed; one reference not yet cached (2 spp), so the cache is written
    for args in (
        jobs["report"],
        jobs["compare"],
        ["compare", "s.toml", "--spp", "2", "--json"],
        jobs["render-0"],
    ):
        run = subprocess.run(
            [*EXE, *args], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300
        )
        assert run.returncode in (0, 1), f"{args}: {run.stderr[-1500:]}"
    for rel, data in user.items():
        assert (out / rel).read_bytes() == data, rel
    _whole(out)
    assert _temps(out) == [] and _temps(cache) == []
    assert json.loads((out / "report.json").read_text())["format"].startswith("lightcheck-report")

    # the cache still works: the reference comes from it, the same as one rendered afresh
    runs = []
    for where in (env, dict(env, LIGHTCHECK_CACHE=str(tmp_path / "fresh"))):
        run = subprocess.run(
            [
                *EXE,
                "render",
                "s.toml",
                "--renderer",
                "reference",
                "--out",
                str(tmp_path / f"r{len(runs)}.exr"),
            ],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env=where,
            timeout=300,
        )
        assert run.returncode == 0, run.stderr[-1500:]
        runs.append(read_exr(tmp_path / f"r{len(runs)}.exr"))
    np.testing.assert_array_equal(runs[0], runs[1])
    compare = subprocess.run(
        [*EXE, "compare", "s.toml", "--json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=300,
    )
    assert compare.returncode in (0, 1), compare.stderr[-1500:]
    assert json.loads(compare.stdout.splitlines()[-1])["reference"]["cached"] is True
    entries = sorted((cache / "reference").glob("*.json"))
    assert entries and all(p.with_suffix(".exr").is_file() for p in entries)
