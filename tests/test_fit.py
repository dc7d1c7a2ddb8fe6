"""Fitting the classic model's parameters (lightcheck.fit, docs/fitting.md): known optima.

On a calibration scene the ``physical`` preset equals its reference to float rounding
(tests/test_null.py), so the reference's own parameters are a known optimum: perturb them
and the fit must find them again. Small frames (32x24, 1 spp) keep each fit a few seconds.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lightcheck import localmodel, reference, scenes
from lightcheck.cli import main
from lightcheck.runs import fit

ROOT = scenes.library("calibration/*.toml")[0].parent
PHYSICAL = localmodel.PRESETS["physical"]


def small(name: str):
    return scenes.with_overrides(scenes.load(ROOT / name), {"camera.resolution": [32, 24], "camera.spp": 1})


@pytest.fixture(scope="module")
def phong():
    scene = small("point_phong.toml")
    return scene, reference.Renderer(scene).render()


def perturbed_materials(scene):
    return scene.model_copy(
        update={
            "materials": {
                k: m.model_copy(
                    update={
                        "kd": tuple(c * 0.7 for c in m.kd),
                        "ks": tuple(c * 1.3 for c in m.ks),
                        "shininess": m.shininess * 2.0,
                    }
                )
                for k, m in scene.materials.items()
            }
        }
    )


def test_recovers_perturbed_kd_ks_and_shininess(phong):
    """Tolerance: K within 2e-3 (absolute), s within 0.5% (lights held: colour and K trade
    one for the other, so only one of them is identifiable at a time)."""
    scene, ref = phong
    result = fit.Fitter(perturbed_materials(scene), PHYSICAL, ref, free=("kd", "ks", "shininess")).run(
        iterations=400, budget=120
    )
    assert result.converged and result.stopped is None
    assert result.loss_fitted < 1e-6 < result.loss_given
    for name, m in scene.materials.items():
        p = result.parameters
        assert np.allclose(p[f"material.{name}.kd"]["fitted"], m.kd, atol=2e-3)
        assert np.allclose(p[f"material.{name}.ks"]["fitted"], m.ks, atol=2e-3)
        assert p[f"material.{name}.shininess"]["fitted"] == pytest.approx(m.shininess, rel=5e-3)
        assert p[f"material.{name}.shininess"]["given"] == 2 * m.shininess


def test_recovers_perturbed_light_colours():
    """A Blinn-Phong scene under a directional light: the colour within 0.5%."""
    scene = small("directional_blinn.toml")
    ref = reference.Renderer(scene).render()
    light = scene.lights[0]
    wrong = light.model_copy(update={"color": tuple(c * f for c, f in zip(light.color, (1.5, 0.6, 1.2)))})
    result = fit.Fitter(
        scene.model_copy(update={"lights": [wrong, *scene.lights[1:]]}), PHYSICAL, ref, free=("light",)
    ).run(iterations=300, budget=120)
    fitted = result.parameters["light.0.color"]["fitted"]
    assert np.allclose(fitted, light.color, rtol=5e-3)
    assert not np.allclose(result.parameters["light.0.color"]["given"], light.color, rtol=0.1)


@pytest.mark.parametrize("loss", fit.LOSSES)
def test_gradient_matches_finite_differences(phong, loss):
    scene, ref = phong
    fitter = fit.Fitter(perturbed_materials(scene), PHYSICAL, ref, loss=loss)
    values = fitter.initial()
    value, grad = fitter.gradient(values)
    h = 1e-3
    checked = 0
    for key, g in grad.items():
        base = np.array(values[key], np.float64).ravel()
        for c in range(len(base)):

            def at(delta):
                v = base.copy()
                v[c] += delta
                shifted = dict(values, **{key: type(values[key])(*(float(x) for x in v))})
                return float(fitter.loss(shifted)[0])

            fd = (at(h) - at(-h)) / (2 * h)
            assert g[c] == pytest.approx(fd, rel=0.02, abs=2e-4), (key, c)
            checked += abs(fd) > 1e-2
    assert checked >= 6, "the check must see gradients that are not 0"
    assert value > 0.01


def test_fit_is_deterministic(phong):
    scene, ref = phong
    start = perturbed_materials(scene)
    runs = [fit.Fitter(start, PHYSICAL, ref).run(iterations=15, budget=60) for _ in range(2)]
    assert runs[0].loss_history == runs[1].loss_history
    assert runs[0].parameters == runs[1].parameters
    assert runs[0].seed == fit.SEED


def test_at_the_optimum_the_given_values_are_kept(phong):
    scene, ref = phong
    result = fit.Fitter(scene, PHYSICAL, ref).run(iterations=5, budget=60)
    assert result.loss_fitted <= result.loss_given
    if result.kept_given:
        assert all(v["given"] == v["fitted"] for v in result.parameters.values())


def test_a_non_finite_gradient_stops_with_the_last_good_iterate(phong, monkeypatch):
    scene, ref = phong
    fitter = fit.Fitter(perturbed_materials(scene), PHYSICAL, ref, free=("kd",))
    loss, calls = fitter.loss, []

    def poisoned(values):
        calls.append(1)
        value = loss(values)
        return value * math.nan if len(calls) > 4 else value

    monkeypatch.setattr(fitter, "loss", poisoned)
    result = fitter.run(iterations=20, budget=60)
    assert result.iterations == 4 and len(result.loss_history) == 4
    assert "non-finite" in result.stopped and not result.converged
    assert all(math.isfinite(x) for v in result.parameters.values() for x in v["fitted"])
    assert result.loss_fitted < result.loss_given


def test_bad_bounds_and_kinds_are_refused(phong):
    scene, ref = phong
    with pytest.raises(fit.FitError, match="cannot be met"):
        fit.Fitter(scene, PHYSICAL, ref, bounds=fit.Bounds(s_min=10, s_max=5))
    with pytest.raises(fit.FitError, match="unknown kind"):
        fit.Fitter(scene, PHYSICAL, ref, free=("gloss",))
    with pytest.raises(fit.FitError, match="lies outside the bounds"):
        fit.Fitter(scene, PHYSICAL, ref, bounds=fit.Bounds(s_max=20))
    with pytest.raises(fit.FitError, match="nothing to fit"):  # Ka is not traced: physical
        fit.Fitter(scene, PHYSICAL, ref, free=("ka",)).run()
    with pytest.raises(fit.FitError, match="budget"):
        fit.Fitter(scene, PHYSICAL, ref).run(budget=0)


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "point_phong.toml"
    text = (ROOT / "point_phong.toml").read_text().replace("resolution = [128, 96]", "resolution = [32, 24]")
    path.write_text(text.replace("spp = 4", "spp = 1"))
    return path


def test_cli_json_per_rung_as_given_and_fitted(scene_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    assert (
        main(
            [
                "fit",
                str(scene_file),
                "--json",
                "--rungs",
                "classic",
                "--iterations",
                "20",
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 0
    )
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "00-classic-fitted.exr",
        "00-classic-fitted.png",
        "reference.exr",
    ]
    out = json.loads(capsys.readouterr().out)
    (rung,) = out["rungs"]
    assert rung["name"] == "classic" and out["scene"].startswith("Calibration")
    for part in ("as_given", "fitted"):
        assert set(rung[part]) == {"ssim", "flip", "hdr_flip", "energy"}
    # classic on a physical scene is mostly tuning: the fit recovers much of its cost
    assert rung["fitted"]["ssim"] > rung["as_given"]["ssim"] + 0.1
    assert rung["fitted"]["flip"] < rung["as_given"]["flip"]
    assert rung["tuning"]["ssim_error"] == pytest.approx(rung["fitted"]["ssim"] - rung["as_given"]["ssim"])
    assert rung["parameters"]["material.warm.shininess"]["given"] == 30.0
    assert 1 <= rung["iterations"] <= 20 and len(rung["loss_history"]) == rung["iterations"]


@pytest.mark.parametrize(
    "extra, says",
    [
        (["--budget", "0"], "--budget"),
        (["--iterations", "0"], "--iterations"),
        (["--max-shininess", "-1"], "cannot be met"),
        (["--rungs", "nonsense"], "no rung"),
        (["--params", "ka", "--rungs", "physical"], "nothing to fit"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(scene_file, tmp_path, capsys, monkeypatch, extra, says):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    assert main(["fit", str(scene_file), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err, err


def test_fits_are_cached_by_scene_rung_and_reference(phong, tmp_path, monkeypatch):
    scene, ref = phong
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path / "cache"))
    first = fit.cached_rung_fits(scene, ref, "ref-a", ["classic"], iterations=5)
    assert [d["cached"] for d in first] == [False] and first[0]["name"] == "classic"

    def no_fitting(*args, **kwargs):
        raise AssertionError("fitted again")

    monkeypatch.setattr(fit, "fit_rungs", no_fitting)
    again = fit.cached_rung_fits(scene, ref, "ref-a", ["classic"], iterations=5)
    assert again[0]["cached"] and again[0]["fitted"] == first[0]["fitted"]
    for other in (
        dict(reference_key="ref-b"),
        dict(reference_key="ref-a", iterations=6),
        dict(reference_key="ref-a", stopping=fit.Stopping(tolerance=1e-2)),
    ):
        key = other.pop("reference_key")
        with pytest.raises(AssertionError, match="fitted again"):
            fit.cached_rung_fits(scene, ref, key, ["classic"], **{"iterations": 5, **other})
    (next((tmp_path / "cache" / "fits").iterdir())).write_text("{damaged")
    with pytest.raises(AssertionError, match="fitted again"):  # damage is a miss
        fit.cached_rung_fits(scene, ref, "ref-a", ["classic"], iterations=5)


def test_lightcheck_cache_knows_the_fits_folder():
    from lightcheck.cli import cache

    assert fit.FOLDER in cache.FOLDERS


def test_each_fit_says_why_it_stopped(phong):
    """A step cap, a time cap and the stopping rule each say so; a looser rule converges
    in fewer steps than the strict one (both from the same start)."""
    scene, ref = phong
    start = perturbed_materials(scene)
    assert fit.Fitter(start, PHYSICAL, ref).run(iterations=3, budget=60).stop == "step cap"
    timed = fit.Fitter(start, PHYSICAL, ref).run(iterations=50, budget=1e-9)
    assert timed.stop == "time cap" and timed.iterations == 1 and fit.capped({"stop": timed.stop})
    loose = fit.Stopping(tolerance=1e-2, patience=3, decays=0)
    quick = fit.Fitter(start, PHYSICAL, ref).run(iterations=400, budget=120, stopping=loose)
    assert quick.stop == "converged" and quick.converged and not fit.capped({"stop": quick.stop})
    strict = fit.Fitter(start, PHYSICAL, ref).run(iterations=quick.iterations, budget=120)
    assert strict.stop == "step cap"  # the strict rule has not converged by then
