"""The null test: the ``physical`` preset equals the reference to float rounding.

On the calibration scenes (convex objects, no occlusion, delta lights, one
scene per light type x material model) the reference simulates nothing the
local model lacks, so every difference would be a bug in one of the two.
"""

from __future__ import annotations

import pytest

from lightcheck import localmodel, reference, scenes
from lightcheck.figures import metrics

CALIBRATION = scenes.library("calibration/*.toml")


def test_every_light_type_and_material_model_is_calibrated():
    covered = set()
    for path in CALIBRATION:
        scene = scenes.load(path)
        assert scene.local.preset == "physical" and not scene.effects.indirect
        assert all(light.type in ("directional", "point", "spot") for light in scene.lights)
        for light in scene.light_types():
            for material in scene.materials.values():
                covered.add((light, material.model))
    assert covered >= {
        (light, model) for light in ("directional", "point", "spot") for model in ("phong", "blinn-phong")
    }


@pytest.mark.parametrize("path", CALIBRATION, ids=lambda p: p.stem)
def test_physical_preset_matches_the_reference(path):
    scene = scenes.load(path)
    local = localmodel.render(scene)
    ref = reference.Renderer(scene).render()
    agree = metrics.agreement(local, ref, rtol=1e-4, atol=1e-6)
    assert (ref.max(axis=-1) > 0.05).mean() > 0.1, "the scene must show lit surfaces"
    assert agree["share_within"] >= 0.999, agree
    assert metrics.ssim(local, ref)[0] >= 0.9999


@pytest.mark.parametrize("path", CALIBRATION[:2], ids=lambda p: p.stem)
def test_classic_preset_does_not_match(path):
    """The null test can fail: the classic preset is far from the reference on the same scenes."""
    scene = scenes.with_overrides(scenes.load(path), {"local.preset": "classic"})
    agree = metrics.agreement(localmodel.render(scene), reference.Renderer(scene).render())
    assert agree["share_within"] < 0.9
