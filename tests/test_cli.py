"""The command line: render, check, compare; bad input gives one line and exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from lightcheck.cli import main

SCENE = """
title = "cli sphere"
description = "A sphere for the CLI tests."
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [40, 30]
spp = 2
[materials.red]
kd = [0.6, 0.1, 0.1]
ks = [0.4, 0.4, 0.4]
shininess = 30.0
[[objects]]
shape = "sphere"
material = "red"
[[lights]]
type = "point"
position = [2.0, 2.0, 3.0]
color = [3.0, 3.0, 3.0]
[effects]
shadows = false
[expect]
ssim = 0.5
"""


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "sphere.toml"
    path.write_text(SCENE)
    return path


def test_render_png_and_exr(scene_file, tmp_path, capsys):
    import mitsuba as mi

    assert main(["render", str(scene_file), "--out", str(tmp_path / "x.exr")]) == 0
    assert main(["render", str(scene_file), "--out", str(tmp_path / "x.png")]) == 0
    exr = np.array(mi.Bitmap(str(tmp_path / "x.exr")))
    png = np.array(mi.Bitmap(str(tmp_path / "x.png")))
    assert exr.shape == (30, 40, 3) and exr.dtype == np.float32
    assert png.shape == (30, 40, 3) and png.dtype == np.uint8
    lit = exr.max(axis=-1) > 0.01
    assert lit.any() and (png[lit] > 0).any()
    assert not list(tmp_path.glob(".x-*"))  # no temp files left


def test_render_stats_is_one_json_object(scene_file, capsys):
    assert main(["render", str(scene_file), "--stats", "--repeats", "2",
                 "--resolution", "20x10", "--spp", "1"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["resolution"] == [20, 10] and stats["spp"] == 1
    assert stats["cold_ms"] > 0 and stats["warm_ms"] > 0 and len(stats["warm_runs_ms"]) == 2
    assert stats["operation_count"] == sum(k["operation_count"] for k in stats["kernels"]) > 0


def test_presets_and_overrides_change_the_image(scene_file, tmp_path):
    import mitsuba as mi

    outs = {}
    for name, extra in {"classic": ["--preset", "classic"], "physical": ["--preset", "physical"],
                        "flat": ["--preset", "physical", "--set", "local.shading=flat"]}.items():
        assert main(["render", str(scene_file), "--out", str(tmp_path / f"{name}.exr"), *extra]) == 0
        outs[name] = np.array(mi.Bitmap(str(tmp_path / f"{name}.exr")))
    assert outs["classic"].max() <= 1.0 + 1e-6  # the classic preset clamps
    assert not np.allclose(outs["classic"], outs["physical"])
    assert not np.allclose(outs["flat"], outs["physical"])


def test_bad_input_is_one_line_and_exit_2(scene_file, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENE.replace("fov = 30.0", "fov = 300.0"))
    out = tmp_path / "never.png"
    assert main(["render", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("lightcheck: bad.toml: camera.fov:") and "\n" not in err
    assert not out.exists()
    assert main(["render", str(scene_file), "--set", "local.shading=wire"]) == 2
    assert main(["render", str(scene_file), "--resolution", "big"]) == 2
    assert main(["render", str(scene_file), "--out", str(tmp_path / "x.jpg")]) == 2
    assert main(["render", str(tmp_path / "missing.toml")]) == 2


def test_check_prints_one_line_per_bad_file(scene_file, tmp_path, capsys):
    bad1, bad2 = tmp_path / "a.toml", tmp_path / "b.toml"
    bad1.write_text(SCENE.replace('type = "point"', 'type = "laser"'))
    bad2.write_text(SCENE + "\nunknown = 1\n")
    assert main(["check", str(scene_file)]) == 0
    capsys.readouterr()
    assert main(["check", str(scene_file), str(bad1), str(bad2)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("a.toml: lights[0]") and lines[1] == "b.toml: expect.unknown: unknown key"


def test_compare_json_artefacts_and_threshold_exit(scene_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "cmp"
    assert main(["compare", str(scene_file), "--json", "--out", str(out),
                 "--preset", "physical"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["passed"] and result["metrics"]["ssim"] > 0.999
    assert result["reference"]["integrator"] == "lc_direct"
    for name in ("local.exr", "reference.exr", "diff.png", "ssim.png", "flip.png"):
        assert (out / name).stat().st_size > 0
    # a threshold that cannot hold fails with exit code 1, and the cache is used
    assert main(["compare", str(scene_file), "--json", "--set", "expect.flip=0.0",
                 "--preset", "classic"]) == 1
    result = json.loads(capsys.readouterr().out)
    assert not result["passed"] and result["reference"]["cached"]


def test_no_traceback_from_the_console_script(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("title = 'x'\n[camera]\n")
    proc = subprocess.run([sys.executable, "-m", "lightcheck.cli", "render", str(bad)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
