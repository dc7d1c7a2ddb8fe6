"""The pytest plugin (lightcheck/pytest_plugin.py), run as a user runs it: pytest in a subprocess.

Each test writes a small user project (tiny scenes, 32-48 px, few spp) with
``pytester`` and runs pytest on it in a fresh interpreter
(``runpytest_subprocess``: Mitsuba's variant and Dr.Jit's state are global,
and the plugin must load through its ``pytest11`` entry point, as installed).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import INNER_PYTEST, INNER_PYTEST_USER_PLUGINS

pytest_plugins = ("pytester",)

SPHERE = """\
title = "A clay sphere"
description = "One sphere under a point light."

[camera]
eye = [0.0, 0.4, 5.0]
target = [0.0, 0.0, 0.0]
fov = 32.0
resolution = [48, 36]
spp = 4

[ambient]
color = [0.0, 0.0, 0.0]

[materials.clay]
kd = [0.7, 0.4, 0.2]
ks = [0.3, 0.3, 0.3]
shininess = 20.0

[[objects]]
shape = "sphere"
material = "clay"

[[lights]]
type = "point"
position = [2.0, 3.0, 3.0]
color = [COLOR]

[effects]
shadows = false

[local]
preset = "physical"
{expect}
"""

# an area light: the reference is Monte Carlo (direct with MIS), the local model sees a point
AREA = """\
title = "A sphere under an area light"

[camera]
eye = [0.0, 0.4, 5.0]
target = [0.0, 0.0, 0.0]
fov = 32.0
resolution = [32, 24]
spp = 4

[materials.clay]
kd = [0.7, 0.4, 0.2]

[[objects]]
shape = "sphere"
detail = 24
material = "clay"

[[lights]]
type = "area"
position = [2.0, 2.5, 3.0]
radius = 0.8
color = [16.0, 16.0, 16.0]

[effects]
shadows = false

[local]
preset = "physical"

[reference]
spp = 1024

[expect]
ssim = 0.5
flip = 0.5
"""


def sphere(expect: str = "", color: str = "16.0, 15.2, 14.4") -> str:
    return SPHERE.replace("COLOR", color).format(expect=expect)


@pytest.fixture
def project(pytester, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(pytester.path / "cache"))
    return pytester


def run(pytester, *args):
    return pytester.runpytest_subprocess(*INNER_PYTEST, *args)


@pytest.mark.slow
def test_plugin_loads_from_its_entry_point_without_setting_a_variant(project):
    project.makepyfile(
        test_quiet="""
        import sys

        def test_nothing_rendered(pytestconfig):
            assert pytestconfig.pluginmanager.hasplugin("lightcheck")
            assert "mitsuba" not in sys.modules or sys.modules["mitsuba"].variant() is None
            assert "lightcheck.localmodel" not in sys.modules
            assert "numpy" not in sys.modules  # loading the plugin costs nothing (issue 24)
    """
    )
    # with every pytest plugin the environment installs (anyio's, xdist's ...), as a user runs it
    result = project.runpytest_subprocess(*INNER_PYTEST_USER_PLUGINS, "--help")
    result.stdout.fnmatch_lines(
        ["*--lightcheck-scenes=DIR*", "*--lightcheck-update*", "*--lightcheck-ztest*"]
    )
    project.runpytest_subprocess(*INNER_PYTEST_USER_PLUGINS).assert_outcomes(passed=1)


@pytest.mark.slow
def test_scene_folder_passing_and_failing_case(project):
    """A passing scene, a failing scene and an [expect]-less one (defaults), in one folder."""
    scenes = project.mkdir("myscenes")
    (scenes / "good.toml").write_text(sphere("[expect]\nssim = 0.99\nflip = 0.02\n"))
    (scenes / "strict.toml").write_text(
        sphere("[expect]\nssim = 0.99\nflip = 0.02\n").replace('preset = "physical"', 'preset = "classic"')
    )
    (scenes / "plain.toml").write_text(sphere())
    (scenes / "notes.toml").write_text('title = "not a scene: no camera, no objects"\n')
    result = run(project, "--lightcheck-scenes", "myscenes", "-rA", "--lightcheck-results", "out")
    result.assert_outcomes(passed=2, failed=1)
    out = result.stdout.str()
    # the failure message: each measured value next to its threshold
    result.stdout.fnmatch_lines(
        [
            "*lightcheck strict.toml: FAILED (renderer: local) (format 2, classic preset)",  # what the scene means
            "*ssim 0.* (expect >= 0.99): FAIL*",
            "*flip 0.* (expect <= 0.02): FAIL*",
            "*artefacts: *out*myscenes_strict*local.exr, reference.exr, diff.png, ssim.png, flip.png*",
        ]
    )
    assert "PASSED myscenes/good.toml::good" in out and "PASSED myscenes/plain.toml::plain" in out
    assert "notes.toml" not in out
    case = project.path / "out" / "myscenes_strict"
    for name in ("local.exr", "reference.exr", "diff.png", "ssim.png", "flip.png", "case.json"):
        assert (case / name).is_file(), name
    data = json.loads((case / "case.json").read_text())
    assert not data["passed"] and data["checks"][0]["metric"] == "ssim"
    assert (data["scene_format"], data["preset"]) == (2, "classic")
    # passing cases leave nothing behind; the HTML summary shows the failure only
    assert sorted(p.name for p in (project.path / "out").iterdir()) == [
        "myscenes_strict",
        "results.json",
        "summary",
    ]
    page = (project.path / "out" / "summary" / "index.html").read_text()
    assert "strict.toml" in page and "good.toml" not in page
    assert "summary of the failures" in out


@pytest.mark.slow
def test_defaults_apply_without_expect_and_can_be_configured(project):
    scenes = project.mkdir("s")
    (scenes / "plain.toml").write_text(sphere().replace('preset = "physical"', 'preset = "classic"'))
    result = run(project, "--lightcheck-scenes", "s")
    result.assert_outcomes(failed=1)  # classic is far from the physics: under the 0.90 default
    result.stdout.fnmatch_lines(["*ssim 0.* (expect >= 0.9): FAIL*", "*flip 0.* (expect <= 0.1): FAIL*"])
    project.makeini(
        "[pytest]\nlightcheck_default_ssim = 0.3\nlightcheck_default_flip = 0.95\n"
    )  # covered: FLIP 0.87
    run(project, "--lightcheck-scenes", "s").assert_outcomes(passed=1)


@pytest.mark.slow
def test_update_rewrites_the_goldens_of_failing_cases_only(project):
    scenes = project.mkdir("lighting")
    (scenes / "a.toml").write_text(sphere("[expect]\nssim = 0.99\n"))
    (scenes / "b.toml").write_text(sphere("[expect]\nssim = 0.99\n"))
    first = run(project, "--lightcheck-scenes", "lighting", "--lightcheck-update")
    first.assert_outcomes(passed=2)
    first.stdout.fnmatch_lines(
        [
            "*--lightcheck-update changed 4 golden file(s):*",
            "*a.reference.exr (missing): created*",
            "*a.golden.exr (missing): created*",
        ]
    )
    b_golden = (scenes / "b.golden.exr").read_bytes()
    b_ref = (scenes / "b.reference.exr").read_bytes()
    run(project, "--lightcheck-scenes", "lighting").assert_outcomes(passed=2)

    # the local model's output for a.toml changes (a brighter light; its reference follows)
    (scenes / "a.toml").write_text(sphere("[expect]\nssim = 0.99\n", color="20.0, 19.0, 18.0"))
    failing = run(project, "--lightcheck-scenes", "lighting")
    failing.assert_outcomes(passed=1, failed=1)
    failing.stdout.fnmatch_lines(
        [
            "*golden a.golden.exr: * pixels * max |diff| *: FAIL*",
            "*reference golden a.reference.exr is stale: the scene*",
        ]
    )
    updated = run(project, "--lightcheck-scenes", "lighting", "--lightcheck-update")
    updated.assert_outcomes(passed=2)
    updated.stdout.fnmatch_lines(
        [
            "*--lightcheck-update changed 2 golden file(s):*",
            "*a.reference.exr (stale): *% of pixels changed, max |diff| *",
            "*a.golden.exr (did not match): *% of pixels changed, max |diff| *",
        ]
    )
    assert "b.golden" not in updated.stdout.str()
    assert (scenes / "b.golden.exr").read_bytes() == b_golden  # untouched
    assert (scenes / "b.reference.exr").read_bytes() == b_ref
    run(project, "--lightcheck-scenes", "lighting").assert_outcomes(passed=2)


@pytest.mark.slow
def test_goldens_folder_and_threshold_failures_are_not_updated(project):
    scenes = project.mkdir("lighting")
    (scenes / "a.toml").write_text(
        sphere("[expect]\nssim = 1.0\nflip = 0.0\n").replace('preset = "physical"', 'preset = "classic"')
    )
    result = run(
        project, "--lightcheck-scenes", "lighting", "--lightcheck-goldens", "goldens", "--lightcheck-update"
    )
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(
        [
            "*rewrites goldens, not thresholds*",
            "*--lightcheck-update refused 1 golden file(s):*",
            "*goldens/a.golden.exr: not stored: the local render fails its "
            "thresholds (--lightcheck-update-failing stores it anyway)*",
        ]
    )
    assert (project.path / "goldens" / "a.reference.exr").is_file()  # the yardstick is stored
    assert not (project.path / "goldens" / "a.golden.exr").exists()
    forced = run(
        project,
        "--lightcheck-scenes",
        "lighting",
        "--lightcheck-goldens",
        "goldens",
        "--lightcheck-update",
        "--lightcheck-update-failing",
    )
    forced.assert_outcomes(failed=1)  # still failing its thresholds, but the golden is stored
    forced.stdout.fnmatch_lines(["*goldens/a.golden.exr (missing): created*"])
    assert (project.path / "goldens" / "a.golden.exr").is_file()
    assert not (scenes / "a.golden.exr").exists()


@pytest.mark.slow
def test_fixture_and_marker(project):
    # (not a folder named "scenes": it would shadow lightcheck's own ``scenes`` package
    # under an editable install; see docs/pytest-plugin.md)
    project.mkdir("lighting")
    (project.path / "lighting" / "ball.toml").write_text(sphere())
    project.makepyfile(
        test_user="""
        import numpy as np
        import pytest

        GREY = np.full((24, 32, 3), 0.4, np.float32)

        def test_arrays_pass(lightcheck_compare):
            case = lightcheck_compare(GREY, GREY * 1.01, ssim=0.95, flip=0.05)
            assert case.passed and case.metrics.ssim > 0.95

        def test_exr_paths_fail(lightcheck_compare, tmp_path):
            from lightcheck.storage import write_exr
            write_exr(tmp_path / "a.exr", GREY)
            write_exr(tmp_path / "b.exr", GREY * 0.25)
            lightcheck_compare(tmp_path / "a.exr", tmp_path / "b.exr", ssim=0.9, name="dark")

        def test_golden(lightcheck_compare):
            lightcheck_compare(GREY, golden="goldens/grey.exr")

        @pytest.mark.lightcheck(scene="lighting/ball.toml", ssim=0.99, flip=0.02)
        def test_marker_alone():
            pass

        @pytest.mark.lightcheck(scene="lighting/ball.toml")
        def test_marker_with_fixture(lightcheck_scene):
            case = lightcheck_scene()
            assert case.metrics.energy_ratio == pytest.approx(1.0, abs=1e-3)

        @pytest.mark.lightcheck(scene="lighting/ball.toml", ssim=0.99, config="classic")
        def test_marker_fails():
            pass

        def my_renderer(scene):  # a user's own renderer in place of lightcheck's local model
            from lightcheck import localmodel
            return localmodel.render(scene) * 0.5

        @pytest.mark.lightcheck(scene="lighting/ball.toml", local=my_renderer, ssim=0.3, flip=0.6)
        def test_own_renderer(lightcheck_scene):
            assert lightcheck_scene().metrics.energy_ratio == pytest.approx(0.5, abs=1e-3)
    """
    )
    result = run(project, "-rA")
    result.assert_outcomes(passed=4, failed=3)
    result.stdout.fnmatch_lines(
        [
            "*lightcheck dark: FAILED*",
            "*ssim 0.* (expect >= 0.9): FAIL*",
            "*no golden */goldens/grey.exr (run with --lightcheck-update to create it): FAIL*",
            "*lightcheck ball.toml: FAILED*",
            "*ssim 0.* (expect >= 0.99): FAIL*",
        ]
    )
    assert (
        project.path / "lightcheck-results" / "test_user.py_test_exr_paths_fail-dark" / "diff.png"
    ).is_file()
    created = run(project, "-k", "golden", "--lightcheck-update")
    created.assert_outcomes(passed=1)
    created.stdout.fnmatch_lines(["*goldens/grey.exr (missing): created*"])
    run(project, "-k", "golden").assert_outcomes(passed=1)


@pytest.mark.slow
def test_ztest_noisy_but_correct_passes_and_biased_fails(project):
    (project.path / "area.toml").write_text(AREA)
    project.makepyfile(
        test_mc="""
        import pytest
        from lightcheck.scenes import runtime

        runtime.init()
        from lightcheck import scenes
        from lightcheck import ztest

        SCENE = scenes.load("area.toml")
        MEAN, VARIANCE, N = ztest.moment_render(SCENE)   # the stored reference and its variance

        @pytest.mark.parametrize("spp, seed", [(4, 1), (16, 2)])
        def test_noisy_but_correct(lightcheck_compare, spp, seed):
            image, n = ztest.fresh_render(SCENE, spp, seed=seed)
            case = lightcheck_compare(image, MEAN, ztest=True, variance=VARIANCE, spp=n,
                                      reference_spp=N)
            # visibly noisy: pixels 20% and more off, where the biased image below is 30% off
            assert (abs(image - MEAN) / (MEAN + 0.01)).max() > 0.2

        def test_biased(lightcheck_compare):
            image, n = ztest.fresh_render(SCENE, 256, seed=3)
            lightcheck_compare(image * 1.3, MEAN, ztest=True, variance=VARIANCE, spp=n,
                               reference_spp=N, name="biased")
    """
    )
    result = run(project, "-rA")
    result.assert_outcomes(passed=2, failed=1)
    result.stdout.fnmatch_lines(
        ["*lightcheck biased: FAILED*", "*z-test *% of pixel channels pass (expect >= 99.75%*: FAIL*"]
    )
    assert (project.path / "lightcheck-results" / "test_mc.py_test_biased-biased" / "ztest.png").is_file()


@pytest.mark.slow
def test_ztest_mode_of_the_scene_folder(project):
    """--lightcheck-ztest: a fresh low-spp reference against the stored golden and its variance."""
    scenes = project.mkdir("mc")
    (scenes / "area.toml").write_text(AREA)
    first = run(project, "--lightcheck-scenes", "mc", "--lightcheck-ztest", "--lightcheck-update")
    first.assert_outcomes(passed=1)
    first.stdout.fnmatch_lines(["*area.variance.exr: written with the reference*"])
    ok = run(
        project, "--lightcheck-scenes", "mc", "--lightcheck-ztest", "-rA", "--lightcheck-ztest-spp", "256"
    )
    ok.assert_outcomes(passed=1)
    # a biased stored reference (as after a regression of the renderer that made it); written
    # in this process (a fresh interpreter for it cost a Mitsuba start-up)
    from lightcheck.store.storage import read_exr, write_exr

    write_exr(scenes / "area.reference.exr", read_exr(scenes / "area.reference.exr") * 1.3)
    bad = run(project, "--lightcheck-scenes", "mc", "--lightcheck-ztest", "--lightcheck-ztest-spp", "256")
    bad.assert_outcomes(failed=1)
    bad.stdout.fnmatch_lines(["*z-test *% of pixel channels pass (expect >= 99.75%*: FAIL*"])


def test_ztest_statistics_without_rendering():
    """Unbiased Gaussian noise passes at the documented level; a small bias fails."""
    from lightcheck.figures import ztest

    rng = np.random.default_rng(7)
    shape = (48, 64, 3)
    reference = np.full(shape, 0.3, np.float32)
    sigma_sample = 0.2  # per-sample standard deviation (linear RGB)
    spp = 64
    # the same noise in every RGB channel is the same relative noise in XYZ
    noise = rng.standard_normal(shape[:2] + (1,)).astype(np.float32) * sigma_sample / spp**0.5
    variance = np.full(
        shape, ztest.to_xyz(np.full((1, 1, 3), sigma_sample, np.float32))[0, 0] ** 2, np.float32
    )
    good = ztest.z_test(reference + noise, reference, variance, spp)
    assert good.passed and good.share_passed > 0.999
    biased = ztest.z_test(reference + noise + 0.15, reference, variance, spp)
    assert not biased.passed
    assert "FAIL" in biased.describe() and "pass" in good.describe()
    with pytest.raises(ValueError):
        ztest.z_test(reference, reference[:2], variance, spp)


# -- in other people's projects: xdist, keyed goldens, paths, typos --------------------------


@pytest.mark.slow
def test_under_xdist_the_controller_writes_the_summary_and_the_change_list(project):
    """-n 2: failures of both workers on one page and in the terminal summary; the update list."""
    scenes = project.mkdir("lighting")
    for name in ("good1", "good2"):
        (scenes / f"{name}.toml").write_text(sphere("[expect]\nssim = 0.9\n"))
    for name in ("bad1", "bad2"):
        (scenes / f"{name}.toml").write_text(
            sphere("[expect]\nssim = 0.99\nflip = 0.02\n").replace(
                'preset = "physical"', 'preset = "classic"'
            )
        )
    result = run(project, "-n", "2", "--lightcheck-scenes", "lighting", "--lightcheck-results", "out")
    result.assert_outcomes(passed=2, failed=2)
    out = result.stdout.str()
    assert "2 failing case(s)" in out, out
    result.stdout.fnmatch_lines(
        [
            "*lighting_bad1/  ssim 0.* (expect >= 0.99): FAIL*",
            "*lighting_bad2/  ssim 0.* (expect >= 0.99): FAIL*",
            "*summary of the failures: *out/summary/index.html*",
        ]
    )
    page = project.path / "out" / "summary" / "index.html"
    assert page.is_file()
    text = page.read_text()
    assert "lighting/bad1.toml::bad1" in text and "lighting/bad2.toml::bad2" in text
    assert "good1" not in text
    assert not list((project.path / "out").rglob(".lightcheck-case.pickle"))  # read and removed
    assert (project.path / "out" / "lighting_bad1" / "flip.png").is_file()

    updated = run(
        project,
        "-n",
        "2",
        "--lightcheck-scenes",
        "lighting",
        "--lightcheck-update",
        "--lightcheck-results",
        "out",
    )
    updated.assert_outcomes(passed=2, failed=2)
    updated.stdout.fnmatch_lines(
        [
            "*--lightcheck-update changed 6 golden file(s):*",  # 4 references
            "*good1.toml: *good1.golden.exr (missing): created*",
            "*--lightcheck-update refused 2 golden file(s):*",
            "*bad1.toml: *bad1.golden.exr: not stored*",
        ]
    )
    assert page.is_file()  # the failures are still on the page
    fixed = run(
        project, "-n", "2", "--lightcheck-scenes", "lighting", "-k", "good", "--lightcheck-results", "out"
    )
    fixed.assert_outcomes(passed=2)
    assert not page.exists()  # nothing fails: the last run's page is gone


GREY_RENDERER = """
import numpy as np
import pytest

def flat_grey(scene):  # a test renderer: the same grey everywhere
    w, h = scene.camera.resolution
    return np.full((h, w, 3), 0.2, np.float32)

@pytest.mark.lightcheck(scene="../lighting/ball.toml", name="mine", local=flat_grey,
                        ssim=0.0, flip=1.0)
def test_mine():
    pass

@pytest.mark.lightcheck(scene="../lighting/ball.toml", config="classic", ssim=0.0, flip=1.0)
def test_classic():
    pass

def test_golden_beside_the_test_file(lightcheck_compare):
    lightcheck_compare(np.full((8, 8, 3), 0.3, np.float32), golden="goldens/grey.exr")
"""


@pytest.mark.slow
def test_marker_goldens_never_collide_with_the_folder_modes(project):
    """The issue's scenario: a marker test with its own renderer and --lightcheck-update must not
    overwrite the folder mode's golden; --lightcheck-max-width keeps goldens of its own."""
    (project.mkdir("lighting") / "ball.toml").write_text(sphere("[expect]\nssim = 0.95\n"))
    (project.mkdir("checks") / "test_mine.py").write_text(GREY_RENDERER)
    first = run(project, "--lightcheck-scenes", "lighting", "--lightcheck-update")
    first.assert_outcomes(passed=4)
    lighting = project.path / "lighting"
    names = sorted(p.name for p in lighting.glob("*.exr"))
    assert names == [
        "ball.classic.golden.exr",
        "ball.golden.exr",
        "ball.mine.flat_grey.golden.exr",
        "ball.reference.exr",
    ], names
    # the fixture's golden= is relative to the test file, like the marker's scene=
    assert (project.path / "checks" / "goldens" / "grey.exr").is_file()
    assert not (project.path / "goldens").exists()
    folder_golden = (lighting / "ball.golden.exr").read_bytes()
    run(project, "--lightcheck-scenes", "lighting", "-n", "2").assert_outcomes(passed=4)
    assert (lighting / "ball.golden.exr").read_bytes() == folder_golden

    # a smaller CI run: goldens of its own size, the full-size ones untouched and still passing
    small = run(
        project,
        "--lightcheck-scenes",
        "lighting",
        "--lightcheck-max-width",
        "24",
        "--lightcheck-update",
        "-k",
        "ball",
    )
    small.assert_outcomes(passed=1)
    small.stdout.fnmatch_lines(
        ["*ball.24x18.reference.exr (missing): created*", "*ball.24x18.golden.exr (missing): created*"]
    )
    run(
        project, "--lightcheck-scenes", "lighting", "--lightcheck-max-width", "24", "-k", "ball"
    ).assert_outcomes(passed=1)
    assert (lighting / "ball.golden.exr").read_bytes() == folder_golden
    run(project, "--lightcheck-scenes", "lighting").assert_outcomes(passed=4)


@pytest.mark.slow
def test_a_golden_only_failure_shows_the_golden_and_its_difference(project):
    scenes = project.mkdir("lighting")
    (scenes / "ball.toml").write_text(sphere("[expect]\nssim = 0.5\nflip = 0.5\n"))
    run(project, "--lightcheck-scenes", "lighting", "--lightcheck-update").assert_outcomes(passed=1)
    # the local model's output changes a little (the light 10% brighter); the thresholds still hold
    from lightcheck.store.storage import read_exr, write_exr

    write_exr(scenes / "ball.golden.exr", read_exr(scenes / "ball.golden.exr") * 0.9)
    result = run(project, "--lightcheck-scenes", "lighting", "--lightcheck-results", "out")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(
        [
            "*ssim * pass*",
            "*golden ball.golden.exr: * FAIL*",
            "*artefacts: *golden.png, golden-diff.png, golden.exr*",
        ]
    )
    case = project.path / "out" / "lighting_ball"
    for name in ("golden.exr", "golden.png", "golden-diff.png", "local.exr", "diff.png"):
        assert (case / name).is_file(), name
    page = (project.path / "out" / "summary" / "index.html").read_text()
    assert "golden-diff.png" in page and "golden.png" in page


def test_a_scene_with_a_typo_is_a_failing_item_not_skipped(project):
    scenes = project.mkdir("lighting")
    (scenes / "camra.toml").write_text(sphere().replace("[camera]", "[camra]"))
    (scenes / "object.toml").write_text(sphere().replace("[[objects]]", "[[object]]"))
    (scenes / "notes.toml").write_text('title = "not a scene: no camera, no objects"\n')
    result = run(project, "--lightcheck-scenes", "lighting")
    result.assert_outcomes(failed=2)
    result.stdout.fnmatch_lines(
        [
            "*scene file refused: *camra.toml:*: camra: unknown key (did you mean 'camera'?)*",
            "*scene file refused: *object.toml:*: object: unknown key (did you mean 'objects'?)*",
        ]
    )
    assert "Traceback" not in result.stdout.str() and "notes.toml" not in result.stdout.str()


def test_a_variant_that_cannot_run_fails_the_item_in_one_line(project):
    (project.mkdir("lighting") / "ball.toml").write_text(sphere())
    result = run(project, "--lightcheck-scenes", "lighting", "--lightcheck-variant", "scalar_rgb")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(
        ["lightcheck: variant 'scalar_rgb': scalar variants are not supported *; use one of: llvm_ad_rgb*"]
    )
    assert "Traceback" not in result.stdout.str()


def test_folder_mode_collects_assets(project):
    """A .glb and an .obj naming an MTL in a scene folder are cases, as if imported; a bare .obj
    (a TOML scene's mesh, most likely) is not."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from asset_helpers import Doc, triangle

    folder = project.mkdir("assets")
    doc = Doc()
    p, n, f = triangle()
    doc.mesh({"POSITION": doc.accessor(p), "NORMAL": doc.accessor(n)})
    doc.node(mesh=0)
    doc.save(Path(folder) / "tri.glb", "glb")
    (folder / "m.mtl").write_text("newmtl a\nKd 0.5 0.5 0.5\n")
    (folder / "with_mtl.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    (folder / "bare.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    result = run(project, "--lightcheck-scenes", "assets", "--collect-only", "-q")
    out = result.stdout.str()
    assert "assets/tri.glb::tri" in out and "assets/with_mtl.obj::with_mtl" in out, out
    assert "bare.obj" not in out


@pytest.mark.slow
def test_every_case_in_the_results_file_junit_and_the_worst_margins(project):
    """Passing cases too: results.json has every case's figures and thresholds, JUnit XML has
    them as properties, the terminal summary the worst margins; an xfailed test's failing
    case is counted as xfailed, as pytest counts it, on the summary page too."""
    scenes = project.mkdir("lighting")
    (scenes / "good.toml").write_text(sphere("[expect]\nssim = 0.5\nflip = 0.5\n"))
    (scenes / "near.toml").write_text(sphere("[expect]\nssim = 0.9\n"))
    (project.path / "bad.toml").write_text(
        sphere("[expect]\nssim = 0.99\nflip = 0.02\n").replace('preset = "physical"', 'preset = "classic"')
    )
    project.makepyfile(
        test_known="""
        import pytest

        @pytest.mark.xfail(reason="the classic preset is known to miss")
        @pytest.mark.lightcheck(scene="bad.toml")
        def test_classic_misses():
            pass
    """
    )
    result = run(
        project, "--lightcheck-scenes", "lighting", "--lightcheck-results", "out", "--junitxml", "junit.xml"
    )
    result.assert_outcomes(passed=2, xfailed=1)
    data = json.loads((project.path / "out" / "results.json").read_text())
    by_id = {c["nodeid"]: c for c in data["cases"]}
    assert sorted(by_id) == [
        "lighting/good.toml::good",
        "lighting/near.toml::near",
        "test_known.py::test_classic_misses",
    ]
    assert data["counts"] == {"passed": 2, "xfailed": 1}
    good = by_id["lighting/good.toml::good"]
    assert good["passed"] and good["outcome"] == "passed"
    ssim = next(c for c in good["checks"] if c["metric"] == "ssim")
    assert ssim["value"] == pytest.approx(good["metrics"]["ssim"])
    assert ssim["margin"] == pytest.approx(ssim["value"] - 0.5) and ssim["threshold"] == 0.5
    bad = by_id["test_known.py::test_classic_misses"]
    assert not bad["passed"] and bad["outcome"] == "xfailed"
    # JUnit XML: each figure and its threshold as a property of its test case
    import xml.etree.ElementTree as ET

    cases = {
        tc.get("name"): {p.get("name"): p.get("value") for p in tc.iter("property")}
        for tc in ET.parse(project.path / "junit.xml").iter("testcase")
    }
    props = cases["good"]
    assert float(props["lightcheck.good.toml.ssim"]) == pytest.approx(ssim["value"], abs=1e-9)
    assert props["lightcheck.good.toml.ssim.threshold"] == ">=0.5"
    assert props["lightcheck.good.toml.passed"] == "True"
    assert cases["test_classic_misses"]["lightcheck.bad.toml.passed"] == "False"
    # the terminal summary: counts as pytest's, the worst margins first, though nothing failed
    out = result.stdout.str()
    assert "3 case(s): 2 passed, 1 xfailed" in out, out
    margins = [
        float(line.split()[0])
        for line in out.split("worst margins")[1].splitlines()[1:]
        if line.startswith("  ") and line.split()[0][:1] in "+-"
    ]
    assert margins == sorted(margins) and margins[0] < 0  # the xfailed case's miss first
    assert "0 failing case(s) and 1 of xfailed tests" in out
    page = (project.path / "out" / "summary" / "index.html").read_text()
    assert "1 xfailed comparison" in page and "failing comparison" not in page


@pytest.mark.slow
def test_results_file_under_xdist(project):
    """-n 2: the workers' case records reach the controller's results.json."""
    scenes = project.mkdir("lighting")
    for name in ("a", "b", "c"):
        (scenes / f"{name}.toml").write_text(sphere("[expect]\nssim = 0.5\n"))
    result = run(project, "-n", "2", "--lightcheck-scenes", "lighting", "--lightcheck-results", "out")
    result.assert_outcomes(passed=3)
    data = json.loads((project.path / "out" / "results.json").read_text())
    assert sorted(c["name"] for c in data["cases"]) == ["a.toml", "b.toml", "c.toml"]
    assert all(c["outcome"] == "passed" and c["checks"] for c in data["cases"])
    assert "3 case(s): 3 passed" in result.stdout.str()


@pytest.mark.slow
def test_thresholds_per_resolution_for_a_fast_lane(project):
    """--lightcheck-max-width renders smaller: an [expect.WxH] table states that size's
    thresholds; a scene without one fails there with a line saying which table to write."""
    scenes = project.mkdir("lighting")
    strict = "[expect]\nssim = 0.99\nflip = 0.02\n"

    def classic(text):
        return text.replace('preset = "physical"', 'preset = "classic"')

    (scenes / "sized.toml").write_text(classic(sphere(strict + "[expect.24x18]\nssim = 0.3\nflip = 0.9\n")))
    (scenes / "unsized.toml").write_text(classic(sphere(strict)))
    fast = run(
        project,
        "--lightcheck-scenes",
        "lighting",
        "--lightcheck-max-width",
        "24",
        "--lightcheck-results",
        "out",
    )
    fast.assert_outcomes(passed=1, failed=1)
    assert (
        "rendered at 24x18 (the file: 48x36); [expect] holds at the file's size: state "
        "this size's thresholds in [expect.24x18]"
    ) in fast.stdout.str()
    data = json.loads((project.path / "out" / "results.json").read_text())
    sized = next(c for c in data["cases"] if c["name"] == "sized.toml")
    assert sized["resolution"] == [24, 18] and sized["passed"]
    assert {c["metric"]: c["threshold"] for c in sized["checks"]} == {"ssim": 0.3, "flip": 0.9}
    # at the file's own size the [expect] table holds, and both fail it
    full = run(project, "--lightcheck-scenes", "lighting", "--lightcheck-results", "out")
    full.assert_outcomes(failed=2)
    assert "[expect.24x18]" not in full.stdout.str()


def test_a_size_table_is_checked_like_expect():
    from lightcheck import scenes

    text = sphere("[expect]\nssim = 0.9\n[expect.24x18]\nflip = 0.2\n")
    scene = scenes.loads(text, name="s.toml")
    assert scene.expected.ssim == 0.9 and scene.expected.flip is None  # at the file's 48x36
    small = scenes.with_overrides(scene, {"camera.resolution": [24, 18]})
    assert (small.expected.ssim, small.expected.flip) == (0.9, 0.2)  # ssim kept from [expect]
    with pytest.raises(scenes.SceneError, match=r"expect.*24x18.*flip"):
        scenes.loads(text.replace("flip = 0.2", "flip = 2.0"), name="s.toml")
    with pytest.raises(scenes.SceneError, match="24x"):
        scenes.loads(text.replace("[expect.24x18]", "[expect.24x]"), name="s.toml")
