"""Issue 25, item 3 (and 10's shader encoding): nothing blocks, nothing runs away.

Each case that hung before runs in a child process or thread with a generous
timeout, so a regression fails instead of hanging the suite. No timing is
asserted: the cases that hung did so for minutes or forever.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import pytest

from lightcheck.cli import main
from lightcheck.glsl import interface, program
from lightcheck.report import atomic
from test_absurd_inputs import BASE

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space


def _cli(args, tmp_path, timeout=120):
    proc = subprocess.run(
        [sys.executable, "-m", "lightcheck", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=tmp_path,
        env=dict(os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache")),
    )
    return proc.returncode, proc.stderr.strip().splitlines()


def test_a_fifo_as_the_scene_file_does_not_block(tmp_path):
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    rc, err = _cli(["check", str(fifo)], tmp_path, timeout=60)  # before: blocked in open()
    assert rc == 2 and len(err) == 1 and "not a regular file" in err[0], err


def test_a_fifo_as_report_json_in_out_does_not_block(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    os.mkfifo(out / "report.json")
    caught = []

    def check():
        try:
            atomic.check_replaceable(out)
        except atomic.NotAReport as exc:
            caught.append(exc)

    thread = threading.Thread(target=check, daemon=True)
    thread.start()
    thread.join(30)
    assert not thread.is_alive(), "check_replaceable blocked on a FIFO"
    assert caught and "no lightcheck report.json" in str(caught[0])


@pytest.mark.parametrize("command", ["render", "ablate", "report"])
@pytest.mark.parametrize("value", ["0", "-1", "1000000000"])
def test_repeats_out_of_range_is_one_line(tmp_path, capsys, command, value):
    scene = tmp_path / "s.toml"
    scene.write_text(BASE)
    args = [command, str(scene), "--repeats", value]
    if command == "report":
        args += ["--out", str(tmp_path / "rep")]
    assert main(args) == 2  # before: 0 and -1 ran, 1000000000 ran until killed
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--repeats {value}" in err[0] and "1..100" in err[0], err
    assert not (tmp_path / "rep").exists()


def test_the_output_scan_is_linear_in_blank_lines(tmp_path):
    """40,000 blank lines took 37 s in the quadratic ``_OUT`` regex; 200,000 would take ~15 min."""
    frag = tmp_path / "f.glsl"
    # blank lines where no ``out`` follows them (measured: 40,000 took 41.9 s before, 0.009 s after)
    frag.write_text("#version 330 core\nout vec4 colour;\n" + "\n" * 200_000 + "void main() {}\n")
    code = (
        "import sys; from pathlib import Path; from lightcheck.glsl import interface; "
        "interface.check_output(Path(sys.argv[1])); print('ok')"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, str(frag)], capture_output=True, text=True, timeout=120
    )
    assert proc.stdout.strip() == "ok", proc.stderr
    # and the declaration's own gaps may still break lines
    frag.write_text("#version 330 core\nlayout(location = 0)\n  out\n vec4 colour ;\nvoid main() {}\n")
    interface.check_output(frag)


def test_a_latin1_byte_in_a_shader_names_the_file_and_line(tmp_path):
    frag = tmp_path / "f.glsl"
    frag.write_bytes(b"#version 330 core\n// caf\xe9\nout vec4 c;\nvoid main() { c = vec4(1); }\n")
    for read in (program.assemble, interface.check_output):
        with pytest.raises(program.ShaderError) as err:
            read(frag)
        assert str(err.value) == f"{frag}:2: not UTF-8 text: byte 0xe9"


@pytest.mark.parametrize(
    "decl",
    [
        "uniform vec3 x[100000000];",
        "uniform float w[4097u];",
        "vec4 a[2][99999999999999999999];",
        "uniform vec3 h[0x7fffffff];",
    ],
)
def test_a_huge_array_in_a_shader_is_refused_before_the_driver(tmp_path, decl):
    """``uniform vec3 x[100000000];`` kept Mesa's linker busy for more than 10 minutes."""
    frag = tmp_path / "f.glsl"
    frag.write_text(f"#version 330 core\nout vec4 c;\n{decl}\nvoid main() {{ c = vec4(1); }}\n")
    with pytest.raises(program.ShaderError, match=rf"^{frag}:3: an array of \w+ elements, above"):
        program.assemble(frag)
    frag.write_text("#version 330 core\nout vec4 c;\nuniform vec3 x[4096];\nvoid main() {}\n")
    assert "x[4096]" in program.assemble(frag).text


def test_a_shader_over_the_size_limit_or_not_a_file_is_refused(tmp_path):
    big = tmp_path / "big.glsl"
    with open(big, "wb") as fh:
        fh.truncate(program.MAX_SHADER_BYTES + 1)
    with pytest.raises(program.ShaderError, match="larger than 1024 KB"):
        program.assemble(big)
    fifo = tmp_path / "fifo.glsl"
    os.mkfifo(fifo)
    with pytest.raises(program.ShaderError, match="not a regular file"):
        program.assemble(fifo)


EXAMPLES = __import__("pathlib").Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"


@pytest.mark.slow
def test_a_runaway_shader_link_is_stopped_in_its_child_process(tmp_path):
    """``#define HUGE_N 100000000`` then ``uniform vec3 huge[HUGE_N];`` (no literal size to check):
    Mesa's linker ran for over 10 minutes, deaf to signals; now it runs in a child process
    with a time and memory budget, and the render is one line, exit 2."""
    import shutil

    for name in ("ellipsoid.toml", "blinn_phong.vert", "blinn_phong.frag"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    frag = (tmp_path / "blinn_phong.frag").read_text()
    frag = frag.replace(
        "#version 330 core", "#version 330 core\n#define HUGE_N 100000000\nuniform vec3 huge[HUGE_N];", 1
    )
    frag = frag.replace(
        "color = vec4(clamp(result, 0.0, 1.0), 1.0);",
        "color = vec4(clamp(result + huge[int(gl_FragCoord.x)], 0.0, 1.0), 1.0);",
    )
    assert "huge[int(" in frag
    (tmp_path / "blinn_phong.frag").write_text(frag)
    # the link never ends; the budget (a core spinning in Mesa's linker until it is up) only has
    # to be longer than the child's start-up, a second or two on a loaded machine
    env = dict(os.environ, LIGHTCHECK_CACHE=str(tmp_path / "cache"), LIGHTCHECK_SHADER_BUDGET_S="4")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "lightcheck",
            "render",
            str(tmp_path / "ellipsoid.toml"),
            "--renderer",
            "glsl",
            "--resolution",
            "32x24",
            "--out",
            str(tmp_path / "o.png"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    if proc.returncode == 3:
        pytest.skip(f"no OpenGL here: {proc.stderr.strip()}")
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1, err
    assert "blinn_phong.frag" in err[0] and ("took more than 4 s" in err[0] or "driver failed" in err[0])
    assert not (tmp_path / "o.png").exists()
