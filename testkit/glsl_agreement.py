"""The GLSL renderer against the local model, on the GLSL renderer's own sample grid.

Used by its tests and ``benchmarks/glsl_agreement.py``.

The GLSL renderer averages a k x k grid of samples per pixel (pixel centres (i + 0.5) / k).
Mitsuba's ``stratified`` sampler with ``jitter = false`` puts the local model's k^2 samples
at exactly these points, so the two renderers can be compared to float rounding, pixel by
pixel, silhouettes included. With the default ``independent`` sampler they differ by the
local model's sampling noise (about 1e-3 at 16 spp on a smooth gradient).
"""

from __future__ import annotations

import mitsuba as mi
import numpy as np

from lightcheck import glsl, localmodel, scenes
from lightcheck.scenes import stage

#: The local model's "lecture as taught, implemented correctly" (docs/physics.md): its classic
#: preset, with any of the lecture's mistakes a library scene turns on turned off again (the
#: built-in shaders have none of them).
CLASSIC_AS_TAUGHT = {
    "local.preset": "classic",
    "local.normal_matrix": "inverse-transpose",
    "local.renormalize_vertex": True,
    "local.renormalize_fragment": True,
    "local.interpolate": "normal",
    "local.spaces": "world",
}
#: ``classic`` has no one-sided test (the lecture's shaders have none).
LOCAL_ONE_SIDED = False


def local_on_grid(scene) -> np.ndarray:
    """The local model's render with its samples on the k x k grid of the GLSL renderer."""
    d = stage.scene_dict(scene, sampler="stratified")
    d["sensor"]["sampler"]["jitter"] = False
    return localmodel.Renderer(scene, stage=mi.load_dict(d)).render()


def lecture_scene(scene):
    return scenes.with_overrides(scene, CLASSIC_AS_TAUGHT)


def glsl_config(scene, **changes):
    """The built-in shaders' config matching the local model's config of ``scene``."""
    if scene.local.preset == "classic":
        changes.setdefault("one_sided", LOCAL_ONE_SIDED)
    return glsl.from_scene(scene, **changes)


def agreement(scene, **changes) -> dict:
    """Local model (on the grid) against the built-in GLSL: |diff| (max over channels) in the
    interior (covered, away from the silhouette band) and in the band."""
    r = glsl.Renderer(scene, config=glsl_config(scene, **changes))
    image = r.render()
    local = local_on_grid(scene)
    inner, band = r.interior()
    diff = np.abs(image - local).max(axis=2)
    return {
        "median": float(np.median(diff[inner])) if inner.any() else float("nan"),
        "p99": float(np.percentile(diff[inner], 99)) if inner.any() else float("nan"),
        "interior": float(inner.mean()),
        "band": float(band.mean()),
        "band_median": float(np.median(diff[band])) if band.any() else 0.0,
        "band_max": float(diff[band].max()) if band.any() else 0.0,
        "image": image,
        "local": local,
    }
