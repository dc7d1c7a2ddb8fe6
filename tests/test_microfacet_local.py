"""The local model on ``gltf`` materials (localmodel/microfacet.py).

- the delta-light null test: physical equals the reference to float rounding (the calibration
  scenes, tests/test_null.py, cover every delta light type with gltf materials; here also the
  gathered-materials path of a scene with many materials);
- the ambient null test (tests/test_ambient_null.py runs the gltf calibration spheres) can fail:
  the Blinn-Phong mapping's ambient, or the tables without B, are rejected;
- the microfacet tables against an independent NumPy quadrature;
- ``microfacet = "blinn-phong"`` renders exactly the documented mapping;
- the loaders' mistake ``roughness_as_alpha`` changes only what it should.
"""

from __future__ import annotations

from dataclasses import replace

import mitsuba as mi
import numpy as np
import pytest

import microfacet_numpy
from lightcheck import localmodel, reference, scenes
from lightcheck.figures import metrics, ztest
from lightcheck.localmodel import microfacet
from lightcheck.localmodel import traced as traced_module
from local_helpers import physical

CALIBRATION = scenes.LIBRARY_DIR / "calibration"
AMBIENT_GLTF = sorted((CALIBRATION / "ambient").glob("gltf_*.toml"))


def test_calibration_covers_gltf():
    lights = set()
    for path in CALIBRATION.glob("*_gltf.toml"):
        scene = scenes.load(path)
        models = {scene.material_of(o).model for o in scene.objects}
        assert "gltf" in models and scene.local.preset == "physical"
        lights |= scene.light_types()
    assert lights == {"directional", "point", "spot"}
    ambient = {(m.metallic, m.roughness) for p in AMBIENT_GLTF for m in scenes.load(p).materials.values()}
    assert {0.0, 1.0} <= {m for m, _ in ambient} and {0.0, 1.0} <= {r for _, r in ambient}


def test_null_test_with_gathered_materials(monkeypatch):
    """More distinct materials than are selected as constants: each field is gathered."""
    monkeypatch.setattr(traced_module, "MAX_SELECTED_MATERIALS", 0)
    scene = scenes.load(CALIBRATION / "point_gltf.toml")
    renderer = localmodel.Renderer(scene)
    assert not renderer.frame.traced.materials_as_constants
    local = renderer.render()
    ref = reference.Renderer(scene).render()
    agree = metrics.agreement(local, ref, rtol=1e-4, atol=1e-6)
    assert agree["share_within"] >= 0.999, agree
    assert (ref.max(axis=-1) > 0.05).mean() > 0.1


@pytest.mark.parametrize("roughness", [0.35, 0.6, 1.0])
def test_tables_match_numpy_quadrature(roughness):
    """Ed, A, B against microfacet_numpy's midpoint rule over the hemisphere (a different
    parameterization), through the full albedo of a white metal and a white dielectric. (That
    grid resolves a lobe of roughness >= 0.3; the smoother ones are tested by the z-test.)"""
    alpha = scenes.schema.gltf_alpha(roughness)
    a_b, ed = microfacet.table(alpha), microfacet.diffuse_table()
    mus = np.linspace(0.0, 1.0, microfacet.MU_SAMPLES)
    for k in (20, 64, 128):
        metal = microfacet_numpy.albedo((1, 1, 1), 1.0, roughness, 1.5, mus[k], 700, 700)[0]
        diel = microfacet_numpy.albedo((1, 1, 1), 0.0, roughness, 1.5, mus[k], 700, 700)[0]
        assert abs(a_b[0][k] + a_b[1][k] - metal) < 2e-3, (k, a_b[:, k], metal)
        assert abs(0.96 * ed[k] + 0.04 * a_b[0][k] + a_b[1][k] - diel) < 2e-3, (k, diel)
    # alpha = 1: D = 1/pi, Vis = 0.5/(N.L + N.V): at normal view A + B = 1 - ln 2
    one = microfacet.table(1.0)
    assert abs(one[0][-1] + one[1][-1] - (1 - np.log(2))) < 2e-4


def _ambient_null(scene, renderer):
    mean, variance, taken = ztest.moment_render(scene, spp=256, seed=3)
    local = renderer.render()
    z = ztest.z_test(mean, local, variance, spp=taken, reference_spp=64)
    return z, metrics.energy_ratio(local, mean)


def test_ambient_null_test_can_fail():
    scene = scenes.load(CALIBRATION / "ambient" / "gltf_metal_r03.toml")
    z, energy = _ambient_null(scene, localmodel.Renderer(scene, spp=64))
    assert z.passed and abs(energy - 1) < 0.01, (z.describe(), energy)
    # the mapping's ambient Ia (Kd + Ks A_blinn(s)) is not the microfacet's
    mapped = localmodel.Renderer(scene, config=physical(microfacet="blinn-phong"), spp=64)
    z, energy = _ambient_null(scene, mapped)
    assert not z.passed or abs(energy - 1) > 0.01, (z.describe(), energy)
    # the tables without B (Fresnel's grazing term)
    renderer = localmodel.Renderer(scene, spp=64)
    t = np.array(renderer.frame.arrays.gltf_tables).reshape(-1, microfacet.MU_SAMPLES)
    t[2] = 0.0
    renderer.frame.arrays = replace(renderer.frame.arrays, gltf_tables=mi.Float(t.ravel()))
    z, energy = _ambient_null(scene, renderer)
    assert not z.passed and energy < 0.99, (z.describe(), energy)


def _by_hand(scene, roughness_as_alpha=False):
    """``scene`` with each gltf material replaced by the Blinn-Phong it maps to."""
    data = scene.model_dump(exclude_none=True)
    for name, m in scene.materials.items():
        if m.model == "gltf":
            c = m.classic(roughness_as_alpha)
            data["materials"][name] = {
                "model": "blinn-phong",
                "kd": list(c.kd),
                "ks": list(c.ks),
                "shininess": c.shininess,
                "ka": list(c.ka),
            }
    return scenes.from_dict(data)


@pytest.mark.parametrize("preset", ["classic", "physical"])
def test_blinn_phong_mapping_is_exactly_the_documented_one(preset):
    scene = scenes.load(CALIBRATION / "spot_gltf.toml")
    scene = scenes.with_overrides(scene, {"camera.resolution": [64, 48], "ambient.color": [0.1] * 3})
    config = replace(localmodel.PRESETS[preset], microfacet="blinn-phong")
    mapped = localmodel.Renderer(scene, config=config).render()
    hand = localmodel.Renderer(_by_hand(scene), config=config).render()
    np.testing.assert_array_equal(mapped, hand)
    assert mapped.max() > 0.05
    # and the gltf BRDF itself is something else
    own = localmodel.Renderer(scene, config=replace(config, microfacet="gltf")).render()
    assert np.abs(own - mapped).max() > 0.05


def test_roughness_as_alpha_mistake():
    scene = scenes.load(CALIBRATION / "point_gltf.toml")
    scene = scenes.with_overrides(scene, {"camera.resolution": [64, 48]})
    classic = localmodel.PRESETS["classic"]
    right = localmodel.Renderer(scene, config=classic).render()
    wrong = localmodel.Renderer(scene, config=replace(classic, roughness_as_alpha=True)).render()
    hand = localmodel.Renderer(_by_hand(scene, roughness_as_alpha=True), config=classic).render()
    np.testing.assert_array_equal(wrong, hand)
    assert np.abs(wrong - right).max() > 0.05
    # it acts on the mapping only: the gltf BRDF has no such mix-up
    own = localmodel.Renderer(scene, config=physical()).render()
    own_wrong = localmodel.Renderer(scene, config=physical(roughness_as_alpha=True)).render()
    np.testing.assert_array_equal(own, own_wrong)


def test_microfacet_rungs_on_the_ladders():
    from lightcheck.runs import ablate

    scene = scenes.with_overrides(
        scenes.load(CALIBRATION / "point_gltf.toml"),
        {"camera.resolution": [48, 36], "ambient.color": [0.2] * 3},
    )
    ref = reference.Renderer(scene).render()
    lad = ablate.ladder(scene, ref, repeats=1, hdr_flip=False, leftover=False)
    rungs = {r.name: r for r in lad.rungs}
    base = rungs["physical"].image
    names = ("Blinn-Phong lobe instead of GGX", "no Fresnel", "no masking", "Blinn-Phong mapping")
    for name in names:
        assert name in rungs, name
        assert np.isfinite(rungs[name].image).all()
        assert np.abs(rungs[name].image - base).max() > 1e-3, name  # each changes the image
        assert rungs[name].switch.as_dict()["formula"][0]  # its formula is data
    assert "roughness taken for alpha" in {r.name for r in lad.mistakes.rungs}
    # the Phong specular switch acts on the Blinn-Phong sphere only (gltf: its own BRDF)
    gltf_only = scenes.with_overrides(scene, {"objects.3.material": "copper"})
    only = ablate.ladder(gltf_only, ref, repeats=1, hdr_flip=False, mistakes=False, leftover=False)
    assert dict(only.left_out).get("classic specular") == "no specular material"
    # a scene without gltf materials leaves them out, saying why
    phong = scenes.with_overrides(
        scenes.load(CALIBRATION / "point_phong.toml"), {"camera.resolution": [32, 24]}
    )
    lad = ablate.ladder(phong, reference.Renderer(phong).render(), repeats=1, hdr_flip=False, leftover=False)
    left = dict(lad.left_out)
    assert all(left[name] == "no gltf material" for name in names)
    assert "roughness taken for alpha" in dict(lad.mistakes.left_out)


@pytest.mark.parametrize("variant", microfacet.VARIANTS + ("blinn-phong",))
def test_stress_scene_finite_under_every_variant(variant):
    """The microfacet stress scene (roughness 0 and 1, metallic 0 and 1, ior 1, grazing,
    N.V <= 0, lights on the surface) under each microfacet rung, with its ambient."""
    scene = scenes.load(scenes.LIBRARY_DIR / "stress" / "microfacet.toml")
    scene = scenes.with_overrides(scene, {"camera.resolution": [48, 30], "camera.spp": 1})
    for preset in ("physical", "classic"):
        config = replace(localmodel.PRESETS[preset], microfacet=variant)
        image = localmodel.Renderer(scene, config=config).render()
        assert np.isfinite(image).all() and image.min() >= 0 and image.max() > 0, (variant, preset)


def test_glsl_builtin_pbr_agrees_with_the_local_model():
    """The built-in shaders' glTF BRDF (lighting.glsl's gltf_direct) against the local model's
    physical preset on the matched sample grid (glsl_agreement), every delta light type, the
    Blinn-Phong sphere beside it; and the mapping under classic."""
    from lightcheck import glsl
    from testkit.glsl_agreement import agreement

    for light in ("point", "directional", "spot"):
        scene = scenes.with_overrides(
            scenes.load(CALIBRATION / f"{light}_gltf.toml"), {"camera.resolution": [64, 48]}
        )
        assert glsl.unsupported(scene) == []
        a = agreement(scene)
        assert a["interior"] * 64 * 48 >= 40
        assert a["median"] < 1e-6 and a["p99"] < 2e-4, (light, a["median"], a["p99"])
    # a one-term variant is not built in: said in one phrase
    variant = scenes.with_overrides(scene, {"local.microfacet": "gltf-no-fresnel"})
    assert any("microfacet" in p for p in glsl.unsupported(variant))


def test_random_gltf_materials_stay_finite_in_both_renderers():
    """Random base colours, metallic, roughness (0 and 1 included) and ior on the stress scene:
    both renderers finite and non-negative, and they agree where the reference is exact
    (no ambient, no shadows: the delta-light null test)."""
    rng = np.random.default_rng(20)
    base = scenes.load(scenes.LIBRARY_DIR / "stress" / "microfacet.toml")
    for trial in range(3):
        overrides = {
            "camera.resolution": [40, 24],
            "camera.spp": 1,
            "ambient.color": [0.0] * 3,
            "effects.shadows": False,
        }
        for name in base.materials:
            r = float(rng.choice([0.0, 1.0, rng.uniform()]))
            overrides[f"materials.{name}.roughness"] = r
            overrides[f"materials.{name}.metallic"] = float(rng.choice([0.0, 1.0, rng.uniform()]))
            overrides[f"materials.{name}.ior"] = float(rng.uniform(1.0, 3.0))
            overrides[f"materials.{name}.base_color"] = [float(x) for x in rng.uniform(0, 1, 3)]
        scene = scenes.with_overrides(base, overrides)
        local = localmodel.Renderer(scene, config=physical()).render()
        ref = reference.Renderer(scene).render()
        for image in (local, ref):
            assert np.isfinite(image).all() and image.min() >= 0
        err = np.abs(local - ref)
        # float rounding but for a few samples at the mirror spike (alpha 0.002: D = 7.8e4)
        assert np.mean(err > 1e-4 * max(float(ref.max()), 1e-6)) < 0.01, trial
