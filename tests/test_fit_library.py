"""``lightcheck fit`` on library scenes that once failed (docs/fitting.md, "The library
sweep"): a glTF scene fits; ``ambient_sphere`` (no light, one material: its first gradient
crashed Dr.Jit) fits its ambient parameters and finds a known optimum again."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lightcheck import localmodel, reference, scenes
from lightcheck.cli import main
from lightcheck.runs import fit

SCENES = Path(__file__).resolve().parent.parent / "scenes"


def test_a_gltf_scene_fits_its_lights_and_holds_its_gltf_materials(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    assert (
        main(
            [
                "fit",
                str(SCENES / "copper_plastic.toml"),
                "--resolution",
                "32x24",
                "--rungs",
                "physical",
                "--iterations",
                "3",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    keys = set(out["rungs"][0]["parameters"])
    assert any(k.startswith("light.") for k in keys), keys
    assert not any(k.startswith("material.") for k in keys), keys  # both glTF: held


def ambient_sphere():
    return scenes.with_overrides(
        scenes.load(SCENES / "ambient_sphere.toml"), {"camera.resolution": [32, 24], "camera.spp": 16}
    )


def test_ambient_sphere_fit_is_exit_0_and_fits_only_what_reaches_the_image(capsys, tmp_path, monkeypatch):
    """Without lights, Kd reaches the image only through the albedo ambient (physical) and
    Ka only through the constant one (classic); neither rung lists the other's parameter."""
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    args = ["fit", str(SCENES / "ambient_sphere.toml"), "--resolution", "32x24", "--spp", "16"]
    assert main([*args, "--rungs", "physical,classic", "--iterations", "5", "--json"]) == 0
    rungs = {r["name"]: r for r in json.loads(capsys.readouterr().out)["rungs"]}
    assert set(rungs["physical"]["parameters"]) == {"material.clay.kd"}
    assert set(rungs["classic"]["parameters"]) == {"material.clay.ka"}
    assert all(r["stopped"] is None and r["iterations"] >= 1 for r in rungs.values())


@pytest.mark.parametrize("preset, kind, field", [("classic", "ka", "ka"), ("physical", "kd", "kd")])
def test_ambient_sphere_gradient_matches_finite_differences(preset, kind, field):
    """The root cause of the old crash: Ka*Ia without lights is one value for every pixel,
    and Dr.Jit's dr.if_stmt got its gradient wrong (x the hit count) or corrupted the heap."""
    scene = ambient_sphere()
    config = localmodel.PRESETS[preset]
    target = localmodel.Renderer(scene, config).render()
    wrong = scene.model_copy(
        update={"materials": {"clay": scene.materials["clay"].model_copy(update={field: (0.5, 0.3, 0.2)})}}
    )
    fitter = fit.Fitter(wrong, config, target)
    values = fitter.initial()
    _, grad = fitter.gradient(values)
    (key,) = grad
    assert key == f"material.clay.{kind}"
    base = np.array(values[key], np.float64).ravel()
    h = 1e-3
    for c in range(3):
        shifted = [base.copy(), base.copy()]
        shifted[0][c] += h
        shifted[1][c] -= h
        up, down = (float(fitter.loss({key: type(values[key])(*map(float, v))})[0]) for v in shifted)
        fd = (up - down) / (2 * h)
        assert abs(fd) > 1e-3 and grad[key][c] == pytest.approx(fd, rel=0.02), (c, grad[key], fd)


@pytest.mark.parametrize("rung, field", [("classic", "ka"), ("physical", "kd")])
def test_ambient_sphere_fits_back_a_perturbed_material(rung, field):
    """Known optimum: the sphere's own Kd (0.75, 0.45, 0.25; Ka is Kd where the file leaves
    it out). The reference of a convex Lambertian sphere under a uniform sky is Ia*Kd, so a
    perturbed Ka (classic) or Kd (physical) fitted to it comes back to within 2%."""
    scene = ambient_sphere()
    truth = scene.materials["clay"].kd
    ref = reference.Renderer(scene).render()
    wrong = scene.model_copy(
        update={"materials": {"clay": scene.materials["clay"].model_copy(update={field: (0.5, 0.3, 0.2)})}}
    )
    (result,) = fit.fit_rungs(wrong, ref, [rung], iterations=150, budget=120, hdr_flip=False)
    p = result.fit.parameters[f"material.clay.{field}"]
    assert p["given"] == [0.5, 0.3, 0.2]
    assert np.allclose(p["fitted"], truth, rtol=0.02), p
    assert not result.fit.kept_given and result.fit.loss_fitted < 0.2 * result.fit.loss_given
    assert result.fitted.headline.ssim > result.as_given.headline.ssim
