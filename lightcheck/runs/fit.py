"""Fitted costs: the best the classic model can do (docs/fitting.md; DESIGN.md "Fitted costs").

An approximation's cost *as given* mixes what no parameter can fix (structure) with what
re-tuning the classic model's free parameters recovers (tuning). :func:`fit` minimizes an
image loss against the reference over those parameters, by gradient descent through the
Dr.Jit local model:

- per distinct material: Kd, Ks (RGB, in [0, 1], by projection), Ka (RGB, in [0, 1]; only
  where the constant ambient Ka*Ia is traced) and the shininess s as t = log s (so s > 0;
  a bound [s_min, s_max] by projection of t);
- per light: its colour as C = C_given * exp(u) per channel (u starts at 0): a scale, so
  it covers the "no attenuation" rung's one free number, and a light never goes negative.
  A channel given as 0 stays 0.

The loss is the relative L2 over the covered pixels (``scenes.stage.covered_mask``),
``sum_covered |g(I) - g(R)|^2 / sum_covered |g(R)|^2``: scale-free, 0 for a perfect fit, 1
for a black image; g is the display encoding (x + 1e-4)^(1/2.2) by default (``loss =
"display"``, :data:`LOSSES`), or the identity (``"linear"``: linear RGB, where HDR
highlights dominate). The image I is the mean of the pixel's samples along the very
camera rays ``mi.render`` traces (seed 0, the box filter), so it is the local model's
render itself.

Optimizer: Adam (``mi.ad.Adam``) from the as-given values, :data:`LEARNING_RATES` per
kind; projection onto the bounds after every step. The budget is ``iterations`` steps or
``budget`` seconds, whichever ends first. A plateau (the best loss improved by less than
:data:`CONVERGED`, relative, over :data:`PATIENCE` steps) halves every step size and restarts
from the best iterate; after :data:`DECAYS` plateaus (or at a loss of :data:`EXACT`) the fit
has converged. The best
iterate is kept; the fitted cost is measured on a real render of the scene with the fitted
parameters (``localmodel.Renderer``), and where its loss is not lower than as given (or, per
rung, :func:`worse`: its covered SSIM or FLIP is worse), the as-given parameters are the fit:
never worse than as given. A non-finite loss or gradient
stops the fit with the last good iterate and says so (``FitResult.stopped``).

Nothing here is random: the rays are ``mi.render``'s with seed 0 and Adam is
deterministic; the fit runs Dr.Jit's LLVM backend on one thread (``Fitter.run``,
``deterministic``), so that the gradients' sums over pixels have one order: a fit is
bit-for-bit repeatable (the ``seed`` it records is that render seed).

What the gradient does not see: the directional albedo A(s, N.V) of the ``albedo`` ambient
is a table per given s, held at the given s during the fit (the real render of the
fitted scene uses the fitted s).
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import drjit as dr
import mitsuba as mi
import numpy as np

from lightcheck.localmodel import PRESETS
from lightcheck.localmodel import frame as frame_module
from lightcheck.localmodel import traced as traced_module
from lightcheck.localmodel.illumination import SurfaceMaterial
from lightcheck.localmodel.renderer import Renderer
from lightcheck.localmodel.traced import MaterialConstants
from lightcheck.scenes import diskcache
from lightcheck.scenes import stage as stage_module

from ..figures import metrics
from ..store import storage
from ..store.result import json_safe
from . import ablate
from .local_renders import scene_key

#: The kinds of free parameter.
KINDS = ("kd", "ks", "shininess", "ka", "light")
#: The losses: "display" (default) L2 on gamma-encoded values ((x + eps)^(1/2.2), no clip:
#: closer to what SSIM and FLIP see, highlights above white compressed, not cut, so every
#: pixel keeps a gradient), "linear" L2 on linear RGB (dominated by HDR highlights).
LOSSES = ("display", "linear")
DEFAULT_LOSS = "display"
GAMMA = 2.2
GAMMA_EPS = 1e-4
#: Adam's step per parameter kind (K in [0, 1]; t = log s; u = log of a light's scale).
LEARNING_RATES = {"kd": 0.02, "ks": 0.02, "ka": 0.02, "shininess": 0.05, "light": 0.05}
#: Converged: the best loss improved by less than this share over the last PATIENCE steps.
CONVERGED = 1e-4
PATIENCE = 8
#: Plateaus: each halves every step size and restarts from the best iterate; after DECAYS of
#: them the fit has converged. A loss at or below EXACT has converged too.
DECAYS = 6
EXACT = 1e-12
#: Before Adam, every light is scaled by the common factor 2^k, k in this range, with the
#: lowest loss (``Fitter.scale_start``; docs/fitting.md "The lights' scale first").
SCALE_SEARCH = tuple(range(-6, 3))


@dataclass(frozen=True)
class Stopping:
    """When a fit has converged: the best loss improved by less than ``tolerance`` (relative)
    over ``patience`` steps is a plateau; each plateau halves every step size and restarts
    from the best iterate, and after ``decays`` of them (or at a loss of :data:`EXACT`) the
    fit has converged. ``lightcheck fit``'s default is :data:`STRICT`; the report uses a
    looser rule (``report/measure.py``, docs/fitting.md "In the report").

    ``progress`` (None: not checked) keeps a fit that is still falling from stopping on a slow
    start: a plateau also needs the best loss's gain over the last ``patience`` steps to be at
    most ``progress`` of its gain since the first step. A fit that has fallen far and flattened
    stops as without it; one that has not moved at all (nothing to recover) too; one that
    falls slowly but steadily runs until the last ``patience`` steps are at most that share of
    its way (at a constant rate, patience / progress steps)."""

    tolerance: float = CONVERGED
    patience: int = PATIENCE
    decays: int = DECAYS
    progress: float | None = None

    def plateau(self, since: int, history: list[float]) -> bool:
        """Is this a plateau: ``since`` steps without a gain of ``tolerance``, ``history`` the
        loss after each step so far (the best loss after a step is its running minimum)?"""
        if since < self.patience:
            return False
        if self.progress is None or len(history) <= self.patience:
            return True
        best = min(history)
        gain, way = min(history[: -self.patience]) - best, history[0] - best
        return gain <= self.progress * way


STRICT = Stopping()
#: Why a fit stopped (``FitResult.stop``): converged by the rule, at a loss of EXACT, its
#: step cap, its time cap, a non-finite loss or gradient, or nothing to fit (0 steps).
STOPS = ("converged", "exact", "step cap", "time cap", "non-finite", "nothing to fit")
#: The stops that are a cap, not convergence: the fitted cost is then an upper bound on the
#: structural cost (a longer fit could lower it).
CAPS = ("step cap", "time cap")


def capped(fitted: dict) -> bool:
    """Did a cap stop this fit (a ``RungFit.as_dict()``) before it converged?"""
    return fitted.get("stop") in CAPS


#: The defaults of ``lightcheck fit``.
DEFAULT_ITERATIONS = 100
DEFAULT_BUDGET_S = 60.0
#: The render seed the fit's rays come from (``localmodel.Renderer`` renders with seed 0).
SEED = 0


class FitError(ValueError):
    """Input a fit cannot run on (one line: what and why)."""


@dataclass(frozen=True)
class Bounds:
    """The parameters' box: K (Kd, Ks, Ka) in [0, k_max], s in [s_min, s_max]."""

    k_max: float = 1.0
    s_min: float = 1e-3
    s_max: float = 1e5

    def check(self) -> None:
        if not (math.isfinite(self.k_max) and self.k_max > 0):
            raise FitError(f"bounds: K in [0, {self.k_max}] is empty or not finite")
        if not (0 < self.s_min < self.s_max and math.isfinite(self.s_max)):
            raise FitError(
                f"bounds: shininess in [{self.s_min}, {self.s_max}] cannot be met "
                "(need 0 < s_min < s_max, finite)"
            )


@dataclass(frozen=True)
class Parameter:
    """One free parameter: ``key`` (``material.NAME.kd``, ``light.J.color``), its given value."""

    key: str
    kind: str  # "kd" | "ks" | "ka" | "shininess" | "light"
    index: int  # distinct material index, or light index
    given: tuple | float


@dataclass
class FitResult:
    """A fit of one (scene, config) to one image."""

    parameters: dict  # key -> {"given": ..., "fitted": ...}
    loss_given: float
    loss_fitted: float  # of the real render with the fitted parameters
    iterations: int
    loss_history: list
    converged: bool
    stopped: str | None  # why the fit stopped early ("nan gradient at step 7"), else None
    seconds: float
    scene: object  # the scene with the fitted parameters
    seed: int = SEED
    kept_given: bool = False  # the fit was not better than as given: the given values are kept
    image: np.ndarray | None = field(default=None, repr=False)
    stop: str = "step cap"  # one of STOPS

    def values(self) -> dict:
        return {k: v["fitted"] for k, v in self.parameters.items()}

    def as_given(self, fitter: Fitter) -> FitResult:
        """This fit with the as-given parameters kept (it was not better)."""
        params = {k: {"given": v["given"], "fitted": v["given"]} for k, v in self.parameters.items()}
        return replace(
            self,
            parameters=params,
            loss_fitted=self.loss_given,
            scene=fitter.scene,
            kept_given=True,
            image=fitter.given_image,
        )


def _material_names(scene, distinct, config=None) -> list[str]:
    """A name for each distinct material: the first of the scene's names with its values."""
    names: list[str] = [""] * len(distinct)
    index = {replace(m, albedo_row=0, gltf_row=0): i for i, m in enumerate(distinct)}
    for o in scene.objects:
        i = index[MaterialConstants.of(scene.material_of(o), config)]
        if not names[i]:
            names[i] = o.material if isinstance(o.material, str) else f"m{i}"
    return names


def reaching_fields(traced) -> dict[str, bool]:
    """Which material fields reach the image (``Traced.material_fields`` less those with no
    path to a pixel): without lights, Kd only through the ``albedo`` ambient, Ks only through
    it too, and the shininess not at all (the albedo table is held at the given s)."""
    need = dict(traced.material_fields())
    if not traced.lights:
        need["kd"] = need["kd"] and traced.uses_albedo
        need["ks"] = need["ks"] and traced.uses_albedo
        need["shininess"] = False
    return need


def free_parameters(scene, traced) -> list[Parameter]:
    """The classic model's parameters that reach ``traced``'s image (:func:`reaching_fields`)."""
    need = reaching_fields(traced)
    params: list[Parameter] = []
    for i, (m, name) in enumerate(
        zip(traced.distinct_materials, _material_names(scene, traced.distinct_materials, traced.config))
    ):
        if m.gltf:  # its own BRDF (base colour, metallic, roughness): no classic parameter
            continue
        if need["kd"]:
            params.append(Parameter(f"material.{name}.kd", "kd", i, m.kd))
        if m.has_specular and need["ks"]:
            params.append(Parameter(f"material.{name}.ks", "ks", i, m.ks))
        if m.has_specular and need["shininess"]:
            params.append(Parameter(f"material.{name}.shininess", "shininess", i, m.shininess))
        if need["ka"]:
            params.append(Parameter(f"material.{name}.ka", "ka", i, m.ka))
    for j, light in enumerate(traced.lights):
        params.append(Parameter(f"light.{j}.color", "light", j, tuple(light.color)))
    return params


@dataclass
class _FitFrame(frame_module.Frame):
    """A frame whose materials are read from differentiable values (one per distinct material)."""

    values: dict = field(default_factory=dict)  # (kind, index) -> Dr.Jit value
    #: the world-space (positions, normals), evaluated once: they do not depend on the fitted
    #: values (:meth:`world_vertices`)
    world: tuple | None = None

    def world_vertices(self) -> tuple[mi.Point3f, mi.Vector3f]:
        """``Frame.world_vertices``, computed on the first step and kept: a step's vertex stage
        then runs only the kernels that read the fitted values (flat and Gouraud lighting)."""
        if self.world is None:
            self.world = super().world_vertices()
            dr.eval(*self.world)
        return self.world

    def _material(self, obj: mi.UInt32, active: mi.Bool | bool = True) -> SurfaceMaterial:
        """The frame's untextured material with the fitted fields (``Frame.material`` applies
        a base-colour texture on top, as for the given values)."""
        traced = self.traced
        distinct = traced.distinct_materials
        index = dr.gather(mi.UInt32, self.arrays.material_index, obj, active) if len(distinct) > 1 else None

        def pick(make):
            out = make(0)
            for k in range(1, len(distinct)):
                out = dr.select(index == k, make(k), out)
            return out

        width = dr.width(obj)

        def value(kind, k):
            v = self.values.get((kind, k))
            if v is not None:
                if dr.width(v) == width > 1:  # spread already (s, not log s: :meth:`lit`)
                    return v
                # one value per hit, not a width-1 one: Dr.Jit 1.5's dr.if_stmt (the frame's
                # branch on hit.valid) returns a wrong gradient, or corrupts the heap, for a
                # branch output of width 1 that depends on a differentiable variable, which is
                # what Ka*Ia is without lights (docs/fitting.md "ambient_sphere")
                v = mi.Float(dr.exp(v)) if kind == "shininess" else v
                return v + dr.zeros(type(v), width)
            m = distinct[k]
            return {
                "kd": mi.Color3f(m.kd),
                "ks": mi.Color3f(m.ks),
                "ka": mi.Color3f(m.ka),
                "shininess": mi.Float(m.shininess),
            }[kind]

        need = traced.material_fields()
        fields = {
            kind: pick(lambda k, kind=kind: value(kind, k)) if need[kind] else None
            for kind in ("kd", "ks", "ka", "shininess")
        }
        # the rest (blinn, the albedo rows and tables, a glTF material's own fields) as the
        # frame reads them
        return replace(super()._material(obj, active), **fields)

    def lit(self, lighting, positions: mi.Point3f, normals: mi.Vector3f, width: int) -> mi.Color3f:
        """The vertex stage's lighting kernel with every fitted value (the materials' and the
        lights' colours) spread to its ``width`` by one :class:`_Spread`: their gradients are
        then one kernel, not one each (docs/fitting.md "What a step costs")."""
        values, traced = self.values, self.traced
        fitted = [j for j, light in enumerate(traced.lights) if dr.is_array_v(light.color)]
        # s = exp(t) before the spread, as _material takes it at width 1 (the same rounding)
        own = [mi.Float(dr.exp(v)) if kind == "shininess" else v for (kind, _), v in values.items()]
        spread = dr.custom(_Spread, [*own, *(traced.lights[j].color for j in fitted)], width)
        lights = list(traced.lights)
        for j, color in zip(fitted, spread[len(values) :]):
            lights[j] = replace(lights[j], color=color)
        self.values = dict(zip(values, spread[: len(values)]))
        self.traced = replace(traced, lights=tuple(lights))
        try:
            return lighting(self, positions, normals)
        finally:
            self.values, self.traced = values, traced


class _Spread(dr.CustomOp):
    """Width-1 values spread to ``width`` entries (``v + zeros(width)``), differentiable.

    Dr.Jit reduces the gradient of a width-1 variable read at width N on its own (``dr.sum`` of
    that one gradient's expression, evaluated there): a Gouraud rung with six materials has 63
    such values, and each re-ran the vertex stage's whole backward in a kernel of its own. Here
    the gradients of all of them are evaluated in one kernel and then reduced by the same
    ``dr.sum``: the same gradients, bit for bit, in one kernel instead of 63."""

    def eval(self, values, width):
        self.width = width
        return [v + dr.zeros(type(v), width) for v in values]

    def forward(self):
        self.set_grad_out([g + dr.zeros(type(g), self.width) for g in self.grad_in("values")])

    def backward(self):
        grads = self.grad_out()
        dr.eval(grads)
        self.set_grad_in("values", [_summed(g, self.width) for g in grads])


def _summed(grad, width: int):
    """The sum of a spread value's gradient over its entries (a width-1 one stands for all)."""
    if dr.size_v(grad) == dr.Dynamic:  # a Float
        return dr.sum(grad) if dr.width(grad) > 1 else grad * width
    return type(grad)(*(_summed(c, width) for c in grad))


def _pixel_means(colors: mi.Color3f, spp: int) -> mi.Color3f:
    return mi.Color3f(*(dr.block_sum(c, spp) * (1.0 / spp) for c in colors))


class Fitter:
    """The differentiable local model of one (scene, config) against one image."""

    def __init__(
        self,
        scene,
        config,
        target: np.ndarray,
        mask: np.ndarray | None = None,
        spp: int | None = None,
        bounds: Bounds = Bounds(),
        free=None,
        loss: str = DEFAULT_LOSS,
    ):
        """``free``: the parameter kinds to fit (``KINDS``; default all), the rest held."""
        bounds.check()
        unknown = set(free or ()) - set(KINDS)
        if unknown:
            raise FitError(f"parameters: unknown kind {sorted(unknown)[0]!r} (known: {', '.join(KINDS)})")
        self.scene, self.config, self.bounds = scene, config, bounds
        self.renderer = Renderer(scene, config, spp)
        samples = self.renderer.render_samples()
        self.spp = self.renderer.spp
        self.given_image = samples.image
        h, w = samples.image.shape[:2]
        if target.shape != (h, w, 3):
            raise FitError(f"the image is {target.shape[1]}x{target.shape[0]}, the scene renders {w}x{h}")
        if mask is None:
            mask = stage_module.covered_mask(scene, self.renderer.stage)
        self.mask = np.asarray(mask, bool)
        self.rays = mi.Ray3f(
            mi.Point3f(np.ascontiguousarray(samples.o.T)), mi.Vector3f(np.ascontiguousarray(samples.d.T))
        )
        flat = target.reshape(-1, 3).astype(np.float32)
        weight = self.mask.reshape(-1).astype(np.float32)
        if loss not in LOSSES:
            raise FitError(f"loss: unknown {loss!r} (known: {', '.join(LOSSES)})")
        self.loss_name = loss
        self.reference = flat
        encoded = self._encode_np(flat)
        self.target = mi.Color3f(np.ascontiguousarray(encoded.T.astype(np.float32)))
        self.weight = mi.Float(weight)
        self.norm = float(max((encoded**2 * weight[:, None]).sum(), 1e-30))
        base = self.renderer.frame
        self.traced = replace(base.traced, shininess_bits=0)
        self.parameters = [p for p in free_parameters(scene, self.traced) if free is None or p.kind in free]
        self.frame = _FitFrame(self.traced, base.arrays, base.stage)
        # what the camera rays hit does not depend on the fitted values: intersected once
        # (every step's forward and backward kernels then gather from it, with no ray cast)
        self.hit = hit = self.frame.intersect(self.rays)
        dr.eval(hit.valid, hit.obj, hit.face, *hit.vertices, *hit.weights, hit.view)
        for p in self.parameters:
            if p.kind == "shininess" and not float(p.given) <= bounds.s_max:
                raise FitError(
                    f"{p.key}: the given {p.given} lies outside the bounds [{bounds.s_min}, {bounds.s_max}]"
                )
            if p.kind in ("kd", "ks", "ka") and not all(0 <= c <= bounds.k_max for c in p.given):
                raise FitError(
                    f"{p.key}: the given {list(p.given)} lies outside the bounds [0, {bounds.k_max}]"
                )

    # -- parameters <-> optimizer variables -------------------------------------------

    def initial(self) -> dict:
        """The optimizer's variables at the as-given values (key -> Dr.Jit value)."""
        out = {}
        for p in self.parameters:
            if p.kind == "shininess":
                out[p.key] = mi.Float(math.log(max(float(p.given), self.bounds.s_min)))
            elif p.kind == "light":
                out[p.key] = mi.Color3f(0.0)
            else:
                out[p.key] = mi.Color3f(p.given)
        return out

    def project(self, key: str, value):
        p = self._by_key[key]
        if p.kind == "shininess":
            return dr.clip(value, math.log(self.bounds.s_min), math.log(self.bounds.s_max))
        if p.kind == "light":
            return dr.clip(value, -30.0, 30.0)
        return dr.clip(value, 0.0, self.bounds.k_max)

    @property
    def _by_key(self) -> dict:
        return {p.key: p for p in self.parameters}

    def readable(self, values: dict) -> dict:
        """The parameters' values in the scene's terms (s, not log s; colours, not scales)."""
        out = {}
        for p in self.parameters:
            v = np.array(values[p.key], dtype=np.float64).ravel()
            if p.kind == "shininess":
                out[p.key] = float(np.exp(v[0]))
            elif p.kind == "light":
                out[p.key] = tuple(float(g * math.exp(u)) for g, u in zip(p.given, v))
            else:
                out[p.key] = tuple(float(x) for x in v)
        return out

    # -- the differentiable render and its loss -------------------------------------------

    def _bind(self, values: dict) -> None:
        mats, lights = {}, list(self.traced.lights)
        for p in self.parameters:
            if p.kind == "light":
                lights[p.index] = replace(lights[p.index], color=mi.Color3f(p.given) * dr.exp(values[p.key]))
            else:
                mats[(p.kind, p.index)] = values[p.key]
        self.frame.traced = replace(self.traced, lights=tuple(lights))
        self.frame.values = mats

    def image(self, values: dict) -> mi.Color3f:
        """The local model's pixels (width H*W) with ``values``, differentiable."""
        self._bind(values)
        self.frame.prepare()
        colors = self.frame.shade_pixels(self.hit)
        dr.eval(colors)  # the three channels in one kernel (each pixel mean would run its own)
        return _pixel_means(colors, self.spp)

    def loss(self, values: dict) -> mi.Float:
        """sum_covered |I - R|^2 / sum_covered |R|^2 (linear RGB)."""
        diff = self._encode(self.image(values)) - self.target
        return dr.sum(dr.squared_norm(diff) * self.weight) * (1.0 / self.norm)

    def _encode(self, x):
        if self.loss_name == "linear":
            return x
        return dr.power(dr.maximum(x, 0.0) + GAMMA_EPS, 1.0 / GAMMA) - GAMMA_EPS ** (1.0 / GAMMA)

    def _encode_np(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, np.float64)
        if self.loss_name == "linear":
            return x
        return (np.maximum(x, 0.0) + GAMMA_EPS) ** (1.0 / GAMMA) - GAMMA_EPS ** (1.0 / GAMMA)

    def gradient(self, values: dict) -> tuple[float, dict]:
        """The loss and its gradient with respect to the optimizer's variables."""
        vals = {k: type(v)(dr.detach(v)) for k, v in values.items()}
        for v in vals.values():
            dr.enable_grad(v)
        loss = self.loss(vals)
        dr.backward(loss)
        return float(loss[0]), {k: np.array(dr.grad(v), dtype=np.float64).ravel() for k, v in vals.items()}

    # -- the fit ------------------------------------------------------------------------

    def run(
        self,
        iterations: int = DEFAULT_ITERATIONS,
        budget: float = DEFAULT_BUDGET_S,
        learning_rates: dict | None = None,
        deterministic: bool = True,
        stopping: Stopping = STRICT,
        scale_search: bool = True,
    ) -> FitResult:
        """Adam from the as-given values (see the module's docstring for the rules), the
        lights first scaled by the best common power of 2 (:meth:`scale_start`, unless
        ``scale_search`` is off).

        ``deterministic``: run Dr.Jit's LLVM thread pool with one thread during the fit, so
        that the gradients' reductions over pixels always sum in one order (with several
        threads they differ in the last bits from run to run, and Adam's path with them).
        """
        threads = dr.thread_count()
        if deterministic:
            dr.set_thread_count(1)
        try:
            return self._run(iterations, budget, learning_rates, stopping, scale_search)
        finally:
            dr.set_thread_count(threads)

    def scale_start(self, values: dict) -> dict:
        """``values`` with every light scaled by the one common factor 2^k, k in
        :data:`SCALE_SEARCH`, whose image has the lowest loss (the as-given scale, k = 0, on a
        tie): Adam then starts there. Without a free light colour, ``values`` as they are.

        Why (docs/fitting.md "The lights' scale first"): where a rung lacks 1/d^2 (the classic
        preset's "no attenuation") the as-given lights are 10-20x too bright and the clamp to
        [0, 1] saturates the lit pixels, where the gradient is 0; Adam then creeps through a
        plateau for 50-100 steps, and a loose stopping rule stops on it (spot_pawns' classic
        rung: a loss of 0.42 where the optimum is 0.19). The loss along the one scale every
        rung has is cheap to evaluate (a forward render per point, no gradient)."""
        lights = [p.key for p in self.parameters if p.kind == "light"]
        if not lights:
            return values
        best_k, best_loss = 0, math.inf
        for k in SCALE_SEARCH:
            trial = dict(values)
            for key in lights:
                trial[key] = dr.opaque(mi.Color3f, k * math.log(2.0))
            loss = float(self.loss(trial)[0])
            if math.isfinite(loss) and (loss < best_loss or (loss == best_loss and k == 0)):
                best_k, best_loss = k, loss
        out = dict(values)
        for key in lights:
            out[key] = mi.Color3f(best_k * math.log(2.0))
        return out

    def loss_and_gradients(self, opt, keys: list) -> tuple[float, list[np.ndarray]]:
        """One Adam step's loss at the optimizer ``opt``'s variables ``keys`` and their
        gradients (NumPy): the step's forward and backward (:meth:`advance` then moves them)."""
        loss = self.loss({k: opt[k] for k in keys})
        if not dr.grad_enabled(loss):  # before dr.backward, which refuses it
            raise FitError(
                "nothing to fit: no free parameter changes the image (the loss does not depend on any)"
            )
        dr.backward(loss)
        value = float(loss[0])
        grads = [dr.grad(opt[k]) for k in keys]
        dr.eval(grads)  # in one kernel, not one per parameter
        return value, [np.array(g) for g in grads]

    def advance(self, opt, keys: list) -> None:
        """Adam's step on ``opt``'s variables ``keys``, each projected onto its bounds."""
        opt.step()
        for k in keys:
            opt[k] = self.project(k, opt[k])

    def _run(
        self,
        iterations: int,
        budget: float,
        learning_rates: dict | None,
        stopping: Stopping,
        scale_search: bool = True,
    ) -> FitResult:
        if iterations < 1:
            raise FitError(f"iterations: {iterations}: need at least 1")
        if not (budget > 0):
            raise FitError(f"budget: {budget} s: need more than 0 seconds")
        if not self.parameters:
            raise FitError("nothing to fit: the scene has no free material or light parameter")
        rates = {p.key: dict(LEARNING_RATES, **(learning_rates or {}))[p.kind] for p in self.parameters}
        start = time.perf_counter()
        opt = mi.ad.Adam(lr=1.0)
        initial = self.initial()
        if scale_search:
            initial = self.scale_start(initial)
        for key, value in initial.items():
            opt[key] = value
        opt.set_learning_rate(rates)
        keys = list(rates)
        best = {k: _snapshot(opt[k]) for k in keys}
        best_loss, history, stopped, converged, steps = math.inf, [], None, False, 0
        stop = "step cap"
        since, decays = 0, 0  # steps since the best loss last improved by CONVERGED; halvings
        for step in range(iterations):
            value, grads = self.loss_and_gradients(opt, keys)
            if step == 0 and all(not np.any(g) for g in grads):
                raise FitError("nothing to fit: no free parameter changes the image (every gradient is 0)")
            if not math.isfinite(value) or not all(np.isfinite(g).all() for g in grads):
                what = "loss" if not math.isfinite(value) else "gradient"
                stopped = f"non-finite {what} at step {step}: kept the last good iterate"
                stop = "non-finite"
                break
            history.append(value)
            steps = step + 1
            since = 0 if value < best_loss * (1 - stopping.tolerance) else since + 1
            if value < best_loss:
                best_loss, best = value, {k: _snapshot(opt[k]) for k in keys}
            if value <= EXACT:
                converged, stop = True, "exact"
                break
            if stopping.plateau(since, history):  # halve the steps, restart from the best
                decays += 1
                if decays > stopping.decays:
                    converged, stop = True, "converged"
                    break
                rates = {k: r * 0.5 for k, r in rates.items()}
                for k in keys:
                    opt[k] = type(opt[k])(best[k])
                opt.reset()
                opt.set_learning_rate(rates)
                since = 0
            else:
                self.advance(opt, keys)
            if time.perf_counter() - start > budget:
                stopped = f"time budget of {budget:g} s spent after {steps} steps"
                stop = "time cap"
                break
        fitted = self.readable(best)
        given = {p.key: p.given for p in self.parameters}
        scene = with_parameters(self.scene, self.parameters, fitted)
        # the fitted values change no geometry, camera or texture: the given scene's stage
        image = Renderer(scene, self.config, self.spp, stage=self.renderer.stage).render()
        loss_given = self.image_loss(self.given_image)
        loss_fitted = self.image_loss(image)
        kept = not loss_fitted < loss_given
        if kept:
            fitted, scene, image, loss_fitted = given, self.scene, self.given_image, loss_given
        params = {k: {"given": _plain(given[k]), "fitted": _plain(fitted[k])} for k in given}
        return FitResult(
            params,
            loss_given,
            loss_fitted,
            steps,
            history,
            converged,
            stopped,
            time.perf_counter() - start,
            scene,
            kept_given=kept,
            image=image,
            stop=stop,
        )

    def image_loss(self, image: np.ndarray) -> float:
        """The loss of a rendered (H, W, 3) image, in float64."""
        d = ((self._encode_np(image.reshape(-1, 3)) - self._encode_np(self.reference)) ** 2).sum(-1)
        d = d.reshape(image.shape[:2])
        return float((d * self.mask).sum() / self.norm)


def _snapshot(value) -> np.ndarray:
    return np.array(dr.detach(value))


def _plain(v):
    return float(v) if isinstance(v, (int, float)) else [float(x) for x in v]


def with_parameters(scene, parameters: list[Parameter], values: dict):
    """``scene`` with each free parameter set to ``values[key]`` (every material with the
    distinct values of a fitted one takes them; lights by index)."""
    updates: dict[int, dict] = {}
    for p in parameters:
        if p.kind != "light":
            field_name = {"kd": "kd", "ks": "ks", "ka": "ka", "shininess": "shininess"}[p.kind]
            updates.setdefault(p.index, {})[field_name] = values[p.key]
    lights = list(scene.lights)
    for p in parameters:
        if p.kind == "light":
            lights[p.index] = lights[p.index].model_copy(update={"color": tuple(values[p.key])})
    return scene.model_copy(update={"lights": lights, "materials": _materials_with(scene, updates)})


def _materials_with(scene, updates: dict[int, dict]) -> dict:
    distinct = traced_module.of(scene, PRESETS["physical"]).distinct_materials
    index = {replace(m, albedo_row=0): i for i, m in enumerate(distinct)}
    out = {}
    for name, material in scene.materials.items():
        i = index.get(MaterialConstants.of(material))
        out[name] = material.model_copy(update=updates.get(i, {})) if i is not None else material
    return out


# -- per rung of the approximation ladder -------------------------------------------------


@dataclass(frozen=True)
class RungFit:
    """One rung's cost as given and fitted (covered figures), and its fit."""

    name: str
    config: object
    as_given: metrics.Metrics
    fitted: metrics.Metrics
    fit: FitResult

    def as_dict(self) -> dict:
        def figures(m: metrics.Metrics) -> dict:
            h = m.headline
            return {"ssim": h.ssim, "flip": h.flip, "hdr_flip": h.hdr_flip, "energy": h.energy_ratio}

        given, fitted = figures(self.as_given), figures(self.fitted)
        return {
            "name": self.name,
            "as_given": given,
            "fitted": fitted,
            # tuning = as given - fitted, structural = fitted, on 1 - SSIM and FLIP
            "tuning": {"ssim_error": fitted["ssim"] - given["ssim"], "flip": given["flip"] - fitted["flip"]},
            "structural": {"ssim_error": 1.0 - fitted["ssim"], "flip": fitted["flip"]},
            "parameters": self.fit.parameters,
            "iterations": self.fit.iterations,
            "converged": self.fit.converged,
            "stopped": self.fit.stopped,
            "stop": self.fit.stop,
            "kept_given": self.fit.kept_given,
            "loss_given": self.fit.loss_given,
            "loss_fitted": self.fit.loss_fitted,
            "seconds": self.fit.seconds,
            "loss_history": self.fit.loss_history,
        }


def rungs(scene) -> list[tuple[str, object, object]]:
    """The approximation ladder's rungs as (name, scene, config): ``physical`` (Phong
    everywhere), each approximation that can matter alone on top of it (the ladder's own
    switches and relevance, :mod:`lightcheck.ablate`), and ``classic`` on the scene as written."""
    physical = PRESETS["physical"]
    phong = ablate.phong_everywhere(scene)
    out = [("physical", phong, physical)]
    ctx = ablate.Context(phong, physical, Renderer(phong, physical).render())
    for switch in ablate.APPROXIMATIONS:
        if switch.relevant(ctx) is None:
            s = ablate.matched_lights(phong) if switch.scale_lights else phong
            out.append((switch.name, s, replace(physical, **switch.changes)))
    out.append(("classic", scene, PRESETS["classic"]))
    return out


def worse(fitted: metrics.Metrics, given: metrics.Metrics) -> bool:
    """Is the fitted cost worse than as given on covered SSIM or FLIP (the loss is L2 on
    HDR: a fit to it can lower the loss and still look worse, e.g. under clamping)?"""
    f, g = fitted.headline, given.headline
    return f.ssim < g.ssim or f.flip > g.flip


def rung_names(scene) -> list[str]:
    return [name for name, _, _ in rungs(scene)]


def fit_rungs(
    scene,
    ref: np.ndarray,
    names=None,
    iterations: int = DEFAULT_ITERATIONS,
    budget: float = DEFAULT_BUDGET_S,
    hdr_flip: bool = True,
    progress=None,
    bounds: Bounds = Bounds(),
    free=None,
    loss: str = DEFAULT_LOSS,
    stopping: Stopping = STRICT,
) -> list[RungFit]:
    """Fit every rung (or those named) of ``scene``'s ladder to the reference ``ref``;
    at most ``iterations`` steps or ``budget`` seconds per rung, ``stopping`` the rule."""
    if iterations < 1:
        raise FitError(f"iterations: {iterations}: need at least 1")
    if not (budget > 0):
        raise FitError(f"budget: {budget} s: need more than 0 seconds")
    ladder = rungs(scene)
    if names:
        known = [n for n, _, _ in ladder]
        for n in names:
            if n not in known:
                raise FitError(f"rungs: no rung {n!r} on this scene (its rungs: {', '.join(known)})")
        ladder = [r for r in ladder if r[0] in names]
    mask = stage_module.covered_mask(scene)
    out = []
    nothing = []  # the rungs no free parameter changes (one reason per rung)
    for name, s, config in ladder:
        fitter = Fitter(s, config, ref, mask, bounds=bounds, free=free, loss=loss)
        try:
            result = fitter.run(iterations, budget, stopping=stopping)
        except FitError as exc:  # this rung has nothing to fit: as given (others may have)
            if not str(exc).startswith("nothing to fit") or len(ladder) == 1:
                raise
            nothing.append(str(exc))
            result = _nothing_to_fit(fitter, str(exc))
        given = metrics.compare(fitter.given_image, ref, hdr_flip=hdr_flip, mask=mask)
        fitted = (
            given if result.kept_given else metrics.compare(result.image, ref, hdr_flip=hdr_flip, mask=mask)
        )
        if worse(fitted, given):  # a lower loss, but a worse cost: as given is the fit
            result, fitted = result.as_given(fitter), given
        out.append(RungFit(name, config, given, fitted, result))
        if progress:
            progress()
    if len(nothing) == len(ladder):
        raise FitError(nothing[0])
    return out


def _nothing_to_fit(fitter: Fitter, why: str) -> FitResult:
    """A rung no free parameter changes: its as-given values, 0 steps, ``stopped`` says why."""
    given = {p.key: _plain(p.given) for p in fitter.parameters}
    loss = fitter.image_loss(fitter.given_image)
    return FitResult(
        {k: {"given": v, "fitted": v} for k, v in given.items()},
        loss,
        loss,
        0,
        [],
        True,
        why,
        0.0,
        fitter.scene,
        kept_given=True,
        image=fitter.given_image,
        stop="nothing to fit",
    )


# -- a diagnosis for a failing image ------------------------------------------------------

#: A fitted value this far from the scene's (as a ratio) is named by :func:`diagnose`.
DIAGNOSIS_RATIO = 1.25
#: What the diagnosis fits: the materials (the lights held: K and C trade one for the other).
DIAGNOSIS_KINDS = ("kd", "ks", "shininess", "ka")


@dataclass(frozen=True)
class Diagnosis:
    """The local model's material parameters fitted to an image under test, and in words."""

    fit: FitResult
    lines: tuple[str, ...]


def _mean(v) -> float:
    return float(np.mean(v)) if not isinstance(v, (int, float)) else float(v)


def diagnosis_lines(result: FitResult, ratio: float = DIAGNOSIS_RATIO) -> list[str]:
    """Per parameter that moved by more than ``ratio``: what the image looks like it used."""
    lines = []
    for key, p in result.parameters.items():
        name, kind = key.split(".")[1], key.split(".")[-1]
        given, fitted = _mean(p["given"]), _mean(p["fitted"])
        if kind == "shininess":
            if given > 0 and not 1 / ratio <= fitted / given <= ratio:
                lines.append(f"{name}: shininess looks like {fitted:.3g} (scene: {given:.3g})")
        elif given > 0 and fitted / given > ratio:
            lines.append(
                f"{name}: {kind} looks {fitted / given:.2g}x too bright "
                f"({_fmt(p['fitted'])}, scene: {_fmt(p['given'])})"
            )
        elif given > 0 and fitted / given < 1 / ratio:
            lines.append(
                f"{name}: {kind} looks {given / max(fitted, 1e-12):.2g}x too dark "
                f"({_fmt(p['fitted'])}, scene: {_fmt(p['given'])})"
            )
        elif given == 0 and fitted > 0.05:
            lines.append(f"{name}: {kind} looks like {_fmt(p['fitted'])} (scene: 0)")
    explained = result.loss_given > 0 and result.loss_fitted < 0.25 * result.loss_given
    if not lines:
        lines.append(
            "no material parameter looks far from the scene's: the difference is not "
            "explained by a wrong uniform"
        )
    elif not explained:
        lines.append(
            f"(the fitted parameters explain only part of the difference: loss "
            f"{result.loss_given:.3g} -> {result.loss_fitted:.3g})"
        )
    return lines


def _fmt(v) -> str:
    return f"{v:.3g}" if isinstance(v, (int, float)) else "(" + ", ".join(f"{x:.2f}" for x in v) + ")"


def interior(mask: np.ndarray) -> np.ndarray:
    """The covered pixels whose 8 neighbours are covered too (the silhouettes left out)."""
    m = np.pad(np.asarray(mask, bool), 1)
    out = np.ones_like(mask, dtype=bool)
    h, w = out.shape
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            out &= m[dy : dy + h, dx : dx + w]
    return out


def diagnose(
    scene,
    image: np.ndarray,
    config=None,
    mask=None,
    iterations: int = 300,
    budget: float = 30.0,
    loss: str = DEFAULT_LOSS,
) -> Diagnosis:
    """Fit the local model's materials (``config``: the scene's own by default) to ``image``
    (a GLSL render, a golden) and say which parameters it looks like it used. The pixels:
    the covered ones off the silhouettes (:func:`interior`: a rasterizer's edge coverage
    differs from the ray-cast one, and those pixels would pull the parameters)."""
    from lightcheck.localmodel import resolve

    if mask is None:  # away from silhouettes, where another rasterizer's coverage differs
        mask = interior(stage_module.covered_mask(scene))
    fitter = Fitter(
        scene,
        config or resolve(scene.local),
        np.asarray(image, np.float32),
        mask,
        free=DIAGNOSIS_KINDS,
        loss=loss,
    )
    result = fitter.run(iterations, budget)
    return Diagnosis(result, tuple(diagnosis_lines(result)))


# -- the fits' cache (for the report's cards) -----------------------------------------------

#: The fits' folder under the cache root (docs/caches.md).
FOLDER = "fits"


def cache_path(
    scene,
    rung: str,
    reference_key: str,
    iterations: int,
    budget: float,
    loss: str = DEFAULT_LOSS,
    stopping: Stopping = STRICT,
) -> Path:
    """Where a rung's fit is cached: keyed by the scene (as the local model renders it), the
    rung, the reference it was fitted to, the budget, stopping rule and loss, and the code
    (this module and the local model's package: a change to either fits again)."""
    from lightcheck import localmodel

    code = diskcache.code_fingerprint([sys.modules[__name__], localmodel])[:12]
    key = hashlib.sha256(
        json.dumps(
            [scene_key(scene), rung, reference_key, iterations, budget, loss, list(vars(stopping).values())]
        ).encode()
    ).hexdigest()[:20]
    return storage.cache_root() / FOLDER / f"{key}-{code}.json"


def _parse_cached(value) -> dict:
    if not (
        isinstance(value, dict)
        and isinstance(value.get("name"), str)
        and isinstance(value.get("as_given"), dict)
        and isinstance(value.get("fitted"), dict)
    ):
        raise ValueError("not a cached fit")
    return value


def cached_rung_fits(
    scene,
    ref: np.ndarray,
    reference_key: str,
    names=None,
    iterations: int = DEFAULT_ITERATIONS,
    budget: float = DEFAULT_BUDGET_S,
    loss: str = DEFAULT_LOSS,
    hdr_flip: bool = True,
    stopping: Stopping = STRICT,
) -> list[dict]:
    """:meth:`RungFit.as_dict` of each rung (or those named), from the cache where present
    (each dict then has ``"cached": True``), else fitted and stored (``"cached": False``)."""
    wanted = names or rung_names(scene)
    out: dict[str, dict] = {}
    for name in wanted:
        hit = diskcache.load_json(
            cache_path(scene, name, reference_key, iterations, budget, loss, stopping), _parse_cached
        )
        if hit is not None:
            out[name] = dict(hit, cached=True)
    missing = [n for n in wanted if n not in out]
    if missing:
        for f in fit_rungs(scene, ref, missing, iterations, budget, hdr_flip, loss=loss, stopping=stopping):
            d = json_safe(f.as_dict())
            path = cache_path(scene, f.name, reference_key, iterations, budget, loss, stopping)
            diskcache.store_json(path, d, "the fit cache")
            out[f.name] = dict(d, cached=False)
    return [out[n] for n in wanted]
