"""A scene 1e5 from the origin against the same scene at the origin.

float32 spacing at 1e5 is 0.0078, so every world position (vertices, hit points) is
rounded by up to delta = 0.0039 units. What that costs, away from edges, per pixel:
the light direction turns by up to delta / d_light (3 units here: 1.3e-3 rad), 1/d^2
changes by 2 delta / d_light, so the relative error of a lit pixel is about

    (2 + tan(theta_L) + s * tan(alpha)) * delta / d_light

(theta_L the light's incidence, alpha the angle off the highlight's peak, s the
shininess): ~0.3% for the diffuse floor, a few % on the flanks of the s = 80 highlight.
Silhouettes, shadow edges and the spot's edge move by up to delta (0.2 pixels at this
camera), so the pixels a sample crosses them in change by O(1).

The bound that holds (tested here at 96 x 72, 2 spp; measured at 256 x 192, 4 spp in
brackets): mean luminance within 0.2% for the local model (all presets and pipelines,
shadows included) [0.03%] and 1.5% for the reference [0.55%]; the per-pixel relative
luminance error below 0.1% at the median [0.02%], below 1% at the 90th percentile
[0.5%], and above 5% on at most 3% (local) [1-1.7%] / 4% (reference) [2.2%] of the
pixels. Before the shadow-ray offset became 1e-4 + 16 ulps of p along the normal,
1e-4 (1 + max|p|) = 10 units here dropped every shadow: +6% (local) and +8%
(reference) in mean luminance.
"""

from __future__ import annotations

import numpy as np
import pytest

from lightcheck import localmodel, reference, scenes
from lightcheck.localmodel.config import PRESETS
from local_helpers import luminance, physical
from stress_helpers import reduced, scene_of

OFFSET = 1e5


def shifted(scene, dx):
    """``scene`` with camera, objects and lights moved by dx along x."""
    data = scene.model_dump(exclude_none=True)

    def move(v):
        return [round(v[0] + dx, 6), *v[1:]]

    for key in ("eye", "target"):
        data["camera"][key] = move(data["camera"][key])
    for obj in data["objects"]:
        obj["translate"] = move(obj["translate"])
    for light in data["lights"]:
        for key in ("position", "target"):
            if key in light:
                light[key] = move(light[key])
    return scene_of(data)


@pytest.fixture(scope="module")
def pair():
    far = scenes.load(scenes.LIBRARY_DIR / "stress" / "offset_scene.toml")
    assert far.camera.eye[0] == OFFSET
    return reduced(far, 96, 72, 2), reduced(shifted(far, -OFFSET), 96, 72, 2)


def errors(far, near):
    a, b = luminance(far), luminance(near)
    rel = np.abs(a - b) / np.maximum(b, 0.01)
    return {
        "energy": abs(a.mean() / b.mean() - 1),
        "p50": np.median(rel),
        "p90": np.quantile(rel, 0.9),
        "over5": np.mean(rel > 0.05),
    }


@pytest.mark.parametrize(
    "config",
    [
        PRESETS["classic"],
        PRESETS["physical"],
        physical(shadows=True),
        physical(shading="gouraud"),
        physical(shading="flat"),
    ],
    ids=["classic", "physical", "shadows", "gouraud", "flat"],
)
def test_local_model_1e5_from_the_origin(pair, config):
    far, near = (localmodel.Renderer(s, config=config).render() for s in pair)
    assert np.all(np.isfinite(far))
    e = errors(far, near)
    assert e["energy"] < 2e-3 and e["p50"] < 1e-3 and e["p90"] < 1e-2 and e["over5"] < 0.03, e


def test_reference_1e5_from_the_origin(pair):
    far, near = (reference.Renderer(s).render() for s in pair)
    assert reference.plan(pair[0]).integrator == "lc_direct"
    assert np.all(np.isfinite(far))
    e = errors(far, near)
    assert e["energy"] < 1.5e-2 and e["p50"] < 1e-3 and e["p90"] < 1e-2 and e["over5"] < 0.04, e
