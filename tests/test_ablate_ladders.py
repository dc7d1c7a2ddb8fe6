"""The two ladders of ``lightcheck.ablate``: approximations on ``physical``, mistakes on
``classic``; switches as data; the no-attenuation rung matched at d_ref; the leftover split."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from lightcheck import localmodel, reference
from lightcheck.localmodel import PRESETS
from lightcheck.runs import ablate
from lightcheck.runs.ablate import leftover
from local_helpers import cast, ray_plane_y, render_recorded

SCENE = """
format = 2
title = "ladder"
[camera]
eye = [0.0, 1.6, 4.0]
target = [0.0, 0.4, 0.0]
fov = 40.0
resolution = [48, 36]
spp = 2
{ambient}
[materials.m]
kd = [0.6, 0.4, 0.3]
ks = [0.3, 0.3, 0.3]
shininess = 20.0
[[objects]]
shape = "sphere"
detail = 12
material = "m"
shading = "gouraud"
translate = [0.0, 0.8, 0.0]
scale = [1.0, 0.6, 0.8]
[[objects]]
shape = "plane"
material = "m"
scale = [2.5, 1.0, 2.5]
[[lights]]
{light}
[effects]
shadows = false
[local]
preset = "classic"
"""

POINT = 'type = "point"\nposition = [1.0, 2.5, 1.5]\ncolor = [4.0, 4.0, 4.0]'
AREA = 'type = "area"\nposition = [1.0, 2.5, 1.5]\nradius = 0.3\ncolor = [4.0, 4.0, 4.0]'


def test_switches_are_data():
    names = set()
    for switch in ablate.APPROXIMATIONS + ablate.MISTAKES:
        d = switch.as_dict()
        assert json.dumps(d) and d["kind"] in ("approximation", "mistake") and len(d["formula"]) == 2
        assert switch.what and switch.drops and callable(switch.relevant)
        names.add(switch.name)
        base = PRESETS["physical" if switch.kind == "approximation" else "classic"]
        changed = {k: getattr(base, k) for k in switch.changes}
        assert changed != switch.changes, switch.name  # each switch changes its base
    assert len(names) == len(ablate.APPROXIMATIONS) + len(ablate.MISTAKES)
    assert {k for s in ablate.MISTAKES for k in s.changes} == {
        "normal_matrix",
        "renormalize_vertex",
        "renormalize_fragment",
        "interpolate",
        "spaces",
        "roughness_as_alpha",
    }


@pytest.mark.slow
def test_both_ladders(scene_from):
    scene = scene_from(SCENE.format(ambient="", light=POINT))
    ref = reference.Renderer(scene).render()
    lad = ablate.ladder(scene, ref, repeats=1, hdr_flip=False)
    d = lad.as_dict()
    json.dumps(d)
    names = [r["name"] for r in d["rungs"]]
    assert names[0] == "physical" and names[-1] == "classic" and "gouraud shading" in names
    assert {r["name"] for r in d["mistakes"]["rungs"]} >= {"classic", "naive", "model matrix for normals"}
    assert d["mistakes"]["base"] == "classic" and d["mistakes"]["rungs"][0]["ssim_cost"] == 0.0
    left = {x["name"]: x["reason"] for x in d["left_out"]}
    assert left["hard spot cone"] == "no spot light" and left["ambient Ka*Ia"] == "no ambient light"
    # the physical rung forces Phong shading on the Gouraud sphere: it equals the reference
    assert lad.physical.metrics.ssim > 0.995
    physical = localmodel.Renderer(ablate.phong_everywhere(scene), config=PRESETS["physical"]).render()
    np.testing.assert_array_equal(lad.physical.image, physical)
    # the mistakes ladder's naive rung is the naive preset on the scene as written
    naive = localmodel.Renderer(scene, config=PRESETS["naive"]).render()
    np.testing.assert_array_equal(lad.mistakes.rungs[-1].image, naive)
    assert d["d_ref"][0]["to"] == "camera target"
    assert lad.leftover == []  # delta lights, no ambient, direct only: nothing to split
    assert any("no renormalization" in line for line in ablate.table_lines(lad))


def test_no_attenuation_is_matched_at_the_reference_distance(scene_from):
    """C / d_ref^2 unattenuated equals C / d^2 where d = d_ref, brighter nearer, darker beyond."""
    scene = scene_from(SCENE.format(ambient="", light=POINT))
    light = scene.lights[0]
    d_ref = ablate.reference_distance(scene, light)
    assert abs(d_ref - np.linalg.norm(np.subtract(light.position, scene.camera.target))) < 1e-12
    matched = ablate.matched_lights(scene)
    unattenuated = replace(PRESETS["physical"], attenuation="none")
    rec, r = render_recorded(ablate.phong_everywhere(scene), PRESETS["physical"])
    rec2, _ = render_recorded(ablate.phong_everywhere(matched), unattenuated)
    hits = cast(r.stage, rec.o, rec.d, rec.maxt)
    on_plane = hits.valid & (hits.obj == 1)
    p, _ = ray_plane_y(rec.o, rec.d)
    dist = np.linalg.norm(p - np.asarray(light.position), axis=1)
    assert dist[on_plane].min() < d_ref < dist[on_plane].max()
    ratio = rec2.colors[on_plane, 0] / np.maximum(rec.colors[on_plane, 0], 1e-12)
    np.testing.assert_allclose(ratio, (dist[on_plane] / d_ref) ** 2, rtol=1e-4)


@pytest.mark.slow
def test_leftover_is_split(scene_from):
    text = SCENE.format(ambient="[ambient]\ncolor = [0.1, 0.1, 0.1]", light=AREA)
    scene = scene_from(text.replace("resolution = [48, 36]", "resolution = [32, 24]"))
    ref = reference.Renderer(scene, spp=64).render()
    parts = {p.name: p for p in ablate.leftover_parts(scene, ref, PRESETS["physical"])}
    assert set(parts) == {"light size", "ambient occlusion", "noise floor"}, set(parts)
    for p in parts.values():
        assert 0.0 <= p.ssim_error < 0.5 and np.isfinite(p.flip) and p.how
    assert parts["ambient occlusion"].flip > 0.0  # the sphere shadows the floor's sky


def test_the_leftover_noise_floor_is_the_references_halves(scene_from, monkeypatch):
    """Given the reference's noise figure, the floor is its halves: no reference is rendered."""
    text = SCENE.format(ambient="[ambient]\ncolor = [0.1, 0.1, 0.1]", light=AREA)
    scene = scene_from(text.replace("resolution = [48, 36]", "resolution = [32, 24]"))
    ref = reference.Renderer(scene, spp=64).render()
    noise = {"spp": 512, "ssim_error": 0.0123, "flip": 0.0456, "half_ms": 7.0}
    rendered = []
    real = reference.Renderer.render
    monkeypatch.setattr(
        reference.Renderer, "render", lambda self, *a, **k: rendered.append(self.scene) or real(self, *a, **k)
    )
    parts = {p.name: p for p in ablate.leftover_parts(scene, ref, PRESETS["physical"], noise=noise)}
    floor = parts["noise floor"]
    assert (floor.ssim_error, floor.flip) == (0.0123, 0.0456) and "256 spp each" in floor.how
    assert (
        all(s.lights != scene.lights or s.ambient != scene.ambient for s in rendered) or not rendered
    )  # only the other parts' references (light size, ambient only) rendered


def test_a_parts_reference_aims_no_lower_than_the_scenes_noise(scene_from):
    text = SCENE.format(ambient="[ambient]\ncolor = [0.1, 0.1, 0.1]", light=AREA)
    scene = scene_from(text)
    default = reference.converge.BUDGETS["direct"]
    assert leftover._part_budget(scene, None) == default
    assert leftover._part_budget(scene, {"ssim_error": 0.0001}).target == default.target
    loose = leftover._part_budget(scene, {"ssim_error": 0.015})
    assert loose.target == 0.015 and loose.max_spp == default.max_spp


class _Steps:
    """A stand-in for the report's tqdm bar."""

    total = 0

    def set_postfix_str(self, _text):
        pass

    def update(self, _n=1):
        pass

    def refresh(self):
        pass


@pytest.mark.slow
def test_a_scenes_measurement_finds_its_covered_pixels_once(scene_from, monkeypatch, tmp_path):
    """The comparison, its reference's convergence, the leftover's references and the sweep
    take the scene's one mask (LocalRenders.covered) instead of rendering it again (each
    ``covered_mask`` is a Mitsuba render of the stage); every part's scene has the scene's
    objects and camera, so their own masks are that one."""
    from lightcheck.report import measure
    from lightcheck.scenes import stage

    monkeypatch.setenv("LIGHTCHECK_CACHE", str(tmp_path))
    text = SCENE.format(ambient="[ambient]\ncolor = [0.1, 0.1, 0.1]", light=AREA)
    scene = scene_from(text.replace("resolution = [48, 36]", "resolution = [32, 24]"))
    calls = []
    real = stage.covered_mask
    monkeypatch.setattr(stage, "covered_mask", lambda s, *a: calls.append(s) or real(s, *a))
    m = measure.measure_scene(
        tmp_path / "test.toml", scene, repeats=1, use_cache=True, steps=_Steps(), fits=False
    )
    assert len(calls) == 1, len(calls)
    assert {p.name for p in m.ladder.leftover} >= {"light size", "ambient occlusion"}
    mask = real(scene)
    points = scene.model_copy(update={"lights": [leftover._point_of(light) for light in scene.lights]})
    for variant in (points, scene.model_copy(update={"lights": []})):
        assert np.array_equal(real(variant), mask)
