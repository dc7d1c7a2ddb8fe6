"""Issue 25, item 12: a scene file reads only files under its own folder, unless --allow-outside.

Before, absolute mesh paths, ``../../..`` paths and a shader ``#include "/etc/passwd"``
were read: a scene from a student's upload could read the grader's files.
"""

from __future__ import annotations

import pytest

from lightcheck import scenes
from lightcheck.glsl import program
from lightcheck.scenes import limits
from test_absurd_inputs import BASE, refused, run

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

TRI = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def _mesh_scene(file: str) -> str:
    return BASE.replace('shape = "sphere"\ndetail = 8', f'shape = "mesh"\nfile = "{file}"')


@pytest.fixture
def upload(tmp_path):
    """``tmp_path/grader/secret.obj`` beside the student's ``tmp_path/upload/``."""
    (tmp_path / "grader").mkdir()
    (tmp_path / "grader" / "secret.obj").write_bytes(TRI)
    folder = tmp_path / "upload"
    folder.mkdir()
    (folder / "own.obj").write_bytes(TRI)
    return folder


@pytest.mark.parametrize(
    "file",
    ["../grader/secret.obj", "{abs}", "sub/../../grader/secret.obj", "../grader/missing.obj", "link.obj"],
)
def test_a_mesh_outside_the_scenes_folder_is_refused(upload, capsys, file):
    secret = upload.parent / "grader" / "secret.obj"
    (upload / "link.obj").symlink_to(secret)
    (upload / "sub").mkdir()
    refused(
        upload,
        capsys,
        _mesh_scene(file.format(abs=secret)),
        "objects[0].file",
        "outside the scene's folder",
        "--allow-outside",
    )
    # the user who means it
    path = upload / "s.toml"
    if "missing" not in file:
        assert run(["check", str(path), "--allow-outside"], capsys)[0] == 0
        assert run(["--allow-outside", "check", str(path)], capsys)[0] == 0
    assert not limits.outside_allowed()  # restored after the command


def test_a_mesh_inside_the_folder_and_the_librarys_stress_scenes_load(upload, capsys):
    (upload / "s.toml").write_text(_mesh_scene("own.obj"))
    assert run(["check", str(upload / "s.toml")], capsys)[0] == 0
    for name in ("degenerate.toml", "normal_through_zero.toml"):  # ../meshes/ inside the library
        assert scenes.load(scenes.LIBRARY_DIR / "stress" / name).objects[0].file
    # --set keeps the rule of the file it changes
    scene = scenes.load(upload / "s.toml")
    assert scenes.with_overrides(scene, {"camera.spp": 2}).camera.spp == 2


GLSL = """
[glsl]
vertex = "{vert}"
fragment = "f.frag"
"""


def test_shader_files_and_includes_follow_the_same_rule(upload, capsys, tmp_path):
    (upload / "f.frag").write_text('#version 330 core\n#include "/etc/passwd"\nout vec4 c;\nvoid main() {}\n')
    (upload.parent / "grader" / "v.vert").write_text("#version 330 core\nvoid main() {}\n")
    refused(
        upload,
        capsys,
        BASE + GLSL.format(vert="../grader/v.vert"),
        "glsl.vertex",
        "outside the scene's folder",
    )
    with pytest.raises(program.ShaderError, match=r"f.frag:2: #include \"/etc/passwd\": outside"):
        program.assemble(upload / "f.frag")
    (upload / "f.frag").write_text('#version 330 core\n#include "../grader/v.vert"\n')
    with pytest.raises(program.ShaderError, match="outside the shader's folder"):
        program.assemble(upload / "f.frag")
    with limits.allowing_outside():
        assert "void main" in program.assemble(upload / "f.frag").text
