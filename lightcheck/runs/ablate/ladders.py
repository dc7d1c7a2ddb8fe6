"""The rungs and the two ladders, and the one entry point every front door calls
(:func:`scene_ladder`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from lightcheck.localmodel import PRESETS
from lightcheck.scenes import diskcache

from ...figures import metrics
from ...store import storage
from ..local_renders import LocalRenders
from .leftover import leftover_parts
from .switches import APPROXIMATIONS, MISTAKES, Context, Switch
from .variants import matched_lights, phong_everywhere, reference_distance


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
    kind: str = "switch"  # "baseline" | "switch" | "extension" | "total"
    switch: Switch | None = field(default=None, repr=False, compare=False)

    def as_dict(self, baseline: "Rung | None" = None) -> dict:
        d = {
            "name": self.name,
            "what": self.what,
            "drops": self.drops,
            "kind": self.kind,
            **self.metrics.as_dict(),
            "warm_ms": self.warm_ms,
            "cold_ms": self.cold_ms,
        }
        if self.switch is not None:
            d["switch"] = self.switch.as_dict()
        if baseline is not None:  # on the headline figures: over the covered pixels
            d["ssim_cost"] = baseline.metrics.headline.ssim - self.metrics.headline.ssim
            d["flip_cost"] = self.metrics.headline.flip - baseline.metrics.headline.flip
        return d


@dataclass(frozen=True)
class Ladder:
    scene: object
    rungs: list
    left_out: list  # (switch name, reason)
    base: str = "physical"
    #: the mistakes' ladder on top of ``classic`` (None when not measured)
    mistakes: "Ladder | None" = None
    #: what no switch removes, split (empty where the scene has at most one part)
    leftover: list = field(default_factory=list)
    #: the reference distance of the no-attenuation rung, per light (scene units)
    d_ref: list = field(default_factory=list)

    @property
    def physical(self) -> Rung:
        return self.rungs[0]

    @property
    def baseline(self) -> Rung:
        return self.rungs[0]

    def as_dict(self) -> dict:
        d = {
            "scene": self.scene.title,
            "base": self.base,
            "rungs": [r.as_dict(self.baseline) for r in self.rungs],
            "left_out": [{"name": n, "reason": why} for n, why in self.left_out],
        }
        if self.d_ref:
            d["d_ref"] = self.d_ref
        if self.mistakes is not None:
            d["mistakes"] = self.mistakes.as_dict()
        if self.base == "physical":
            d["leftover"] = [p.as_dict() for p in self.leftover]
        return d


def _rung(
    scene, renders, config, ref, name, what="", drops="", hdr_flip=True, kind="switch", switch=None
) -> Rung:
    """One rung; ``renders`` (:class:`LocalRenders`) renders each distinct (scene, config) once."""
    image, timing, m = renders.measure(scene, config, ref, hdr_flip)
    return Rung(name, config, m, timing.warm_ms, timing.cold_ms, image, what, drops, kind, switch)


def _climb(scene, renders, base_config, base_rung, switches, ref, hdr_flip, progress):
    rungs, left_out = [], []
    ctx = Context(scene, base_config, base_rung.image)
    for switch in switches:
        why = switch.relevant(ctx)
        if why is not None:
            left_out.append((switch.name, why))
            continue
        s = matched_lights(scene) if switch.scale_lights else scene
        rungs.append(
            _rung(
                s,
                renders,
                replace(base_config, **switch.changes),
                ref,
                switch.name,
                switch.what,
                switch.drops,
                hdr_flip,
                "switch",
                switch,
            )
        )
        if progress:
            progress()
    return rungs, left_out


def ladder(
    scene,
    ref: np.ndarray,
    repeats: int = 3,
    progress=None,
    hdr_flip: bool = True,
    mistakes: bool = True,
    leftover: bool = True,
    renders: LocalRenders | None = None,
    remember=None,
    noise: dict | None = None,
) -> Ladder:
    """Measure both ladders for ``scene`` against reference image ``ref``.

    ``progress``: called after each switch's rung. ``hdr_flip=False`` leaves
    HDR-FLIP out (``None`` in :meth:`Ladder.as_dict`): the slowest figure by far.
    The mistakes' ladder is always measured without it (display figures: a mistake
    changes what a viewer sees), but for its base where that is a rung of the first.
    ``mistakes`` adds the mistakes' ladder (``Ladder.mistakes``); ``leftover``
    splits what no switch removes (it renders extra references where needed).
    ``renders``: the scene's shared :class:`LocalRenders` (a rung equal to another
    render of the measurement is rendered once). ``remember(name, compute)``: where given,
    returns the figures ``compute()`` would (a cache; see :func:`leftover_parts`).
    ``noise``: the reference's noise figure (its halves are the leftover's noise floor).
    """
    renders = renders if renders is not None else LocalRenders(repeats)
    physical = PRESETS["physical"]
    phong = phong_everywhere(scene)
    first = _rung(
        phong,
        renders,
        physical,
        ref,
        "physical",
        "the physical preset, Phong shading on every object",
        "nothing the reference has but shadows, light size, ambient occlusion and indirect light",
        hdr_flip,
        "baseline",
    )
    rungs, left_out = _climb(phong, renders, physical, first, APPROXIMATIONS, ref, hdr_flip, progress)
    rungs = [first] + rungs
    if scene.effects.shadows:
        rungs.append(
            _rung(
                phong,
                renders,
                replace(physical, shadows=True),
                ref,
                "+ shadow rays",
                "physical, plus local shadow rays (an extension)",
                "light size, ambient occlusion and indirect light only",
                hdr_flip,
                "extension",
            )
        )
    rungs.append(
        _rung(
            scene,
            renders,
            PRESETS["classic"],
            ref,
            "classic",
            "the classic preset: every approximation at once",
            "everything above",
            hdr_flip,
            "total",
        )
    )
    # the mistakes change what a viewer sees, not light above white: display figures only
    mistake_ladder = mistakes_ladder(scene, ref, repeats, progress, False, renders) if mistakes else None
    d_ref = [
        {
            "light": i,
            "type": light.type,
            "d_ref": reference_distance(scene, light),
            "to": "target" if light.type == "spot" else "camera target",
        }
        for i, light in enumerate(scene.lights)
        if light.type != "directional"
    ]
    parts = leftover_parts(scene, ref, physical, remember, noise, renders.covered(scene)) if leftover else []
    return Ladder(scene, rungs, left_out, "physical", mistake_ladder, parts, d_ref)


def remembering(reference_key: str | None, use_cache: bool):
    """``remember(name, compute)`` for :func:`ladder`: figures cached beside the sweeps.

    Keyed by the reference's cache key and the source of :mod:`lightcheck.ablate` (every
    module of the package: a change to how a figure is made measures it again);
    ``use_cache=False`` or no key (an uncached reference) computes every time.
    """
    package = Path(__file__).parent  # every module of the package
    code = diskcache.code_fingerprint([], [(p.name, p) for p in package.glob("*.py")])[:12]

    def remember(name: str, compute) -> dict:
        if not use_cache or not reference_key:
            return compute()
        path = storage.cache_root() / "sweeps" / f"{reference_key}-{storage.slug(name)}-{code}.json"
        value = diskcache.load_json(path, lambda v: v if isinstance(v, dict) else None)
        if value is None:  # absent or damaged: compute (a cache that cannot be written is one warning)
            value = compute()
            diskcache.store_json(path, value, "the ladder's figure cache")
        return value

    return remember


def scene_ladder(
    scene,
    ref: np.ndarray,
    meta: dict,
    *,
    repeats: int = 3,
    use_cache: bool = True,
    progress=None,
    renders: LocalRenders | None = None,
) -> Ladder:
    """The one way a scene's ladders are measured: :func:`lightcheck.ablate` (the API),
    ``lightcheck ablate`` and the report all call this, so they give the same figures.

    ``ref``, ``meta``: the scene's reference and its metadata
    (:func:`lightcheck.compare.scene_reference`); its ``noise`` (the halves are the
    leftover's noise floor) and its cache ``key`` (the leftover's figures are remembered
    under it unless ``use_cache`` is false) are passed on. HDR-FLIP on every rung.
    """
    return ladder(
        scene,
        ref,
        repeats=repeats,
        progress=progress,
        hdr_flip=True,
        renders=renders,
        remember=remembering(meta.get("key"), use_cache),
        noise=meta.get("noise"),
    )


def mistakes_ladder(
    scene,
    ref: np.ndarray,
    repeats: int = 3,
    progress=None,
    hdr_flip: bool = True,
    renders: LocalRenders | None = None,
) -> Ladder:
    """The mistakes, each alone on top of ``classic``, then ``naive`` (all of them).

    The base is ``classic`` with the scene's own pipeline: the ``[local] shading`` the
    file sets (objects keep theirs), since the mistakes of the fragment stage exist only
    where something is Phong-shaded. The scene's other ``[local]`` keys are not used.
    """
    renders = renders if renders is not None else LocalRenders(repeats)
    own = {"shading": scene.local.shading} if scene.local.shading else {}
    classic = replace(PRESETS["classic"], **own)
    base = _rung(
        scene,
        renders,
        classic,
        ref,
        "classic",
        "the classic preset" + (f" with the scene's {own['shading']} shading" if own else ""),
        "the lecture as taught, done right",
        hdr_flip,
        "baseline",
    )
    rungs, left = _climb(scene, renders, classic, base, MISTAKES, ref, hdr_flip, progress)
    rungs = [base] + rungs
    rungs.append(
        _rung(
            scene,
            renders,
            replace(PRESETS["naive"], **own),
            ref,
            "naive",
            "the naive preset: classic with every mistake",
            "everything above",
            hdr_flip,
            "total",
        )
    )
    return Ladder(scene, rungs, left, base="classic")
