"""The approximation ladder: what each classic approximation costs, alone and together.

Rungs, each measured against the same reference:

1. ``physical`` -- the preset that equals the reference where it simulates
   nothing the local model lacks; its error is what no switch can fix
   (shadows, area lights, indirect light);
2. each approximation of the ``classic`` preset switched on alone, on top of
   ``physical`` -- only those that can matter for the scene (no spot rung
   without a spot light); the others are listed with the reason;
3. ``classic`` -- all of them together.

Where the reference has shadows, a ``+ shadow rays`` rung shows how much of
the physical rung's error local shadow rays (an extension) remove.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from . import metrics
from .timing import cold_and_warm


@dataclass(frozen=True)
class Switch:
    """One approximation: the config change that turns it on, and what it drops."""
    name: str
    changes: dict
    what: str
    drops: str


#: The approximations (docs/physics.md), in the order of the lecture.
SWITCHES = (
    Switch("gouraud shading", {"shading": "gouraud"},
           "light the vertices, interpolate colours", "per-pixel lighting: highlights inside triangles"),
    Switch("flat shading", {"shading": "flat"},
           "one colour per face, lit at its centroid", "smooth normals: the surface looks faceted"),
    Switch("classic specular", {"specular": "classic"},
           "Ks (R.V)^s without normalization and cosine",
           "the (s+2)/2 normalization and the N.L factor: energy wrong, grows with s"),
    Switch("no attenuation", {"attenuation": "none"},
           "point and spot lights do not fall off", "the 1/d^2 of a point source"),
    Switch("hard spot cone", {"spot": "hard"},
           "full intensity inside the cutoff, none outside", "the smooth falloff between beam and cutoff"),
    Switch("no renormalization", {"renormalize": False},
           "interpolated normals used at their shortened length",
           "renormalize(N) after interpolation across the triangle"),
    Switch("model matrix for normals", {"normal_matrix": "model"},
           "normals transformed by M like points", "the inverse transpose (M^T)^-1"),
    Switch("per-vertex L and V", {"interpolate": "all"},
           "L, V computed at vertices and interpolated", "per-pixel light and eye vectors"),
    Switch("clamp to [0, 1]", {"clamp": True},
           "output clipped to displayable range", "HDR values above 1"),
    Switch("ambient Ka*Ia", {"ambient": "ka"},
           "constant ambient Ka*Ia", "(Kd + Ks)*Ia: what a surface reflects of a uniform sky"),
)


def _non_uniform(scene) -> bool:
    from lightcheck.scenes import geometry

    for obj in scene.objects:
        a = geometry.model_matrix(obj)[:3, :3]
        g = a.T @ a
        if not np.allclose(g, np.eye(3) * (np.trace(g) / 3.0), rtol=1e-6, atol=1e-12):
            return True
    return False


def relevance(switch: Switch, scene, physical_image: np.ndarray) -> str | None:
    """None if ``switch`` can change this scene's image, else why it cannot."""
    types = scene.light_types()
    key = next(iter(switch.changes))
    if key == "specular" and not any(m.has_specular for m in scene.materials.values()):
        return "no specular material"
    if key == "attenuation" and not types & {"point", "spot", "area"}:
        return "no point, spot or area light"
    if key == "spot" and "spot" not in types:
        return "no spot light"
    if key == "normal_matrix" and not _non_uniform(scene):
        return "no non-uniform scale or shear"
    if key == "clamp" and physical_image.max() <= 1.0:
        return "no pixel above 1 in the physical render"
    if key == "ambient" and not any(c > 0 for c in scene.ambient.color):
        return "no ambient light"
    if key == "shading" and all(o.shading is not None for o in scene.objects):
        return "every object sets its own shading"
    if key in ("renormalize", "interpolate") and all(o.shading not in (None, "phong")
                                                     for o in scene.objects):
        return "no object is Phong-shaded"
    return None


@dataclass(frozen=True)
class Rung:
    name: str
    config: object
    metrics: metrics.Metrics
    warm_ms: float
    cold_ms: float
    image: np.ndarray = field(repr=False, compare=False)
    what: str = ""
    drops: str = ""

    def as_dict(self, baseline: "Rung | None" = None) -> dict:
        d = {"name": self.name, "what": self.what, "drops": self.drops,
             **self.metrics.as_dict(), "warm_ms": self.warm_ms, "cold_ms": self.cold_ms}
        if baseline is not None:  # on the headline figures: over the covered pixels
            d["ssim_cost"] = baseline.metrics.headline.ssim - self.metrics.headline.ssim
            d["flip_cost"] = self.metrics.headline.flip - baseline.metrics.headline.flip
        return d


@dataclass(frozen=True)
class Ladder:
    scene: object
    rungs: list
    left_out: list  # (switch name, reason)

    @property
    def physical(self) -> Rung:
        return self.rungs[0]

    def as_dict(self) -> dict:
        return {"scene": self.scene.title,
                "rungs": [r.as_dict(self.physical) for r in self.rungs],
                "left_out": [{"name": n, "reason": why} for n, why in self.left_out]}


def _rung(scene, stage, config, ref, name, repeats, what="", drops="", hdr_flip=True,
          mask=None) -> Rung:
    from lightcheck import localmodel

    renderer = localmodel.Renderer(scene, config=config, stage=stage)
    image, timing = cold_and_warm(renderer.render, repeats)
    return Rung(name, config, metrics.compare(image, ref, hdr_flip=hdr_flip, mask=mask),
                timing.warm_ms, timing.cold_ms, image, what, drops)


def ladder(scene, ref: np.ndarray, repeats: int = 3, progress=None,
           hdr_flip: bool = True) -> Ladder:
    """Measure every rung of the ladder for ``scene`` against reference image ``ref``.

    ``progress``: called after each switch's rung. ``hdr_flip=False`` leaves
    HDR-FLIP out (``None`` in :meth:`Ladder.as_dict`): the slowest figure by far.
    """
    from lightcheck.localmodel import PRESETS
    from lightcheck.scenes import stage as stage_module

    stage = stage_module.load(scene)
    figures = {"hdr_flip": hdr_flip, "mask": stage_module.covered_mask(scene, stage)}  # how rungs are measured
    physical = PRESETS["physical"]
    # objects that set their own shading keep it on every rung, as in the scene
    first = _rung(scene, stage, physical, ref, "physical", repeats,
                  "the physical preset", "nothing the reference has but shadows, area and indirect light",
                  **figures)
    rungs, left_out = [first], []
    plan = [s for s in SWITCHES]
    for switch in plan:
        why = relevance(switch, scene, first.image)
        if why is not None:
            left_out.append((switch.name, why))
            continue
        rungs.append(_rung(scene, stage, replace(physical, **switch.changes), ref, switch.name,
                           repeats, switch.what, switch.drops, **figures))
        if progress:
            progress()
    if scene.effects.shadows:
        rungs.append(_rung(scene, stage, replace(physical, shadows=True), ref, "+ shadow rays",
                           repeats, "physical, plus local shadow rays (an extension)",
                           "area light penumbrae and indirect light only", **figures))
    rungs.append(_rung(scene, stage, PRESETS["classic"], ref, "classic", repeats,
                       "the classic preset: every approximation at once", "everything above",
                       **figures))
    return Ladder(scene, rungs, left_out)


def table_lines(lad: Ladder) -> list[str]:
    base = lad.physical
    lines = [f"{'rung':26s} {'SSIM':>7s} {'FLIP':>7s} {'relMSE':>9s} {'energy':>7s} "
             f"{'dSSIM':>7s} {'warm ms':>8s}"]
    for r in lad.rungs:
        m = r.metrics
        lines.append(f"{r.name:26s} {m.ssim:7.4f} {m.flip:7.4f} {m.relmse:9.3g} "
                     f"{m.energy_ratio:7.3f} {base.metrics.ssim - m.ssim:+7.4f} {r.warm_ms:8.2f}")
    for name, why in lad.left_out:
        lines.append(f"(left out: {name}: {why})")
    return lines
