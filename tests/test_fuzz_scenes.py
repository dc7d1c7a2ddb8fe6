"""A mutation fuzzer over the whole scene library: bad input is one line and exit 2, never a traceback.

Every library scene (lecture, calibration, stress) is mutated (fuzz_helpers):
deleted keys, wrong types, NaN, inf, huge, tiny and denormal numbers, long
strings, deep nesting, unknown keys, bad bytes, truncation. Two seeds per run:
a fixed one (reproducible) and a random one, printed at the start of the test
(set ``LIGHTCHECK_FUZZ_SEED`` to replay it). For every mutant, ``lightcheck
check`` (in-process, for speed) must exit 0 or 2 with at most one short line
per file and no traceback; a few go through the console script too. A
sample of the accepted mutants is rendered small (16 x 12, 1 spp) by both
renderers: exit 0 with finite pixels, or exit 2 with one line.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys

import numpy as np
import pytest

import fuzz_helpers
from lightcheck.cli import main
from lightcheck.store.storage import read_exr

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

FIXED_SEED = 20240609
RANDOM_SEED = int(os.environ.get("LIGHTCHECK_FUZZ_SEED") or random.SystemRandom().randrange(2**32))
PER_SCENE = 8  # x 33 library scenes x 2 seeds: 528 mutants per run
RENDERED = int(
    os.environ.get("LIGHTCHECK_FUZZ_RENDERS", 5)
)  # accepted mutants rendered per seed, both renderers
MAX_LINE = 400

COUNTS: dict[int, dict] = {}


def _check(path, capsys) -> tuple[int, list[str]]:
    rc = main(["check", str(path)])
    captured = capsys.readouterr()
    # warnings (kd + ks > 1) go to stderr too; they are not errors
    return rc, [line for line in captured.err.splitlines() if line.strip() and ": warning: " not in line]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [FIXED_SEED, RANDOM_SEED], ids=["fixed-seed", "random-seed"])
def test_check_of_every_mutant_is_one_line_or_ok(seed, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_ALLOW_OUTSIDE", "1")  # mutants in tmp use the library's meshes
    with capsys.disabled():
        print(f"\n[fuzz] seed {seed} (replay: LIGHTCHECK_FUZZ_SEED={seed})", flush=True)
    rng = random.Random(seed)
    counts = {"mutants": 0, "accepted": 0, "refused": 0, "rendered": 0}
    accepted = []
    for name, blob, what in fuzz_helpers.mutants(rng, PER_SCENE):
        path = tmp_path / name
        path.write_bytes(blob)
        rc, err = _check(path, capsys)
        context = f"seed {seed}, {what}"
        assert rc in (0, 2), context
        assert not any("Traceback" in line for line in err), context
        counts["mutants"] += 1
        if rc == 0:
            counts["accepted"] += 1
            # an accepted mutant says nothing, but a format 1 file's one notice (docs/format-versions.md)
            assert [e for e in err if not e.startswith(f"{path}: format = 1: ")] == [], context
            accepted.append((path, what))
        else:
            counts["refused"] += 1
            assert len(err) == 1, (context, err)
            assert err[0].startswith(str(path)) and len(err[0]) <= MAX_LINE, (context, err[0][:500])
    assert counts["mutants"] >= 250
    COUNTS[seed] = counts
    sample = rng.sample(accepted, min(RENDERED, len(accepted)))
    for path, what in sample:
        for renderer in ("local", "reference"):
            out = tmp_path / f"{path.stem}-{renderer}.exr"
            rc = main(
                [
                    "render",
                    str(path),
                    "--renderer",
                    renderer,
                    "--resolution",
                    "16x12",
                    "--spp",
                    "1",
                    "--out",
                    str(out),
                ]
            )
            err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
            context = f"seed {seed}, {renderer}, {what}"
            assert rc in (0, 2), context
            if rc == 0:
                image = read_exr(out)
                assert image.shape == (12, 16, 3) and np.isfinite(image).all(), context
                counts["rendered"] += 1
            else:
                assert len(err) == 1 and "Traceback" not in err[0], (context, err)
    with capsys.disabled():
        print(
            f"[fuzz] seed {seed}: {counts['mutants']} mutants, {counts['accepted']} accepted, "
            f"{counts['refused']} refused, {counts['rendered']} renders of accepted mutants "
            "finite",
            flush=True,
        )


def test_mutants_through_the_console_script(tmp_path):
    """The installed command itself: one line on stderr, exit 2, for a few hostile files."""
    rng = random.Random(RANDOM_SEED)
    base = fuzz_helpers.dumps(fuzz_helpers.load_data(fuzz_helpers.library_scenes()[0])).encode()
    files = []
    for i, (blob, _) in enumerate(
        [
            (b"\xff\xfe garbage", ""),
            (base + b"\nx = " + b"[" * 500 + b"]" * 500, ""),
            (base + b"\nhuge = " + b"9" * 5001, ""),
            fuzz_helpers.mutate_bytes(base, rng),
        ]
    ):
        files.append(tmp_path / f"m{i}.toml")
        files[-1].write_bytes(blob)
    exe = [sys.executable, "-c", "from lightcheck.entry import run; run()"]
    proc = subprocess.run([*exe, "check", *map(str, files)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert 3 <= len(lines) <= len(files)  # one per bad file: check goes on after each
    assert all(line.startswith(str(tmp_path / "m")) for line in lines)  # the path as given
