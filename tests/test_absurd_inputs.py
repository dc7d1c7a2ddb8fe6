"""Absurd and hostile inputs of issue 9: one line naming file, key and rule (or limit), exit 2.

Nothing here may allocate what it asks for: each refusal comes before the
renderer starts (the tests would run out of memory or time otherwise).
"""

from __future__ import annotations

import errno
import os
import re
import stat
import tempfile
import time

import numpy as np
import pytest

from lightcheck import scenes
from lightcheck.cli import main
from lightcheck.scenes import limits, meshes

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

BASE = """
title = "absurd"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
resolution = [16, 12]
spp = 1
[materials.red]
kd = [0.5, 0.1, 0.1]
[[objects]]
shape = "sphere"
detail = 8
material = "red"
[[lights]]
type = "area"
position = [0.0, 4.0, 0.0]
radius = 0.5
"""
LIFT = "--allow-large"


def run(args, capsys) -> tuple[int, list[str]]:
    rc = main(args)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err.strip().splitlines()


def scene_file(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return path


def refused(tmp_path, capsys, text, *expect, command=("check",), extra=()):
    """``command`` on a scene from ``text``: exit 2, one line holding every string of ``expect``."""
    path = scene_file(tmp_path, text)
    start = time.perf_counter()
    rc, lines = run([*command, str(path), *extra], capsys)
    assert rc == 2 and len(lines) == 1, lines
    assert time.perf_counter() - start < 20, "refused only after working on it"
    for part in ("s.toml", *expect):
        assert part in lines[0], lines[0]
    assert len(lines[0]) <= 400
    return lines[0]


# -- size limits -------------------------------------------------------------------


@pytest.mark.parametrize(
    "old, new, key, limit",
    [
        ("[16, 12]", "[100000, 100000]", "camera.resolution", "16.8 M"),
        ("[16, 12]", "[1, 1000000000]", "camera.resolution", "16.8 M"),
        ("spp = 1", "spp = 1000000000", "camera.spp", "4096"),
        ("spp = 1", "spp = 4096\nresolution = [4096, 4096]", "camera", ""),
        ('material = "red"', 'material = "red"\n[reference]\nspp = 1000000000', "reference.spp", "4096"),
        ("detail = 8", "detail = 100000", "objects[0].detail", "4 M"),
    ],
)
def test_limits_refuse_before_allocating(tmp_path, capsys, old, new, key, limit):
    text = BASE.replace(old, new, 1)
    if new.startswith("spp = 4096\nresolution"):
        text = text.replace("resolution = [16, 12]\n", "", 1)
        key, limit = "camera.spp", "2^31"
    refused(tmp_path, capsys, text, key, limit, LIFT)  # one line naming file, key and limit
    for command in (["render"], ["render", "--renderer", "reference"]):
        assert run([*command, str(tmp_path / "s.toml")], capsys)[0] == 2


def test_plane_detail_and_many_objects_count_triangles(tmp_path, capsys):
    plane = BASE.replace('shape = "sphere"', 'shape = "plane"').replace("detail = 8", "detail = 100000")
    refused(tmp_path, capsys, plane, "objects[0].detail", "20 G triangles")
    many = BASE + "".join(
        '[[objects]]\nshape = "sphere"\ndetail = 1000\nmaterial = "red"\n' for _ in range(5)
    )
    refused(tmp_path, capsys, many, "objects:", "triangles", "4 M")


@pytest.mark.parametrize("shape", sorted(meshes.BUILTIN_SHAPES))
def test_triangle_count_is_what_the_builder_makes(shape):
    for detail in (None, 3, 4, 8, 33, 64):
        assert meshes.triangle_count(shape, detail) == len(meshes.builtin(shape, detail).faces)


def test_2000_point_lights(tmp_path, capsys):
    lights = "".join(f'[[lights]]\ntype = "point"\nposition = [{i * 0.01}, 3.0, 0.0]\n' for i in range(2000))
    refused(tmp_path, capsys, BASE + lights, "lights", "2001 lights", "64")


def test_spp_from_the_command_line(tmp_path, capsys):
    path = scene_file(tmp_path, BASE)
    for renderer in ("local", "reference"):
        rc, lines = run(["render", str(path), "--renderer", renderer, "--spp", "1000000000"], capsys)
        assert rc == 2 and len(lines) == 1 and "--spp" in lines[0] and "4096" in lines[0]
    rc, lines = run(["compare", str(path), "--spp", "1000000000"], capsys)
    assert rc == 2 and "4096" in lines[0]
    # spp = 1e9 is a float: refused as a type before any limit
    refused(tmp_path, capsys, BASE.replace("spp = 1", "spp = 1e9"), "camera.spp", "integer")


def test_a_1_gb_mesh_file_is_refused_from_its_size(tmp_path, capsys):
    mesh = tmp_path / "huge.ply"
    with open(mesh, "wb") as fh:
        fh.truncate(2**30)  # sparse: 1 GB on paper, nothing on disk
    text = BASE.replace('shape = "sphere"\ndetail = 8', 'shape = "mesh"\nfile = "huge.ply"')
    line = refused(tmp_path, capsys, text, "objects[0].file", "huge.ply", "1024 MB", "256 MB")
    assert line.startswith(f"{tmp_path / 's.toml'}:13:1: objects[0].file:")


def test_allow_large_lifts_the_limits(tmp_path, capsys, monkeypatch):
    lights = "".join(f'[[lights]]\ntype = "point"\nposition = [{i * 0.1}, 3.0, 0.0]\n' for i in range(65))
    path = scene_file(tmp_path, BASE + lights)
    assert run(["check", str(path)], capsys)[0] == 2
    assert run(["check", str(path), "--allow-large"], capsys)[0] == 0
    assert run(["--allow-large", "check", str(path)], capsys)[0] == 0
    assert not limits.lifted()  # restored after the command
    monkeypatch.setenv(limits.ENV, "1")
    assert run(["check", str(path)], capsys)[0] == 0
    monkeypatch.setenv(limits.ENV, "0")
    assert run(["check", str(path)], capsys)[0] == 2
    out = tmp_path / "lit.exr"
    assert run(["render", str(path), "--allow-large", "--out", str(out)], capsys)[0] == 0
    from lightcheck.store.storage import read_exr

    assert np.isfinite(read_exr(out)).all()


@pytest.mark.slow
def test_allowing_is_this_thread_only_and_never_the_environment(monkeypatch):
    """``--allow-large`` lifts the limits for its own block: not for a thread running beside it,
    not for a child process (the environment is left alone)."""
    import subprocess
    import sys
    import threading

    monkeypatch.delenv(limits.ENV, raising=False)
    inside, beside = threading.Event(), []
    done = threading.Event()

    def other():
        inside.wait(10)
        beside.append(limits.lifted())
        done.set()

    thread = threading.Thread(target=other)
    thread.start()
    with limits.allowing(True):
        assert limits.lifted() and limits.ENV not in os.environ
        child = subprocess.run(
            [sys.executable, "-c", "from lightcheck.scenes import limits; print(limits.lifted())"],
            capture_output=True,
            text=True,
            check=True,
        )
        assert child.stdout.strip() == "False"
        inside.set()
        assert done.wait(10)
        with limits.allowing(False):
            assert limits.lifted()  # allowing(False) leaves an outer lift alone
    thread.join()
    assert beside == [False] and not limits.lifted()


# -- ranges the renderers need ---------------------------------------------------------


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("fov = 30.0", "fov = 1e-320", "camera.fov"),
        ("radius = 0.5", "radius = 1e-320", "lights[0].radius"),
        ('material = "red"', 'material = "red"\n[effects]\nmax_depth = 1099511627776', "effects.max_depth"),
        ("fov = 30.0", 'fov = "32"', "camera.fov"),
        ("target = [0.0, 0.0, 0.0]", "target = [true, false, 0]", "camera.target[0]"),
        ('material = "red"', 'material = "red"\n[effects]\nshadows = "yes"', "effects.shadows"),
        ("detail = 8", "detail = 1000000.0", "objects[0].detail"),
        ("kd = [0.5, 0.1, 0.1]", "kd = [0.5, 0.1, nan]", "materials.red.kd[2]"),
        ("radius = 0.5", "radius = 0.5\ncolor = [1e300, 1.0, 1.0]", "lights[0].color"),
        ("eye = [0.0, 0.0, 5.0]", "eye = [0.0, 0.0, 1e31]", "camera.eye"),
        ('material = "red"', 'material = "red"\n[local]\nclamp = 1', "local.clamp"),
    ],
)
def test_values_a_renderer_cannot_take(tmp_path, capsys, old, new, key):
    assert old in BASE
    refused(tmp_path, capsys, BASE.replace(old, new, 1), key)


def test_every_error_of_a_file_on_its_line(tmp_path, capsys):
    text = BASE.replace("fov = 30.0", 'fov = "32"').replace("radius = 0.5", "radius = -1.0")
    line = refused(tmp_path, capsys, text, "camera.fov", "lights[0].radius")
    assert "; " in line


# -- files that break the parser -----------------------------------------------------------


def test_500_deep_nesting(tmp_path, capsys):
    refused(tmp_path, capsys, BASE + "x = " + "[" * 500 + "]" * 500 + "\n", "nested too deeply")


def test_5001_digit_integer_names_file_line_and_key(tmp_path, capsys):
    line = refused(tmp_path, capsys, BASE.replace("spp = 1", "spp = " + "7" * 5001), "spp", "digits")
    assert "line 8" in line


@pytest.mark.slow
def test_3_mb_values_give_short_lines(tmp_path, capsys):
    big = "a" * 3_000_000
    refused(
        tmp_path,
        capsys,
        BASE.replace('material = "red"', f'material = "{big}"'),
        "objects[0].material",
        "characters",
    )
    refused(tmp_path, capsys, BASE.replace('shape = "sphere"', f'shape = "{big}"'), "objects[0].shape")
    refused(tmp_path, capsys, BASE + f"[materials.{big}]\nkd = 5\n", "materials.aaaa")


def test_invalid_utf8_names_the_file_and_check_goes_on(tmp_path, capsys):
    bad = scene_file(tmp_path, BASE.encode().replace(b'"absurd"', b'"\xff\xfe"'), "bad.toml")
    also_bad = scene_file(tmp_path, BASE.replace("fov = 30.0", "fov = 300.0"), "also.toml")
    good = scene_file(tmp_path, BASE, "good.toml")
    rc, lines = run(["check", str(bad), str(good), str(also_bad)], capsys)
    assert rc == 2 and len(lines) == 2
    assert lines[0].startswith(f"{bad}: not UTF-8") and "line 2" in lines[0]
    assert lines[1].startswith(f"{also_bad}:6:1: camera.fov")


def test_a_device_or_folder_as_scene_file(tmp_path, capsys):
    rc, lines = run(["check", "/dev/zero", str(tmp_path)], capsys)
    assert rc == 2 and len(lines) == 2
    assert lines[0] == "/dev/zero: not a regular file"
    assert lines[1] == f"{tmp_path}: no scene files (*.toml) or assets (.gltf, .glb, .obj) in this folder"


# -- --set ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "assignment, expect",
    [
        ("camera.eye.1=2", None),
        ("lights.0.color.0=nan", "lights[0].color[0]"),
        ("title.x=1", "title is a value"),
        ("objects.99.material=x", "objects has 1 item(s), index 99"),
        ("objects.first.material=x", "by index"),
        ("camera..fov=3", "empty key part"),
        ("=3", "KEY=VALUE"),
        ("camera.fov=" + "[" * 600 + "]" * 600, "camera.fov"),
    ],
)
def test_set_cases(tmp_path, capsys, assignment, expect):
    path = scene_file(tmp_path, BASE)
    rc, lines = run(["render", str(path), "--set", assignment, "--out", str(tmp_path / "o.exr")], capsys)
    if expect is None:
        assert rc == 0
        return
    assert rc == 2 and len(lines) == 1 and expect in lines[0], lines


def test_override_messages_name_their_option(tmp_path, capsys):
    path = scene_file(tmp_path, BASE)
    rc, lines = run(["render", str(path), "--resolution", "100000x100000"], capsys)
    assert rc == 2 and "(--resolution)" in lines[0] and "(--set)" not in lines[0]
    rc, lines = run(["render", str(path), "--set", "camera.fov=500"], capsys)
    assert rc == 2 and "(--set)" in lines[0]


def test_list_index_overrides_change_the_scene():
    scene = scenes.loads(BASE, "s.toml")
    moved = scenes.with_overrides(scene, {"camera.eye.1": 2, "lights.0.color.0": 0.5})
    assert moved.camera.eye == (0.0, 2.0, 5.0) and moved.lights[0].color == (0.5, 1.0, 1.0)


# -- mesh files ------------------------------------------------------------------------------


def test_an_unreadable_mesh_names_scene_file_and_key(tmp_path, capsys):
    (tmp_path / "broken.obj").write_text("v 0 0 0\nf 1 2 3 4 5\nthis is not obj\n")
    path = scene_file(
        tmp_path, BASE.replace('shape = "sphere"\ndetail = 8', 'shape = "mesh"\nfile = "broken.obj"')
    )
    for renderer in ("local", "reference"):
        rc, lines = run(["render", str(path), "--renderer", renderer], capsys)
        assert rc == 2 and len(lines) == 1, lines
        assert re.match(rf"lightcheck: {re.escape(str(path))}:\d+:\d+: objects\[0\]\.file:", lines[0])
        assert "broken.obj" in lines[0]


# -- outputs ---------------------------------------------------------------------------------


def _refuse_writes_in(folder, monkeypatch):
    """A read-only folder; root writes into one anyway, so refuse as the kernel would for a user."""
    folder.chmod(0o555)
    if os.geteuid() == 0:
        real = tempfile.mkstemp

        def mkstemp(*args, dir=None, **kw):
            if dir is not None and os.path.abspath(dir) == str(folder):
                raise PermissionError(errno.EACCES, "Permission denied", str(dir))
            return real(*args, dir=dir, **kw)

        monkeypatch.setattr(tempfile, "mkstemp", mkstemp)


@pytest.mark.parametrize("case", ["read-only", "directory", "under-a-file", "proc"])
def test_bad_render_out_paths(tmp_path, capsys, monkeypatch, case):
    path = scene_file(tmp_path, BASE)
    if case == "read-only":
        folder = tmp_path / "ro"
        folder.mkdir()
        _refuse_writes_in(folder, monkeypatch)
        out = folder / "x.exr"
    elif case == "directory":
        out = tmp_path / "x.exr"
        out.mkdir()
    elif case == "under-a-file":
        out = path / "x.exr"
    else:
        out = "/proc/x.exr"
    try:
        rc, lines = run(["render", str(path), "--out", str(out)], capsys)
    finally:
        (tmp_path / "ro").exists() and (tmp_path / "ro").chmod(0o755)
    assert rc == 2 and len(lines) == 1 and lines[0].startswith(f"lightcheck: --out {out}:"), lines


@pytest.mark.parametrize("out", ["/proc/lightcheck-report", "/proc"])
def test_bad_report_out_paths(tmp_path, capsys, out):
    path = scene_file(tmp_path, BASE)
    rc, lines = run(["report", str(path), "--out", out, "--quiet"], capsys)
    assert rc == 2 and len(lines) == 1 and "--out" in lines[0], lines


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_outputs_honour_the_umask(tmp_path, capsys, umask):
    path = scene_file(tmp_path, BASE)
    old = os.umask(umask)
    try:
        for name in ("x.exr", "x.png"):
            assert run(["render", str(path), "--out", str(tmp_path / name)], capsys)[0] == 0
            assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o666 & ~umask
    finally:
        os.umask(old)
