"""Each switch's formula says what its rung computes (issue 19, "one source for every taught formula").

The report's teaching cards print ``Switch.formula``: (what the rung computes, what its base,
the physical rung, computes). Here a rung of the real ladder (``ablate.ladder`` on a small
lit plane) is rendered again along its exact sample rays, and each side of its formula is
evaluated in float64 NumPy at the hit points: the switch's own config and the formula
printed for it must agree. Each check is written next to the formula text it evaluates,
and the test first asserts the switch still prints that text: a formula changed without its
check (or a config changed under its formula) fails here.
"""

from __future__ import annotations

import numpy as np
import pytest

from lightcheck import localmodel, scenes
from lightcheck.localmodel import albedo
from lightcheck.runs import ablate
from local_helpers import ray_plane_y

#: A square plane seen from above at an angle; ``{light}`` and ``{ambient}`` filled per check.
PLANE = """
title = "a lit plane"
[camera]
eye = [0.0, 2.2, 2.6]
target = [0.0, 0.0, 0.0]
fov = 40.0
resolution = [24, 18]
spp = 1
[ambient]
color = [{ambient}, {ambient}, {ambient}]
[materials.m]
kd = [0.5, 0.3, 0.2]
ks = [{ks}, {ks}, {ks}]
ka = [0.2, 0.4, 0.6]
shininess = 12.0
[[objects]]
shape = "plane"
material = "m"
scale = [3.0, 1.0, 3.0]
{light}
[effects]
shadows = false
"""

POINT = '[[lights]]\ntype = "point"\nposition = [0.4, 1.5, 0.8]\ncolor = [3.0, 3.0, 3.0]'
N = np.array([0.0, 1.0, 0.0])


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _geometry(scene, o, d):
    """Per sample ray: the plane's hit point, N.V, N.L, R.V and the distance to the light."""
    p, _ = ray_plane_y(o, d)
    v = _unit(-np.asarray(d, np.float64))
    out = {"p": p, "n_dot_v": v @ N}
    if scene.lights:
        to_light = np.asarray(scene.lights[0].position, np.float64) - p
        dist = np.linalg.norm(to_light, axis=1)
        l = to_light / dist[:, None]
        n_dot_l = l @ N
        r = 2.0 * n_dot_l[:, None] * N - l
        out.update(
            dist=dist,
            n_dot_l=n_dot_l,
            r_dot_v=np.sum(r * v, axis=1),
            color=np.asarray(scene.lights[0].color, np.float64),
        )
    return out


def _material(scene):
    m = scene.materials["m"]
    return (
        np.asarray(m.kd, np.float64),
        np.asarray(m.ks, np.float64),
        np.asarray(m.ka, np.float64),
        float(m.shininess),
    )


def _ambient_rung(scene, g):  # "Ka Ia"
    kd, ks, ka, s = _material(scene)
    return np.broadcast_to(ka * np.asarray(scene.ambient.color), (len(g["p"]), 3))


def _ambient_base(scene, g):  # "Ia (Kd + Ks A(s, N.V))"
    kd, ks, ka, s = _material(scene)
    table = albedo.table("phong", s)
    a = np.interp(g["n_dot_v"], np.linspace(0.0, 1.0, albedo.MU_SAMPLES), table)
    return np.asarray(scene.ambient.color) * (kd + ks * a[:, None])


def _diffuse(scene, g):
    kd, *_ = _material(scene)
    return kd * np.maximum(g["n_dot_l"], 0.0)[:, None]


def _no_attenuation_rung(scene, g):  # "E = C / d_ref^2", d_ref: the light to the camera target
    d_ref = np.linalg.norm(np.asarray(scene.lights[0].position) - np.asarray(scene.camera.target))
    return _diffuse(scene, g) * g["color"] / d_ref**2


def _no_attenuation_base(scene, g):  # "E = C / d^2"
    return _diffuse(scene, g) * g["color"] / (g["dist"] ** 2)[:, None]


def _classic_specular_rung(scene, g):  # "Ks max(R.V, 0)^s [N.L > 0]"
    kd, ks, ka, s = _material(scene)
    lobe = np.maximum(g["r_dot_v"], 0.0) ** s * (g["n_dot_l"] > 0)
    return (_diffuse(scene, g) + ks * lobe[:, None]) * g["color"] / (g["dist"] ** 2)[:, None]


def _classic_specular_base(scene, g):  # "Ks (s+2)/2 max(R.V, 0)^s max(N.L, 0)"
    kd, ks, ka, s = _material(scene)
    lobe = (s + 2) / 2 * np.maximum(g["r_dot_v"], 0.0) ** s * np.maximum(g["n_dot_l"], 0.0)
    return (_diffuse(scene, g) + ks * lobe[:, None]) * g["color"] / (g["dist"] ** 2)[:, None]


#: switch name: (the formula it prints, the scene's light, ambient and Ks, (rung, base) in NumPy)
CHECKS = {
    "ambient Ka*Ia": (
        ("Ka Ia", "Ia (Kd + Ks A(s, N.V))   (A: the lobe's directional albedo)"),
        ("", 0.3, 0.4),
        (_ambient_rung, _ambient_base),
    ),
    "no attenuation": (
        ("E = C / d_ref^2", "E = C / d^2"),
        (POINT, 0.0, 0.0),
        (_no_attenuation_rung, _no_attenuation_base),
    ),
    "classic specular": (
        (
            "Ks max(R.V, 0)^s [N.L > 0]   (Blinn: Ks max(N.H, 0)^s [N.L > 0])",
            "Ks (s+2)/2 max(R.V, 0)^s max(N.L, 0)   (Blinn: Ks (s+8)/8 max(N.H, 0)^s max(N.L, 0))",
        ),
        (POINT, 0.0, 0.4),
        (_classic_specular_rung, _classic_specular_base),
    ),
}


def _switch(name):
    return next(s for s in ablate.APPROXIMATIONS if s.name == name)


@pytest.mark.parametrize("name", sorted(CHECKS))
def test_a_rungs_formula_is_what_its_config_computes(name):
    formula, (light, ambient, ks), (rung_formula, base_formula) = CHECKS[name]
    switch = _switch(name)
    assert switch.formula == formula, "the formula changed: change its NumPy check with it"
    scene = scenes.loads(PLANE.format(light=light, ambient=ambient, ks=ks), name="plane.toml")
    first = localmodel.Renderer(scene, config=localmodel.PRESETS["physical"]).render()
    lad = ablate.ladder(scene, first, repeats=1, hdr_flip=False, mistakes=False, leftover=False)
    rungs = {r.name: r for r in lad.rungs}
    rung, base = rungs[name], rungs["physical"]
    assert rung.switch is switch and rung.config != base.config
    # the rung's own render again, with its sample rays: the same image to the bit
    rung_scene = ablate.phong_everywhere(scene)
    rung_scene = ablate.matched_lights(rung_scene) if switch.scale_lights else rung_scene
    for config, image, evaluate in (
        (rung.config, rung.image, rung_formula),
        (base.config, base.image, base_formula),
    ):
        samples = localmodel.Renderer(
            rung_scene if config is rung.config else ablate.phong_everywhere(scene), config=config
        ).render_samples()
        np.testing.assert_array_equal(samples.image, image)
        p, _ = ray_plane_y(samples.o, samples.d)
        inside = (np.abs(p[:, 0]) < 2.9) & (np.abs(p[:, 2]) < 2.9) & (samples.d[:, 1] < 0)
        assert inside.sum() > 100
        expected = evaluate(scene, _geometry(scene, samples.o[inside], samples.d[inside]))
        np.testing.assert_allclose(
            samples.colors[inside],
            expected,
            rtol=2e-3,
            atol=2e-5,
            err_msg=f"{name}: {'rung' if config is rung.config else 'base'}",
        )
    # and the two sides differ here: the check can tell the rung from its base
    assert np.abs(rung.image - base.image).max() > 1e-3


def test_every_switch_has_a_formula_of_its_own():
    """Every switch (approximations and mistakes) prints two different, non-empty formulas."""
    for switch in ablate.APPROXIMATIONS + ablate.MISTAKES:
        rung, base = switch.formula
        assert rung.strip() and base.strip() and rung != base, switch.name
        assert switch.as_dict()["formula"] == [rung, base]
