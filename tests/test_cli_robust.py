"""Issue 25, items 10, 11 and 12 on the command line: honest exits and lines that name things."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from lightcheck.cli import main
from lightcheck.runs import renderers
from test_absurd_inputs import BASE

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE)
    return path


def _nan_render(monkeypatch):
    def render(scene, renderer="local", **kwargs):
        w, h = scene.camera.resolution
        image = np.full((h, w, 3), 0.5, np.float32)
        image[0, :3] = [np.nan, np.inf, -np.inf]
        return renderers.RenderResult(image)

    monkeypatch.setattr(renderers, "render", render)


def test_render_of_a_nonfinite_image_says_so_and_exits_1(tmp_path, scene, capsys, monkeypatch):
    """Before: a user shader's NaN image was written and render exited 0 (compare refused it)."""
    _nan_render(monkeypatch)
    out = tmp_path / "o.exr"
    assert main(["render", str(scene), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "3 of 192 pixels that are not finite" in err[0] and "s.toml" in err[0], err
    assert not out.exists()
    assert main(["render", str(scene), "--out", str(out), "--allow-nonfinite"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lightcheck: warning:") and out.is_file()


def test_render_of_a_finite_image_says_nothing(tmp_path, scene, capsys):
    out = tmp_path / "o.exr"
    assert main(["render", str(scene), "--out", str(out)]) == 0
    assert capsys.readouterr().err == "" and out.is_file()


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and len(err[0]) < 300 and "Traceback" not in err[0], err
    return err[0]


@pytest.mark.parametrize(
    "index, shown", [("\u00b2", "'\u00b2'"), ("9" * 4301, "(4301 characters)"), ("-1", "'-1'")]
)
def test_a_set_index_that_is_not_a_number_names_the_key(scene, capsys, index, shown):
    """Before: ``invalid literal for int()`` and the int-digits error, naming no key."""
    assert main(["render", str(scene), "--set", f"objects.{index}.material=m"]) == 2
    line = _one_line(capsys)
    assert "--set objects." in line and shown in line and "int()" not in line, line


@pytest.mark.parametrize("value", ["a\x00b", "esc\x1b[31mred", "rtl\u202eevil", "new\nline", "long" * 500])
def test_error_lines_escape_control_characters_and_stay_short(scene, capsys, value):
    assert main(["render", str(scene), "--set", f"title.{value}=1"]) == 2
    line = _one_line(capsys)
    assert not any(c in line for c in "\x00\x1b\u202e\n"), repr(line)
    with pytest.raises(SystemExit) as exit_:
        main(["render", str(scene), "--bogus", value])  # argparse's own error, as one line
    assert exit_.value.code == 2
    line = _one_line(capsys)
    assert line.startswith("lightcheck: ") and not any(c in line for c in "\x00\x1b\u202e"), repr(line)


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_AS is Linux's")
def test_too_little_address_space_is_one_line(tmp_path):
    """Under ``ulimit -v`` of 400 MB the libraries cannot load: one line naming the limit, exit 3."""
    import resource
    import subprocess

    scene = tmp_path / "s.toml"
    scene.write_text((Path(__file__).parent.parent / "scenes" / "diffuse_sphere.toml").read_text())

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (400 << 20, resource.getrlimit(resource.RLIMIT_AS)[1]))

    run = subprocess.run(
        [
            sys.executable,
            "-c",
            "from lightcheck.entry import run; run()",
            "render",
            str(scene),
            "--out",
            "x.exr",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        preexec_fn=limit,
        timeout=300,
    )
    assert run.returncode == 3, run.stderr[-2000:]
    assert "Traceback" not in run.stderr, run.stderr[-2000:]
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith("lightcheck: cannot start under an address-space limit of 400 MB (ulimit -v)"), (
        last
    )
    assert len(last) < 400 and not (tmp_path / "x.exr").exists()


@pytest.mark.parametrize("renderer", ["local", "glsl"])
def test_an_address_space_below_the_need_is_refused_before_anything_starts(tmp_path, renderer):
    """Under ``ulimit -v`` of 1 GB (above what the imports need, below what a render needs) the
    GLSL render crashed Mesa with SIGSEGV (rc 139) and an EXR write could deadlock: lightcheck
    now refuses at start, in one line naming the limit and the need, exit 3, writing nothing."""
    import resource
    import subprocess

    scene = tmp_path / "s.toml"
    scene.write_text((Path(__file__).parent.parent / "scenes" / "diffuse_sphere.toml").read_text())

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (1000 << 20, resource.getrlimit(resource.RLIMIT_AS)[1]))

    run = subprocess.run(
        [sys.executable, "-c", "from lightcheck.entry import run; run()", "render", str(scene)]
        + ["--renderer", renderer, "--resolution", "64x48", "--out", "x.exr"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        preexec_fn=limit,
        timeout=120,
    )
    assert run.returncode == 3, (run.returncode, run.stderr[-2000:])
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr[-2000:]
    assert lines[0].startswith("lightcheck: cannot start under an address-space limit of 1000 MB")
    assert "needs about 1300 MB" in lines[0] and not (tmp_path / "x.exr").exists()


@pytest.mark.parametrize("given", ["abc", "0", "-1", "nan", "inf", "1e9"])
def test_a_bad_budget_in_the_environment_is_one_line(tmp_path, monkeypatch, given):
    """``LIGHTCHECK_SHADER_BUDGET_S=abc`` was a traceback when glsl/program.py was imported;
    a budget is now read where it is used (``budget.env_seconds``): one line, exit 2."""
    from lightcheck.scenes import budget

    monkeypatch.setenv("LIGHTCHECK_MESH_BUDGET_S", given)
    with pytest.raises(budget.SceneError, match=r"^LIGHTCHECK_MESH_BUDGET_S=.*: must be a number of seconds"):
        budget.env_seconds("LIGHTCHECK_MESH_BUDGET_S", 60.0)
    monkeypatch.setenv("LIGHTCHECK_MESH_BUDGET_S", "")
    assert budget.env_seconds("LIGHTCHECK_MESH_BUDGET_S", 60.0) == 60.0
    if given == "abc":  # through the CLI: a GLSL render of a scene with its own shaders
        import subprocess

        scene = Path(__file__).parent.parent / "docs" / "examples" / "glsl" / "copper_pbr.toml"
        run = subprocess.run(
            [sys.executable, "-c", "from lightcheck.entry import run; run()", "render", str(scene)]
            + ["--renderer", "glsl", "--resolution", "32x24", "--out", str(tmp_path / "x.exr")],
            capture_output=True,
            text=True,
            env={**os.environ, "LIGHTCHECK_SHADER_BUDGET_S": given},
            timeout=120,
        )
        assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr[-2000:]
        assert run.stderr.strip().splitlines() == [
            "lightcheck: LIGHTCHECK_SHADER_BUDGET_S='abc': must be a number of seconds in (0, 1e6] (docs/limits.md)"
        ]
        assert not (tmp_path / "x.exr").exists()
