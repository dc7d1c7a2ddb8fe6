"""Users' own shaders: the student's Blinn-Phong example against the built-in shaders and the
Mitsuba reference (through the pytest plugin), a broken shader that fails the threshold, and
the interface's errors (one line each)."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from conftest import INNER_PYTEST
from lightcheck import glsl, scenes
from lightcheck.runs import regression

pytest_plugins = ("pytester",)

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples" / "glsl"
SCENE = EXAMPLES / "ellipsoid.toml"
VERTEX = EXAMPLES / "blinn_phong.vert"
FRAGMENT = EXAMPLES / "blinn_phong.frag"
BROKEN_VERTEX = EXAMPLES / "model_matrix_normals.vert"


def student(scene):
    """The scene's own [glsl] shaders (the student's Blinn-Phong)."""
    return glsl.Renderer(scene).render()


def test_scene_names_the_shaders():
    scene = scenes.load(SCENE)
    assert Path(scene.glsl.vertex) == VERTEX and Path(scene.glsl.fragment) == FRAGMENT
    assert "blinn_phong.vert" in glsl.Renderer(scene).describe()["shaders"]


def test_student_shader_equals_the_built_in_phong():
    scene = scenes.load(SCENE)
    mine = student(scene)
    built_in = glsl.Renderer(scene.model_copy(update={"glsl": None})).render()
    assert mine.max() > 0.3
    assert np.abs(mine - built_in).max() < 1e-5


@pytest.mark.lightcheck(scene=str(SCENE))
def test_student_shader_against_the_reference(lightcheck_scene):
    """The pytest plugin's marker with the user's shaders as the renderer under test; the
    thresholds are the scene's [expect]."""
    case = lightcheck_scene(local=student)
    assert case.metrics.ssim > 0.97


def test_normals_through_the_model_matrix_fail_the_threshold():
    broken = lambda scene: glsl.Renderer(scene, shaders=(BROKEN_VERTEX, FRAGMENT)).render()  # noqa: E731
    case = regression.scene_case(SCENE, local=broken)
    assert not case.passed
    failed = {c.metric for c in case.checks if not c.passed}
    assert "ssim" in failed or "flip" in failed, case.checks


# --- the interface's errors ---------------------------------------------------------------


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def renderer_for(tmp_path, fragment_text, vertex_text=None):
    scene = scenes.load(SCENE)
    vertex = VERTEX if vertex_text is None else write(tmp_path, "mine.vert", vertex_text)
    fragment = write(tmp_path, "mine.frag", fragment_text)
    return lambda: glsl.Renderer(scene, shaders=(vertex, fragment))


FRAG = FRAGMENT.read_text()


def one_line(err) -> str:
    text = str(err.value)
    assert "\n" not in text
    return text


def test_compile_error_names_file_and_line(tmp_path):
    text = FRAG.replace("vec3 n = normalize(N);", "vec3 n = normalise(N);")
    line = next(i for i, l in enumerate(text.splitlines(), 1) if "normalise" in l)
    with pytest.raises(glsl.ShaderError) as err:
        renderer_for(tmp_path, text)()
    msg = one_line(err)
    assert msg.startswith(f"{tmp_path / 'mine.frag'}:{line}: fragment shader:"), msg
    assert "normalise" in msg
    assert isinstance(err.value, scenes.SceneError)  # the CLI's exit 2


def test_compile_error_in_an_included_file(tmp_path):
    write(tmp_path, "helpers.glsl", "// helpers\nfloat half_of(float x) { return x / 2.0 }\n")
    text = FRAG.replace("out vec4 color;", 'out vec4 color;\n#include "helpers.glsl"')
    with pytest.raises(glsl.ShaderError) as err:
        renderer_for(tmp_path, text)()
    assert one_line(err).startswith(f"{tmp_path / 'helpers.glsl'}:2: fragment shader:")


def test_link_error_is_one_line(tmp_path):
    text = FRAG.replace("out vec4 color;", "out vec4 color;\nvec3 tone_map(vec3 c);").replace(
        "clamp(result, 0.0, 1.0)", "tone_map(result)"
    )
    with pytest.raises(glsl.ShaderError) as err:
        renderer_for(tmp_path, text)()
    assert "link error" in one_line(err) and "tone_map" in str(err.value)


def test_unknown_uniform_is_an_error_not_a_black_image(tmp_path):
    text = FRAG.replace("uniform vec3 eye;", "uniform vec3 eye_position;").replace(
        "normalize(eye - P)", "normalize(eye_position - P)"
    )
    with pytest.raises(glsl.ShaderError) as err:
        renderer_for(tmp_path, text)()
    msg = one_line(err)
    assert "`eye_position` is not one lightcheck sets" in msg and "did you mean `eye`" in msg


def test_uniform_of_the_wrong_type(tmp_path):
    text = FRAG.replace("uniform float material_shininess;", "uniform int material_shininess;")
    text = text.replace("material_shininess)", "float(material_shininess))")
    with pytest.raises(glsl.ShaderError) as err:
        renderer_for(tmp_path, text)()
    assert "`material_shininess` must be float" in one_line(err)


def test_shader_that_ignores_the_scene_lights(tmp_path):
    text = FRAG.replace(
        "result += blinn_phong(n, -directional_light_direction[i]",
        "result += 0.0 * blinn_phong(n, -directional_light_direction[i]",
    )
    text = text.replace("for (int i = 0; i < directional_light_count; i++)\n", "")
    text = text.replace(
        "result += 0.0 * blinn_phong(n, -directional_light_direction[i], v, directional_light_color[i]);", ""
    )
    with pytest.raises(glsl.ShaderError) as err:
        renderer_for(tmp_path, text)()
    assert "1 directional light(s) but the shaders read no `directional_light_*`" in one_line(err)


def test_light_array_too_small(tmp_path):
    scene = scenes.load(SCENE)
    two = scene.model_copy(update={"lights": [scene.lights[0], scene.lights[0]]})
    text = FRAG.replace("directional_light_direction[8]", "directional_light_direction[1]")
    fragment = write(tmp_path, "mine.frag", text)
    with pytest.raises(glsl.ShaderError) as err:
        glsl.Renderer(two, shaders=(VERTEX, fragment))
    assert "2 directional lights but the shaders read only 1" in one_line(err)


@pytest.mark.parametrize("outputs", ["", "out vec4 color;\nout vec4 extra;"])
def test_exactly_one_colour_output(tmp_path, outputs):
    text = FRAG.replace("out vec4 color;", outputs)
    if not outputs:
        text = text.replace("color = vec4(", "gl_FragDepth = 0.5; vec4 unused = vec4(")
    else:
        text = text.replace(
            "color = vec4(clamp(result, 0.0, 1.0), 1.0);",
            "color = vec4(clamp(result, 0.0, 1.0), 1.0); extra = color;",
        )
    with pytest.raises(glsl.ShaderError) as err:
        renderer_for(tmp_path, text)()
    assert "exactly one `out vec3` or `out vec4`" in one_line(err)


def test_vec3_output_works(tmp_path):
    text = FRAG.replace("out vec4 color;", "out vec3 color;").replace(
        "color = vec4(clamp(result, 0.0, 1.0), 1.0);", "color = clamp(result, 0.0, 1.0);"
    )
    image = renderer_for(tmp_path, text)().render()
    assert np.abs(image - student(scenes.load(SCENE))).max() < 1e-6


def test_scene_with_a_missing_shader_file(tmp_path):
    text = SCENE.read_text().replace('vertex = "blinn_phong.vert"', 'vertex = "nope.vert"')
    with pytest.raises(scenes.SceneError, match=r"glsl.vertex: no such file: nope.vert"):
        scenes.loads(text, name="ellipsoid.toml", base_dir=EXAMPLES)


def test_glsl_table_needs_both_stages():
    text = SCENE.read_text().replace('fragment = "blinn_phong.frag"\n', "")
    with pytest.raises(scenes.SceneError, match=r"glsl.fragment: required key is missing"):
        scenes.loads(text, name="ellipsoid.toml", base_dir=EXAMPLES)


def test_missing_driver_is_one_line_with_the_fix(monkeypatch):
    import moderngl

    from lightcheck.glsl import context
    from lightcheck.scenes.runtime import RuntimeSetupError

    def no_egl(*args, **kwargs):
        raise Exception("libEGL.so: cannot open shared object file")

    monkeypatch.setattr(context, "_contexts", threading.local())
    monkeypatch.setattr(moderngl, "create_standalone_context", no_egl)
    with pytest.raises(RuntimeSetupError) as err:
        glsl.check_context()
    msg = one_line(err)
    assert "libEGL.so" in msg and "apt-get install -y libegl1 libegl-mesa0" in msg


def test_the_docs_show_the_example_shaders():
    docs = (EXAMPLES.parent.parent / "glsl.md").read_text()
    for path in (VERTEX, FRAGMENT):
        assert path.read_text().strip() in docs, f"docs/glsl.md is out of date with {path.name}"


def docs_pytest_example() -> str:
    """The pytest example of docs/glsl.md (the python block after "Under pytest")."""
    docs = (EXAMPLES.parent.parent / "glsl.md").read_text()
    after = docs.split("Under pytest", 1)[1]
    return after.split("```python\n", 1)[1].split("```", 1)[0]


@pytest.mark.slow
def test_the_docs_pytest_example_runs_in_a_user_project(pytester, monkeypatch):
    """A user's project: the scene and the shaders beside the docs' test file, pytest run in a
    fresh interpreter with the plugin from its entry point. The same test with the broken
    vertex shader (normals through the model matrix) fails with the measured values."""
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(pytester.path / "cache"))
    project = pytester.mkdir("tests")
    for name in ("ellipsoid.toml", "blinn_phong.vert", "blinn_phong.frag", "model_matrix_normals.vert"):
        (project / name).write_text((EXAMPLES / name).read_text())
    (project / "broken.toml").write_text(
        SCENE.read_text().replace('"blinn_phong.vert"', '"model_matrix_normals.vert"')
    )
    example = docs_pytest_example()
    assert '@pytest.mark.lightcheck(scene="ellipsoid.toml")' in example
    (project / "test_my_shaders.py").write_text(example)
    (project / "test_broken_shaders.py").write_text(example.replace("ellipsoid.toml", "broken.toml"))
    result = pytester.runpytest_subprocess(*INNER_PYTEST, "-q", str(project), "--lightcheck-max-width", "48")
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*test_broken_shaders.py*", "*ssim 0.*(expect >= 0.95)*"])
