"""Mitsuba's log goes to stderr as plain text: stdout carries results only (README).

Run in a fresh process each: Mitsuba's default appender writes to the C++
``std::cout``, which in-process capture would not see.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

#: ambient light: a multijitter reference, whose sampler rounds 113 spp up to 120 with a warning
SCENE = """
title = "log sphere"
format = 2
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 40.0
resolution = [24, 16]
spp = 1
[materials.m]
kd = [0.6, 0.5, 0.4]
[[objects]]
shape = "sphere"
detail = 12
material = "m"
[ambient]
color = [0.5, 0.5, 0.5]
"""


@pytest.mark.parametrize(
    "command",
    [
        ["render", "{scene}", "--renderer", "reference", "--spp", "113", "--out", "{tmp}/x.exr"],
        ["compare", "{scene}", "--spp", "113"],
    ],
)
def test_mitsuba_warnings_reach_stderr_plain_and_never_stdout(tmp_path, command):
    scene = tmp_path / "log.toml"
    scene.write_text(SCENE, encoding="utf-8")
    argv = [a.format(scene=scene, tmp=tmp_path) for a in command]
    env = dict(os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache"))
    proc = subprocess.run(
        [sys.executable, "-m", "lightcheck", *argv], capture_output=True, text=True, env=env, timeout=300
    )
    assert proc.returncode in (0, 1), proc.stderr
    assert "\x1b" not in proc.stdout and "\x1b" not in proc.stderr
    assert "Sample count rounded up" not in proc.stdout and "[MultijitterSampler]" not in proc.stdout
    warning = [line for line in proc.stderr.splitlines() if "Sample count rounded up" in line]
    assert len(warning) == 1 and warning[0].startswith("mitsuba: ") and "WARN" in warning[0]
