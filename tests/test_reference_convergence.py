"""Monte Carlo references converged by measurement: passes until two independent halves agree."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lightcheck import reference, scenes
from lightcheck.reference import converge
from lightcheck.scenes import imaging

SCENE = """
title = "a sphere on a plane"
[camera]
eye = [0.0, 1.5, 4.0]
target = [0.0, 0.4, 0.0]
fov = 40.0
resolution = [64, 48]
spp = 4
[materials.white]
kd = [0.7, 0.7, 0.7]
[materials.shiny]
kd = [0.5, 0.3, 0.2]
ks = [0.3, 0.3, 0.3]
shininess = 20.0
[[objects]]
shape = "sphere"
detail = 24
material = "shiny"
translate = [0.0, 0.5, 0.0]
scale = [0.5, 0.5, 0.5]
"""

FLOOR = """
[[objects]]
shape = "plane"
material = "white"
scale = [2.0, 1.0, 2.0]
"""

POINT = '[[lights]]\ntype = "point"\nposition = [1.0, 2.5, 1.5]\ncolor = [3.0, 3.0, 3.0]\n'
AMBIENT = "[ambient]\ncolor = [0.3, 0.3, 0.3]\n"
CORNELL = scenes.LIBRARY_DIR / "cornell_box.toml"


def scene_with(*parts: str):
    return scenes.loads(SCENE + "".join(parts), "convergence.toml")


@pytest.fixture
def tmp_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path))
    return tmp_path / "reference"


def test_easy_scene_stops_early(tmp_cache):
    scene = scene_with(FLOOR, AMBIENT)
    budget = converge.Budget(first_spp=16, max_spp=8192)
    image, meta = reference.render_cached(scene, budget=budget)
    noise = meta["noise"]
    assert meta["converge"] and meta["integrator"] == "direct"
    assert not noise["capped"] and noise["reason"].startswith("converged")
    assert noise["ssim_error"] <= converge.TARGET
    assert noise["spp"] == meta["spp"] < budget.max_spp // 4
    assert noise["passes"] == 2 * len(noise["history"])
    # the figure is what it says: the halves of its own spp agree
    assert noise["history"][-1] == [noise["spp"], round(noise["ssim_error"], 6)]
    assert np.isfinite(image).all() and image.shape == (48, 64, 3)


def test_local_error_loosens_the_target():
    budget = converge.Budget()
    assert budget.target_for(None) == converge.TARGET
    assert budget.target_for(0.005) == converge.TARGET  # a tenth is below the target
    assert budget.target_for(0.3) == pytest.approx(0.03)
    r = reference.Renderer(scene_with(FLOOR, AMBIENT))
    _, strict = converge.converge(r, converge.Budget(first_spp=4))
    _, loose = converge.converge(r, converge.Budget(first_spp=4), local_error=0.2)
    assert loose.target == pytest.approx(0.02) and loose.ssim_error <= 0.02
    assert loose.spp < strict.spp and loose.local_error == 0.2 and strict.local_error is None


def test_local_error_may_be_measured_on_the_estimate(tmp_cache):
    """A callable local_error is evaluated on the reference as it converges (no reference first)."""
    from lightcheck import localmodel

    scene = scene_with(FLOOR, AMBIENT)
    local = localmodel.Renderer(scene).render()
    seen = []

    def local_error(image):
        seen.append(image.shape)
        return 1.0 - imaging.covered_ssim(local, image)

    _, meta = reference.render_cached(scene, local_error=local_error)
    noise = meta["noise"]
    assert seen and set(seen) == {(48, 64, 3)} and len(seen) == len(noise["history"])
    assert noise["local_error"] > 0.02  # no shadows, no occlusion of the ambient in the local model
    assert noise["target"] == pytest.approx(max(converge.TARGET, noise["local_error"] / 10))
    assert noise["ssim_error"] <= noise["target"]
    seen.clear()
    assert reference.render_cached(scene, local_error=local_error)[1]["cached"]
    assert len(seen) == 1  # evaluated once, on the cached image


def test_cap_is_hit_and_recorded_on_a_hard_scene():
    scene = scenes.with_overrides(scenes.load(CORNELL), {"camera.resolution": [64, 48]})
    r = reference.Renderer(scene)
    assert r.plan.converge and r.plan.integrator == "path"
    image, noise = converge.converge(r, converge.Budget(first_spp=4, max_spp=32))
    assert noise.capped and "max_spp 32" in noise.reason
    assert noise.caps["max_spp"] == 32 and noise.caps_text().startswith("max_spp 32")  # typed
    assert noise.ssim_error > noise.target
    assert f"{noise.ssim_error:.5f}" in noise.reason and noise.spp <= 32
    _, timed = converge.converge(r, converge.Budget(first_spp=4, max_seconds=0.0))
    assert timed.capped and "max_seconds" in timed.reason and timed.passes == 2
    assert timed.caps.get("max_seconds") == 0.0
    unbounded = converge.converge(r, converge.Budget(first_spp=4, max_spp=64, target=1.0))[1]
    assert not unbounded.capped and unbounded.caps == {}


def test_delta_lights_render_exactly_the_camera_spp(tmp_cache):
    scene = scene_with(FLOOR, POINT)
    p = reference.plan(scene)
    assert not p.converge and not p.monte_carlo and p.sampler == "independent"
    image, meta = reference.render_cached(scene)
    assert meta["spp"] == scene.camera.spp == 4 and meta["noise"] is None
    np.testing.assert_array_equal(image, reference.Renderer(scene).render())


def test_given_spp_is_rendered_as_given_with_its_noise_measured(tmp_cache):
    scene = scene_with(FLOOR, AMBIENT, "[reference]\nspp = 72\n")
    assert not reference.plan(scene).converge
    _, meta = reference.render_cached(scene)
    assert meta["spp"] == 72 and meta["noise"]["passes"] == 2
    assert meta["noise"]["target"] is None and 0 < meta["noise"]["ssim_error"] < 1


def test_noise_figure_is_in_the_cache_entry_and_survives_a_read(tmp_cache):
    scene = scene_with(FLOOR, AMBIENT)
    loose = converge.Budget(target=0.01)
    first, meta = reference.render_cached(scene, budget=loose)
    stored = json.loads((tmp_cache / f"{meta['key']}.json").read_text())
    assert stored["noise"] == meta["noise"] and stored["noise"]["ssim_error"] <= 0.01
    again, hit = reference.render_cached(scene, budget=loose)
    assert hit["cached"] and hit["noise"] == meta["noise"]
    np.testing.assert_array_equal(first, again)
    # a request the stored figure does not meet renders again
    strict = converge.Budget(target=stored["noise"]["ssim_error"] / 2)
    _, redone = reference.render_cached(scene, budget=strict)
    assert not redone["cached"] and redone["noise"]["ssim_error"] <= strict.target


def test_the_halves_are_measured_for_the_noise_floor(tmp_cache):
    """The noise figure keeps the halves' FLIP and half B's time: the floor costs no render."""
    _, meta = reference.render_cached(scene_with(FLOOR, AMBIENT))
    noise = meta["noise"]
    assert 0.0 < noise["flip"] < 0.2 and noise["half_ms"] > 0.0
    assert noise["half_ms"] < noise["seconds"] * 1e3  # one half of the passes, not all
    r = reference.Renderer(scene_with(FLOOR, AMBIENT))
    _, given = converge.fixed(r, 64)
    assert given.flip > 0.0 and given.half_ms > 0.0
    assert given.spp == 2 * converge.pass_spp(r.sampler, 32, nearest=True)
