"""The command line: render, check, compare; bad input gives one line and exit code 2."""

from __future__ import annotations

import json
import re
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
    assert (
        main(["render", str(scene_file), "--stats", "--repeats", "2", "--resolution", "20x10", "--spp", "1"])
        == 0
    )
    stats = json.loads(capsys.readouterr().out)
    assert stats["resolution"] == [20, 10] and stats["spp"] == 1
    assert stats["cold_ms"] > 0 and stats["warm_ms"] > 0 and len(stats["warm_runs_ms"]) == 2
    assert stats["operation_count"] == sum(k["operation_count"] for k in stats["kernels"]) > 0


def test_presets_and_overrides_change_the_image(scene_file, tmp_path):
    import mitsuba as mi

    outs = {}
    for name, extra in {
        "classic": ["--preset", "classic"],
        "physical": ["--preset", "physical"],
        "flat": ["--preset", "physical", "--set", "local.shading=flat"],
    }.items():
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
    assert err.startswith(f"lightcheck: {bad}:7:1: camera.fov:") and "\n" not in err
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
    assert lines[0] == (
        f"{bad1}:18:1: lights[0].type: 'laser' is not a light type (directional, point, spot, area)"
    )
    assert re.fullmatch(rf"{re.escape(str(bad2))}:\d+:1: expect.unknown: unknown key", lines[1])


def test_check_warnings_go_to_stderr_and_typos_get_a_hint(scene_file, tmp_path, capsys):
    bright = tmp_path / "bright.toml"
    bright.write_text(SCENE.replace("kd = [0.6, 0.1, 0.1]", "kd = [0.9, 0.1, 0.1]"))
    assert main(["check", str(bright)]) == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == "1 scene file(s) OK"
    assert f"{bright}:" in captured.err and ": materials.red: warning: kd + ks = 1.3 > 1" in captured.err
    typo = tmp_path / "typo.toml"
    typo.write_text(SCENE.replace("shininess", "shinyness").replace("[camera]", "[camra]"))
    assert main(["check", str(typo)]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'camera'?" in err or "did you mean 'shininess'?" in err, err


def test_compare_json_artefacts_and_threshold_exit(scene_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "cmp"
    assert main(["compare", str(scene_file), "--json", "--out", str(out), "--preset", "physical"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["passed"] and result["metrics"]["ssim"] > 0.999
    assert result["reference"]["integrator"] == "lc_direct"
    for name in (
        "local.exr",
        "reference.exr",
        "diff.png",
        "ssim.png",
        "flip.png",
        "local.png",
        "reference.png",
    ):
        assert (out / name).stat().st_size > 0
    assert "compare" not in capsys.readouterr().err  # no progress bar under --json
    # a threshold that cannot hold fails with exit code 1, and the cache is used
    assert (
        main(["compare", str(scene_file), "--json", "--set", "expect.flip=0.0", "--preset", "classic"]) == 1
    )
    result = json.loads(capsys.readouterr().out)
    assert not result["passed"] and result["reference"]["cached"]


def test_no_traceback_from_the_console_script(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("title = 'x'\n[camera]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "lightcheck.cli", "render", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_variant_before_or_after_the_subcommand_and_refused_variants(scene_file, capsys):
    from lightcheck.cli import build_parser

    assert (
        build_parser().parse_args(["render", "x.toml", "--variant", "cuda_ad_rgb"]).variant == "cuda_ad_rgb"
    )
    assert (
        build_parser().parse_args(["--variant", "cuda_ad_rgb", "render", "x.toml"]).variant == "cuda_ad_rgb"
    )
    assert build_parser().parse_args(["render", "x.toml"]).variant is None
    for variant in ("scalar_rgb", "llvm_ad_spectral", "no_such_variant"):
        assert main(["render", str(scene_file), "--variant", variant]) == 3
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and err.startswith(f"lightcheck: variant {variant!r}"), err
        assert "use one of: llvm_ad_rgb" in err


def test_cuda_without_a_gpu_is_exit_3_and_one_line(scene_file, capsys):
    import drjit as dr

    if dr.has_backend(dr.JitBackend.CUDA):
        pytest.skip("this machine has a CUDA device (tests/device_check.py runs cuda_ad_rgb there)")
    assert main(["render", str(scene_file), "--variant", "cuda_ad_rgb"]) == 3
    err = capsys.readouterr().err.strip()
    assert err == (
        "lightcheck: Dr.Jit found no CUDA device: cuda_ad_rgb needs an NVIDIA GPU and "
        "its driver; use --variant llvm_ad_rgb"
    )


@pytest.mark.slow
def test_version_and_python_dash_m():
    for cmd in (
        [sys.executable, "-m", "lightcheck", "--version"],
        [sys.executable, "-m", "lightcheck.cli", "--version"],
    ):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith("lightcheck 0.1.0 (mitsuba 3.") and "drjit 1." in proc.stdout


def test_positional_arguments_have_help(capsys):
    for command in ("check", "render", "compare", "ablate", "report"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        positional = text.split("positional arguments:")[1].split("options:")[0]
        lines = [line for line in positional.splitlines() if line.strip()]
        assert lines and len(lines[0].split(None, 1)) == 2, (command, lines)  # name, then its help


def test_render_without_out_says_nothing_was_written(scene_file, capsys):
    assert main(["render", str(scene_file)]) == 0
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.strip() == (
        "lightcheck: rendered 40x30 with local; nothing written "
        "(--out FILE.exr or .png writes the image, --stats prints "
        "its figures)"
    )


def test_ablate_out_writes_each_rung_and_the_table_explains(scene_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)  # a terminal: the bar shows
    out = tmp_path / "ladder"
    assert (
        main(["ablate", str(scene_file), "--out", str(out), "--repeats", "1", "--resolution", "32x24"]) == 0
    )
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    header = next(line for line in lines if line.startswith("rung "))
    assert header.split()[-3:] == ["dFLIP", "warm", "ms"]
    physical = next(line for line in lines if line.startswith("physical "))
    assert physical.split()[-3:-1] == ["+0.0000", "+0.0000"]  # no cost against itself
    assert any(line.startswith("    what: ") for line in lines)
    assert any(line.startswith("    drops: ") for line in lines)
    assert "ablate" in captured.err  # the progress bar, on stderr
    explained = lines.index(next(line for line in lines if line.startswith("-- the approximations'")))
    names = [
        line for line in lines[explained + 1 :] if line and not line.startswith(("    ", "--", "wrote "))
    ]
    names = names[: names.index("classic") + 1]  # the approximations' ladder ends with classic
    images = sorted(p.name for p in out.glob("[0-9][0-9]-*.png"))
    assert len(images) == len(names) >= 3 and images[0] == "00-physical.png", (images, names)
    assert (out / "00-physical.exr").is_file() and (out / "reference.exr").is_file()
    assert main(["ablate", str(scene_file), "--json", "--repeats", "1", "--resolution", "32x24"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["rungs"][0]["name"] == "physical" and captured.err == ""


def test_the_report_libraries_load_for_the_report_only():
    """The command line and the report's light modules load without matplotlib and Jinja (each
    ``lightcheck render``, ``check`` or ``cache`` process would otherwise pay about 0.4 s of CPU
    for them); ``lightcheck.report``'s names still import, each from its own module."""
    code = (
        "import sys\n"
        "import lightcheck.cli, lightcheck.report.cards_cache, lightcheck.report.shards\n"
        "heavy = sorted(m for m in ('matplotlib', 'jinja2', 'lightcheck.report.builder') if m in sys.modules)\n"
        "assert not heavy, heavy\n"
        "from lightcheck.report import Shard, build, failure_summary\n"
        "import lightcheck.report as r\n"
        "assert r.build is build and build.__module__ == 'lightcheck.report.builder'\n"
        "assert 'matplotlib' in sys.modules and 'build' in dir(r)\n"
        "try:\n"
        "    r.no_such_name\n"
        "except AttributeError as exc:\n"
        "    assert 'no_such_name' in str(exc)\n"
        "else:\n"
        "    raise SystemExit('an unknown name was found')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
