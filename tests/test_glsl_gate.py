"""A scene's own ``[glsl]`` shaders are under test wherever a gate exists: ``compare``'s exit
code, folder-mode and marker pytest, ``report --check``; each result names the renderer that
passed or failed, and ``--renderer local`` restricts a run to the local model.

The scene is docs/examples/glsl/ellipsoid.toml with its vertex shader swapped for
``model_matrix_normals.vert`` (normals through M: the lecture's "Normal Transformation Error"),
at 48x36: the local model passes its ``[expect]``, the GLSL render fails it.
"""

from __future__ import annotations

import json
import shutil
import textwrap
from pathlib import Path

import pytest

from lightcheck.cli import main
from test_pytest_plugin import project, run  # noqa: F401  (project: a fixture)

pytest_plugins = ("pytester",)

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"


def write_broken(folder: Path) -> Path:
    """The example scene and its shaders in ``folder``, the vertex shader the broken one."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("blinn_phong.frag", "model_matrix_normals.vert"):
        shutil.copyfile(EXAMPLES / name, folder / name)
    text = (EXAMPLES / "ellipsoid.toml").read_text()
    assert 'vertex = "blinn_phong.vert"' in text and "resolution = [96, 72]" in text
    text = text.replace('vertex = "blinn_phong.vert"', 'vertex = "model_matrix_normals.vert"')
    text = text.replace("resolution = [96, 72]", "resolution = [48, 36]")
    path = folder / "broken.toml"
    path.write_text(text)
    return path


@pytest.fixture
def broken(tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    return write_broken(tmp_path / "scenes")


# -- compare ------------------------------------------------------------------------------


def test_compare_fails_on_the_scenes_glsl_and_names_it(broken, capsys):
    rc = main(["compare", str(broken)])
    text = capsys.readouterr().out
    assert rc == 1, text
    assert "verdict    local: pass" in text and "verdict    glsl: FAIL" in text
    assert "model_matrix_normals.vert" in text


def test_compare_json_is_one_object_per_renderer(broken, capsys):
    assert main(["compare", str(broken), "--json"]) == 1
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(r["renderer"], r["passed"]) for r in rows] == [("local", True), ("glsl", False)]
    assert rows[1]["name"].endswith("[glsl]")
    assert rows[1]["metrics"]["ssim"] < 0.95  # the scene's [expect]
    assert rows[0]["reference"]["key"] == rows[1]["reference"]["key"]  # the same reference


def test_compare_renderer_local_restricts_to_the_local_model(broken, capsys):
    assert main(["compare", str(broken), "--renderer", "local"]) == 0
    text = capsys.readouterr().out
    assert "verdict    local: pass" in text and "glsl" not in text


def test_compare_writes_each_renderers_files(broken, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["compare", str(broken), "--out", str(out)]) == 1
    assert (out / "local.exr").is_file() and (out / "glsl" / "local.exr").is_file()


# -- pytest: the folder mode and the marker --------------------------------------------------


@pytest.mark.slow
def test_folder_mode_fails_on_the_glsl_render_naming_it(project):
    pytester = project
    folder = write_broken(pytester.path / "scenes").parent
    result = run(pytester, "--lightcheck-scenes", str(folder))
    result.assert_outcomes(failed=1)
    text = result.stdout.str()  # (fnmatch reads [glsl] as a character class: plain text here)
    failed, passed = (
        text.index("lightcheck broken.toml [glsl]: FAILED (renderer: glsl)"),
        text.index("lightcheck broken.toml: passed (renderer: local)"),
    )
    assert failed < text.index("ssim 0.6") < passed  # the failing renderer first, its figures
    assert "FAILED scenes/broken.toml::broken - lightcheck broken.toml [glsl]: FAILED" in text
    # the GLSL case's artefacts, beside (not over) the local model's folder
    assert (pytester.path / "lightcheck-results" / "scenes_broken-glsl" / "local.exr").is_file()


@pytest.mark.slow
def test_folder_mode_renderer_local_passes(project):
    pytester = project
    folder = write_broken(pytester.path / "scenes").parent
    result = run(pytester, "--lightcheck-scenes", str(folder), "--lightcheck-renderer", "local")
    result.assert_outcomes(passed=1)


def test_folder_mode_unknown_renderer_is_a_usage_error(project):
    pytester = project
    folder = write_broken(pytester.path / "scenes").parent
    result = run(pytester, "--lightcheck-scenes", str(folder), "--lightcheck-renderer", "raytracer")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*--lightcheck-renderer raytracer: unknown; known: local, glsl*"])


@pytest.mark.slow
def test_marker_fails_on_the_glsl_render_and_renderer_local_restricts(project):
    pytester = project
    write_broken(pytester.path)
    pytester.makepyfile(
        test_shaders=textwrap.dedent("""
        import pytest

        @pytest.mark.lightcheck(scene="broken.toml")
        def test_both():
            pass

        @pytest.mark.lightcheck(scene="broken.toml", renderer="local")
        def test_local_only():
            pass
    """)
    )
    result = run(pytester, "-v")
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*test_both FAILED*"])
    assert "lightcheck broken.toml [glsl]: FAILED (renderer: glsl)" in result.stdout.str()
    result.stdout.fnmatch_lines(["*test_local_only PASSED*"])


# -- report --check ---------------------------------------------------------------------------


@pytest.mark.slow
def test_report_check_fails_on_the_glsl_render(broken, tmp_path, capsys):
    args = ["report", str(broken), "--quiet", "--repeats", "1", "--resolution", "32x24", "--check"]
    assert main([*args, "--out", str(tmp_path / "report")]) == 1
    out = capsys.readouterr().out
    assert "FAIL  A student's Blinn-Phong shader on an ellipsoid (glsl)" in out
    data = json.loads((tmp_path / "report" / "report.json").read_text())
    scene = data["scenes"][0]
    assert scene["gate"] == {"local": "pass", "glsl": "fail"} and scene["status"] == "fail"
    assert data["summary"]["failed_renderers"] == {scene["title"]: ["glsl"]}
    page = (tmp_path / "report" / "index.html").read_text()
    assert "failed: glsl" in page
    # --renderer local: the local model only (no GLSL column, nothing of it gated)
    assert main([*args, "--renderer", "local", "--out", str(tmp_path / "local")]) == 0
    local = json.loads((tmp_path / "local" / "report.json").read_text())["scenes"][0]
    assert local["gate"] == {"local": "pass"} and "glsl" not in local
