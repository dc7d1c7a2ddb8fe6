"""GLSL through the command line: ``compare --renderer glsl`` (figures, thresholds, exit codes,
--json, --out), the report's GLSL column, a shader compile error (exit 2, one line) and a missing
driver (exit 3, one line with the fix, nothing written), all through ``lightcheck.cli.main``."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import pytest

from lightcheck.cli import main
from lightcheck.store import storage

pytestmark = pytest.mark.usefixtures("address_space")  # issue 25: under 4 GB of address space

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"
SCENE = EXAMPLES / "ellipsoid.toml"
SMALL = ["--resolution", "48x36"]


def scene_with_shaders(folder: Path, vertex: Path, fragment: Path, name="mine.toml") -> Path:
    """The example scene, its [glsl] table pointing at ``vertex`` and ``fragment`` (copied into
    ``folder`` where they lie outside it: a scene reads only files under its folder)."""
    import shutil

    vertex, fragment = (
        p if p.parent == folder else Path(shutil.copy(p, folder / p.name)) for p in (vertex, fragment)
    )
    text = SCENE.read_text().replace('vertex = "blinn_phong.vert"', f'vertex = "{vertex}"')
    text = text.replace('fragment = "blinn_phong.frag"', f'fragment = "{fragment}"')
    path = folder / name
    path.write_text(text)
    return path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# -- compare --renderer glsl ------------------------------------------------------------


def test_compare_glsl_passes_with_the_students_shaders(tmp_path, cache, capsys):
    out = tmp_path / "out"
    rc = main(["compare", str(SCENE), "--renderer", "glsl", *SMALL, "--json", "--out", str(out)])
    result = json.loads(capsys.readouterr().out)
    assert rc == 0, result["lines"]
    assert result["local"]["renderer"] == "glsl"
    assert "blinn_phong.frag" in result["local"]["shaders"]
    assert result["local"]["warm_ms"] > 0 and result["local"]["cold_ms"] > 0
    assert result["resolution"] == [48, 36]
    assert [c["metric"] for c in result["checks"]] == ["ssim", "flip"]
    assert result["metrics"]["ssim"] > 0.97 and result["passed"]
    for name in storage.ARTEFACTS:
        assert (out / name).is_file(), name
    # the text form names the renderer and its times
    assert main(["compare", str(SCENE), "--renderer", "glsl", *SMALL]) == 0
    text = capsys.readouterr().out
    assert "\nglsl       cold" in text and "set-up" in text and "ssim" in text


def test_compare_glsl_fails_the_threshold_with_normals_through_the_model_matrix(tmp_path, cache, capsys):
    broken = scene_with_shaders(
        tmp_path, EXAMPLES / "model_matrix_normals.vert", EXAMPLES / "blinn_phong.frag"
    )
    rc = main(["compare", str(broken), "--renderer", "glsl", *SMALL])
    text = capsys.readouterr().out
    assert rc == 1, text
    assert "FAIL" in text or "fail" in text


def test_compare_default_checks_the_local_model_first(tmp_path, cache, capsys):
    """A scene with a [glsl] table is checked with both (tests/test_glsl_gate.py): the local
    model's object first, then the GLSL one."""
    assert main(["compare", str(SCENE), *SMALL, "--json"]) == 0
    local, mine = (json.loads(line) for line in capsys.readouterr().out.splitlines())
    assert "gl_renderer" not in local["local"] and local["renderer"] == "local"
    assert mine["renderer"] == "glsl" and "blinn_phong.frag" in mine["local"]["shaders"]


# -- a shader that does not compile: exit 2, one line ------------------------------------


@pytest.mark.parametrize("command", ["render", "compare"])
def test_compile_error_is_one_line_exit_2(tmp_path, cache, capsys, command):
    text = (
        (EXAMPLES / "blinn_phong.frag")
        .read_text()
        .replace("vec3 n = normalize(N);", "vec3 n = normalise(N);")
    )
    line = next(i for i, row in enumerate(text.splitlines(), 1) if "normalise" in row)
    fragment = tmp_path / "typo.frag"
    fragment.write_text(text)
    scene = scene_with_shaders(tmp_path, EXAMPLES / "blinn_phong.vert", fragment)
    out = tmp_path / "x.png"
    extra = ["--out", str(out)] if command == "render" else []
    assert main([command, str(scene), "--renderer", "glsl", *SMALL, *extra]) == 2
    err = one_line(capsys.readouterr().err)
    assert err.startswith(f"lightcheck: {fragment}:{line}: fragment shader:"), err
    assert "normalise" in err
    assert not out.exists()


# -- no OpenGL driver: exit 3, one line with the fix, before anything renders ------------


@pytest.fixture
def no_egl(monkeypatch):
    """The EGL context cannot be created (as on a machine without libEGL / Mesa)."""
    import moderngl

    from lightcheck.glsl import context

    def fail(*args, **kwargs):
        raise Exception("libEGL.so.1: cannot open shared object file: No such file or directory")

    monkeypatch.setattr(context, "_contexts", threading.local())  # this thread's context is made again
    monkeypatch.setattr(moderngl, "create_standalone_context", fail)


@pytest.mark.parametrize(
    "argv",
    [
        ["render", "{scene}", "--renderer", "glsl", "--out", "{out}/x.png"],
        ["compare", "{scene}", "--renderer", "glsl", "--out", "{out}/cmp"],
        ["report", "{scene}", "--out", "{out}/report"],  # a [glsl] table
        ["report", "{plain}", "--renderer", "glsl", "--out", "{out}/report"],
    ],
    ids=["render", "compare", "report-glsl-table", "report-renderer-glsl"],
)
def test_missing_driver_exit_3(tmp_path, cache, capsys, no_egl, argv):
    plain = Path(__file__).resolve().parent.parent / "scenes" / "spot_pawns.toml"
    out = tmp_path / "outputs"
    args = [a.format(scene=SCENE, plain=plain, out=out) for a in argv]
    assert main([*args, *SMALL, "--quiet"] if args[0] == "report" else [*args, *SMALL]) == 3
    err = one_line(capsys.readouterr().err)
    assert "libEGL.so.1" in err
    assert "apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri libgles2" in err
    assert not out.exists() or not any(out.rglob("*")), list(out.rglob("*"))
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").rglob("*.exr"))


def test_local_commands_do_not_need_the_driver(tmp_path, cache, capsys, no_egl):
    out = tmp_path / "x.png"
    assert main(["render", str(SCENE), *SMALL, "--out", str(out)]) == 0
    assert out.is_file()


# -- the report's GLSL column ----------------------------------------------------------------


@pytest.fixture(scope="module")
def glsl_report(tmp_path_factory):
    """One tiny report: the example scene (a [glsl] table) and a library scene with
    ``--renderer glsl`` off, so only the first card has the column."""
    import os

    root = tmp_path_factory.mktemp("glsl_report")
    old = os.environ.get("LIGHTCHECK_CACHE")
    os.environ["LIGHTCHECK_CACHE"] = str(root / "cache")
    plain = Path(__file__).resolve().parent.parent / "scenes" / "calibration" / "directional_phong.toml"
    try:
        rc = main(
            [
                "report",
                str(SCENE),
                str(plain),
                "--out",
                str(root / "report"),
                "--quiet",
                "--resolution",
                "32x24",
                "--repeats",
                "1",
            ]
        )
    finally:
        if old is None:
            os.environ.pop("LIGHTCHECK_CACHE")
        else:
            os.environ["LIGHTCHECK_CACHE"] = old
    assert rc == 0
    out = root / "report"
    return {
        "out": out,
        "json": json.loads((out / "report.json").read_text()),
        "page": (out / "index.html").read_text(),
    }


def test_report_glsl_column_where_the_scene_asks(glsl_report):
    first, second = glsl_report["json"]["scenes"]
    assert "glsl" in first and "glsl" not in second
    g = first["glsl"]
    assert g["local"]["renderer"] == "glsl" and "blinn_phong.frag" in g["local"]["shaders"]
    assert g["local"]["warm_ms"] > 0 and "setup_ms" in g["local"]
    assert g["reference"]["key"] == first["comparison"]["reference"]["key"]  # the same reference
    assert 0 < g["metrics"]["ssim"] <= 1 and [c["metric"] for c in g["checks"]] == ["ssim", "flip"]
    assert first["timing_ms"]["glsl_ms"] > 0


def test_report_glsl_column_on_the_card(glsl_report):
    page, out = glsl_report["page"], glsl_report["out"]
    card = page.split('id="ellipsoid"')[1].split("</article>")[0]
    other = page.split('id="directional-phong"')[1].split("</article>")[0]
    assert '<th class="num glsl">GLSL<br><small>covered pixels</small></th>' in card
    assert "GLSL time" in card
    assert "ctx.finish()" in card
    ssim = glsl_report["json"]["scenes"][0]["glsl"]["metrics"]["ssim"]
    assert f'<td class="num glsl">{ssim:.4f}</td>' in card
    # the GLSL image: a thumbnail that opens in the card's viewer, files beside the card's
    assert 'data-viewer="viewer-ellipsoid"' in card and 'data-name="GLSL"' in card
    assert (out / "scenes" / "ellipsoid" / "glsl-glsl.png").is_file()
    assert (out / "scenes" / "ellipsoid" / "glsl-glsl.hdr.js").is_file()
    assert "GLSL" not in other
