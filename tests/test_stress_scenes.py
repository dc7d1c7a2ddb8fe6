"""Every scene of scenes/stress/ loads, and both renderers give finite, non-negative images.

At a reduced resolution (32 x 24, 1-2 samples): the hard cases are in the geometry,
the lights and the materials, not in the pixel count. The local model renders with
the file's own [local] table and with both presets; the reference with its planned
integrator (Mitsuba's ``direct`` for scenes with ambient light or area lights).

Where the reference simulates nothing the local model lacks (the ``physical`` preset,
Phong shading, no shadows, no ambient) the two must agree: the stress scenes' null test.
"""

from __future__ import annotations

import numpy as np
import pytest

from lightcheck import localmodel, reference, scenes
from lightcheck.cli import main
from lightcheck.localmodel.config import PRESETS
from stress_helpers import STRESS_SCENES, finite_nonnegative, reduced

IDS = [p.stem for p in STRESS_SCENES]

#: The catalogue of issue 6, each item with the scene(s) that stage it.
CATALOGUE = {
    "normal transform (1e6:1, 1e-7, 0, mirror)": ["huge_scale", "zero_scale", "mirror"],
    "shininess 0 .. 1e6": ["shininess_extremes"],
    "light on the shaded point": ["light_on_surface"],
    "L = -V, grazing N.L and N.V, back-facing shading normals": ["grazing"],
    "interpolated normal through zero": ["normal_through_zero"],
    "degenerate triangles": ["degenerate"],
    "camera inside an object": ["camera_inside"],
    "spot extremes": ["spot_extremes"],
    "lights at 1e-6 and 1e20": ["far_lights"],
    "scene offset by 1e5": ["offset_scene"],
    "colour 0, 1e6, kd + ks > 1": ["colour_extremes"],
    "shadow terminator": ["terminator"],
    "microfacet: roughness 0 and 1, metallic 0 and 1, ior 1, grazing, N.V <= 0, lights on the surface": [
        "microfacet"
    ],
}


def test_the_catalogue_has_its_scenes():
    names = set(IDS)
    for item, files in CATALOGUE.items():
        assert set(files) <= names, item
    assert names == {f for files in CATALOGUE.values() for f in files}


def test_check_accepts_every_stress_scene_and_reports_albedo_above_one(capsys):
    assert main(["check", *map(str, STRESS_SCENES)]) == 0
    out = capsys.readouterr()
    assert "warning" not in out.out  # warnings go to stderr, the verdict to stdout
    assert out.out.strip().endswith("OK")
    warnings = [line.split(":", 3)[3] for line in out.err.splitlines() if "warning" in line]
    assert warnings == [  # after the path, line and column
        " materials.hot: warning: kd + ks = 2 > 1, the surface can reflect more light than it receives",
        " materials.hot_blinn: warning: kd + ks = 2 > 1, the surface can reflect more light than it receives",
    ]
    assert out.out.splitlines()[-1] == f"{len(STRESS_SCENES)} scene file(s) OK"


@pytest.mark.parametrize("path", STRESS_SCENES, ids=IDS)
def test_local_model_is_finite(path):
    scene = reduced(scenes.load(path))
    for config in (None, PRESETS["classic"], PRESETS["physical"]):
        image = localmodel.Renderer(scene, config=config).render()
        assert finite_nonnegative(image), (path.name, config)
        assert image.max() > 0, path.name


@pytest.mark.parametrize("path", STRESS_SCENES, ids=IDS)
def test_reference_is_finite(path):
    scene = reduced(scenes.load(path))
    image = reference.Renderer(scene, spp=2).render()
    assert finite_nonnegative(image), path.name
    assert image.max() > 0, path.name


def test_cli_render_gives_finite_images(tmp_path):
    """``lightcheck render`` on a stress scene, both renderers, both presets."""
    import mitsuba as mi

    path = str(scenes.LIBRARY_DIR / "stress" / "light_on_surface.toml")
    for extra in ([], ["--preset", "physical"], ["--renderer", "reference"]):
        out = tmp_path / "x.exr"
        assert main(["render", path, "--out", str(out), "--resolution", "24x16", "--spp", "1", *extra]) == 0
        image = np.array(mi.Bitmap(str(out)))
        assert finite_nonnegative(image)


#: Scenes whose null test cannot hold sample by sample: a sphere flattened to zero (or
#: 1e-7) thickness has coincident front and back faces, and which one a ray reports is
#: Embree's choice (it even differs between its coherent and incoherent traversal);
#: the offset scene has its own test (test_stress_offset.py).
NO_NULL_TEST = {"zero_scale", "huge_scale", "offset_scene"}


@pytest.mark.parametrize(
    "path",
    [p for p in STRESS_SCENES if p.stem not in NO_NULL_TEST],
    ids=[p.stem for p in STRESS_SCENES if p.stem not in NO_NULL_TEST],
)
def test_null_test_on_the_stress_scenes(path):
    """physical preset, Phong shading, no shadows, no ambient: local == reference."""
    scene = scenes.load(path)
    overrides = {"ambient.color": [0.0, 0.0, 0.0], "effects.shadows": False}
    for i in range(len(scene.objects)):
        overrides[f"objects.{i}.shading"] = "phong"
    scene = reduced(scene, 40, 30, 1, **overrides)
    if any(light.type == "area" for light in scene.lights):
        pytest.skip("area lights are points in the local model")
    local = localmodel.Renderer(scene, config=PRESETS["physical"]).render()
    ref = reference.Renderer(scene).render()
    assert finite_nonnegative(local) and finite_nonnegative(ref)
    scale = max(float(ref.max()), 1e-6)
    err = np.abs(local - ref)
    # float rounding, except one or two spot-cone / highlight samples
    assert err.max() < 2e-3 * scale, (path.name, err.max(), scale)
    assert np.mean(err > 1e-5 * scale) < 0.01, path.name
