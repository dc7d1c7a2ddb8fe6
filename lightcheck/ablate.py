"""Two ladders: what each approximation costs, and what each mistake costs (docs/physics.md).

**Approximations** (choices the lecture makes on purpose), on top of ``physical``:

1. ``physical`` -- the preset that equals the reference where it simulates nothing the
   local model lacks, with Phong shading forced on *every* object (so no shading switch
   hides in what remains);
2. each approximation alone on top of it -- only those that can matter for the scene;
   the others are listed with the reason;
3. ``+ shadow rays`` where the reference has shadows;
4. ``classic`` -- all of them together, on the scene as written.

What no switch removes is split, wherever a scene has more than one of them, into light
size (the reference with each area light replaced by a point of the same intensity; on the
direct light where the scene has indirect light),
ambient occlusion (the reference's ambient-only render against the local model's
unoccluded ambient), indirect light (``path`` against ``direct``) and the reference's own
noise floor (two references with independent seeds).

**Mistakes** (bugs the lecture warns against), on top of ``classic``: each alone, then
``naive`` (all of them).

Every switch is data: its kind, the config change, a relevance predicate, the formula it
computes next to the one it replaces, and what it drops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, Literal

import numpy as np

from lightcheck import localmodel, reference
from lightcheck.localmodel import PRESETS
from lightcheck.reference.plan import plan
from lightcheck.scenes import geometry, stage as stage_module
from lightcheck.scenes.schema import MIN_ALPHA, PointLight

from . import metrics
from .local_renders import LocalRenders

Kind = Literal["approximation", "mistake"]


@dataclass(frozen=True)
class Context:
    """What a relevance predicate may look at: the scene, the ladder's base config, its image."""
    scene: object
    base: object          # LocalConfig of the base rung
    base_image: np.ndarray


@dataclass(frozen=True)
class Switch:
    """One approximation or mistake: the config change that turns it on, and what it means.

    ``relevant(ctx)`` is None where the switch can change the scene's image, else the
    reason it cannot. ``formula`` is (what the rung computes, what its base computes).
    ``scale_lights`` (the no-attenuation rung) rescales the scene's lights to match.
    """
    name: str
    kind: Kind
    changes: dict
    what: str
    drops: str
    formula: tuple[str, str]
    relevant: Callable[[Context], str | None] = field(repr=False, compare=False)
    scale_lights: bool = False

    def as_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "changes": dict(self.changes),
                "what": self.what, "drops": self.drops, "formula": list(self.formula)}


# -- relevance predicates ------------------------------------------------------------------

def _shadings(ctx: Context) -> set:
    return {obj.shading or ctx.base.shading for obj in ctx.scene.objects}


def _always(ctx):
    return None


def _has_specular(ctx):
    """A Phong or Blinn-Phong specular lobe (a gltf material's is its own BRDF on physical)."""
    used = (ctx.scene.material_of(o) for o in ctx.scene.objects)
    return None if any(m.has_specular and m.model != "gltf" for m in used) else "no specular material"


def _gltf_materials(ctx):
    return [m for m in (ctx.scene.material_of(o) for o in ctx.scene.objects) if m.model == "gltf"]


def _has_gltf(ctx):
    return None if _gltf_materials(ctx) else "no gltf material"


def _has_gltf_partly_rough(ctx):
    """The mix-up changes s only where MIN_ALPHA < roughness < 1 (r = r^2 at 1; both clamped
    to MIN_ALPHA below it)."""
    if any(MIN_ALPHA < m.roughness < 1 for m in _gltf_materials(ctx)):
        return None
    return f"no gltf material with roughness in ({MIN_ALPHA:g}, 1), where r and r^2 differ"


def _has_local_light(ctx):
    return None if ctx.scene.light_types() & {"point", "spot", "area"} else "no point, spot or area light"


def _has_spot(ctx):
    return None if "spot" in ctx.scene.light_types() else "no spot light"


def _has_ambient(ctx):
    return None if any(c > 0 for c in ctx.scene.ambient.color) else "no ambient light"


def _above_one(ctx):
    return None if ctx.base_image.max() > 1.0 else "no pixel above 1 in the physical render"


def _has_phong_shaded(ctx):
    return None if "phong" in _shadings(ctx) else "no object is Phong-shaded"


def _phong_and_varying_l_or_v(ctx):
    why = _has_phong_shaded(ctx)
    if why is None and not (ctx.scene.light_types() & {"point", "spot", "area"}) \
            and not any(m.has_specular for m in ctx.scene.materials.values()):
        why = "directional lights only and no specular: L is constant and V unused"
    return why


def _normals(scene):
    """Per object: (object-space unit normals (vertex and face), the 3x3 part A of M)."""
    out = []
    for obj in scene.objects:
        mesh = geometry.object_mesh(obj)
        p = mesh.positions.astype(np.float64)[mesh.faces.astype(np.int64)]
        faces = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        n = np.concatenate([mesh.normals.astype(np.float64), faces])
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        out.append((n, geometry.model_matrix(obj)[:3, :3]))
    return out


def _unit_rows(v):
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def _model_matrix_turns_normals(ctx):
    """M n and (M^T)^-1 n point different ways somewhere (non-uniform scale or shear acting on
    the normals: a floor scaled in x and z only keeps its normal)."""
    for n, a in _normals(ctx.scene):
        if np.abs(_unit_rows(n @ a.T) - _unit_rows(n @ np.linalg.inv(a))).max() > 1e-6:
            return None
    return "M n and (M^T)^-1 n point the same way for every normal (no non-uniform scale acts on them)"


def _world_differs_from_object(ctx):
    """Object-space and world-space normals differ somewhere (a rotation or a non-uniform
    scale); a rotation counts, though the normal matrix itself is then harmless."""
    for n, a in _normals(ctx.scene):
        if np.abs(_unit_rows(n @ np.linalg.inv(a)) - n).max() > 1e-6:
            return None
    return "every world normal equals its object-space normal (no rotation or non-uniform scale)"


def _normal_lengths_change(ctx):
    for n, a in _normals(ctx.scene):
        if np.abs(np.linalg.norm(n @ np.linalg.inv(a), axis=1) - 1.0).max() > 1e-6:
            return None
    return "(M^T)^-1 keeps every normal's length (no scale acts on the normals)"


# -- the switches ---------------------------------------------------------------------------

#: The approximations (docs/physics.md), each measured alone on top of ``physical``.
APPROXIMATIONS = (
    Switch("gouraud shading", "approximation", {"shading": "gouraud"},
           "light the vertices, interpolate colours", "per-pixel lighting: highlights inside triangles",
           ("I(p) = b0 I(v0) + b1 I(v1) + b2 I(v2)   (lit at the vertices)",
            "I(p) = I(N(p), L(p), V(p))   (lit at every pixel)"), _always),
    Switch("flat shading", "approximation", {"shading": "flat"},
           "one colour per face, lit at its centroid", "smooth normals: the surface looks faceted",
           ("N(p) = normalize((v1 - v0) x (v2 - v0)), lit at the centroid",
            "N(p) = normalize(b0 N0 + b1 N1 + b2 N2)"), _always),
    Switch("classic specular", "approximation", {"specular": "classic"},
           "Ks (R.V)^s without normalization and cosine",
           "the (s+2)/2 normalization and the N.L factor: energy wrong, grows with s",
           ("Ks max(R.V, 0)^s   (Blinn: Ks max(N.H, 0)^s)",
            "Ks (s+2)/2 max(R.V, 0)^s (N.L)   (Blinn: Ks (s+8)/8 max(N.H, 0)^s (N.L))"),
           _has_specular),
    Switch("no attenuation", "approximation", {"attenuation": "none"},
           "point and spot lights do not fall off; C scaled by 1/d_ref^2 to match at d_ref",
           "the 1/d^2 of a point source",
           ("E = C / d_ref^2", "E = C / d^2"), _has_local_light, scale_lights=True),
    Switch("hard spot cone", "approximation", {"spot": "hard"},
           "full intensity inside the cutoff, none outside", "the smooth falloff between beam and cutoff",
           ("spot = 1 if angle < cutoff else 0",
            "spot = 1 inside the beam, linear in angle to 0 at the cutoff"), _has_spot),
    Switch("clamp to [0, 1]", "approximation", {"clamp": True},
           "output clipped to displayable range", "HDR values above 1",
           ("I' = min(I, 1)", "I' = I   (HDR, displayed by the same sRGB pipeline)"), _above_one),
    Switch("ambient Ka*Ia", "approximation", {"ambient": "constant"},
           "constant ambient Ka*Ia",
           "Ia*(Kd + Ks*A(s, N.V)): what an unoccluded surface reflects of a uniform sky",
           ("Ka Ia", "Ia (Kd + Ks A(s, N.V))   (A: the lobe's directional albedo)"), _has_ambient),
    Switch("no one-sided test", "approximation", {"one_sided": False},
           "points seen from behind their shading normal are lit too (the lecture's shaders)",
           "the one-sided BSDF: nothing reflected where N.V <= 0",
           ("I = Ka Ia + sum_j ...   for every N.V", "I = 0 where N.V <= 0"), _always),
    # gltf materials (localmodel/microfacet.py): one term of the glTF BRDF at a time, then all
    Switch("Blinn-Phong lobe instead of GGX", "approximation",
           {"microfacet": "gltf-blinn-phong-lobe"},
           "the normalized Blinn-Phong lobe as the microfacet distribution, s = 2/alpha^2 - 2",
           "GGX's long tails: the glow around a highlight",
           ("D = (s+2)/(2 pi) (N.H)^s,   s = 2/alpha^2 - 2",
            "D = alpha^2 / (pi ((N.H)^2 (alpha^2 - 1) + 1)^2)"), _has_gltf),
    Switch("no Fresnel", "approximation", {"microfacet": "gltf-no-fresnel"},
           "reflectance f0 at every angle", "Schlick's Fresnel: brighter reflections at grazing",
           ("F = f0", "F = f0 + (1 - f0) (1 - |V.H|)^5"), _has_gltf),
    Switch("no masking", "approximation", {"microfacet": "gltf-no-masking"},
           "microfacets neither shadow nor mask each other",
           "Smith's masking-shadowing: too bright at grazing light and view",
           ("Vis = 1 / (4 N.L N.V)",
            "Vis = 0.5 / (N.L sqrt((N.V)^2 (1 - a^2) + a^2) + N.V sqrt((N.L)^2 (1 - a^2) + a^2))"),
           _has_gltf),
    Switch("Blinn-Phong mapping", "approximation", {"microfacet": "blinn-phong"},
           "the gltf material as the lecture's Kd, Ks, Blinn-Phong lobe",
           "the whole microfacet model: GGX, Fresnel, masking and the (1 - F) diffuse",
           ("Kd/pi + Ks (s+8)/(8 pi) (N.H)^s,   Kd = base (1-m)(1-f0d), Ks = f0, s = 2/alpha^2 - 2",
            "(1-m) [(1 - F(f0d)) base/pi + F(f0d) D Vis] + m F(base) D Vis"), _has_gltf),
)

#: Kept for the report, which reads the approximations under this name.
SWITCHES = APPROXIMATIONS

#: The mistakes (docs/physics.md), each measured alone on top of ``classic``.
MISTAKES = (
    Switch("model matrix for normals", "mistake", {"normal_matrix": "model"},
           "normals transformed by M like points", "the inverse transpose (M^T)^-1",
           ("N' = normalize(M N)", "N' = normalize((M^T)^-1 N)"), _model_matrix_turns_normals),
    Switch("no renormalization after the transform", "mistake", {"renormalize_vertex": False},
           "transformed normals used at the length the matrix gives them",
           "normalize(N) in the vertex stage",
           ("N' = (M^T)^-1 N   (|N'| != 1 under scale)", "N' = normalize((M^T)^-1 N)"),
           _normal_lengths_change),
    Switch("no renormalization after interpolation", "mistake", {"renormalize_fragment": False},
           "interpolated normals used at their shortened length",
           "normalize(N) in the fragment stage",
           ("N(p) = b0 N0 + b1 N1 + b2 N2   (|N| < 1 inside the triangle)",
            "N(p) = normalize(b0 N0 + b1 N1 + b2 N2)"), _has_phong_shaded),
    Switch("L and V normalized per vertex", "mistake", {"interpolate": "all"},
           "unit L, V computed at the vertices, then interpolated",
           "interpolating x_light - P and eye - P (affine in P: exact), normalized per pixel",
           ("L(p) = normalize(sum bi normalize(light - Pi))",
            "L(p) = normalize(sum bi (light - Pi)) = normalize(light - p)"),
           _phong_and_varying_l_or_v),
    Switch("vectors in different spaces", "mistake", {"spaces": "mixed"},
           "object-space normals lit with world-space L and V",
           "all vectors in the same (world) space",
           ("N.L with N in object space, L in world space", "N.L with both in world space"),
           _world_differs_from_object),
    Switch("roughness taken for alpha", "mistake", {"roughness_as_alpha": True},
           "the gltf mapping's Blinn-Phong exponent from r instead of alpha = r^2",
           "s = 2/alpha^2 - 2 with alpha = r^2 (a too wide, too dim highlight otherwise)",
           ("s = 2/r^2 - 2", "s = 2/alpha^2 - 2,   alpha = r^2"), _has_gltf_partly_rough),
)


# -- rungs and ladders ------------------------------------------------------------------------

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
    kind: str = "switch"   # "baseline" | "switch" | "extension" | "total"
    switch: Switch | None = field(default=None, repr=False, compare=False)

    def as_dict(self, baseline: "Rung | None" = None) -> dict:
        d = {"name": self.name, "what": self.what, "drops": self.drops, "kind": self.kind,
             **self.metrics.as_dict(), "warm_ms": self.warm_ms, "cold_ms": self.cold_ms}
        if self.switch is not None:
            d["switch"] = self.switch.as_dict()
        if baseline is not None:  # on the headline figures: over the covered pixels
            d["ssim_cost"] = baseline.metrics.headline.ssim - self.metrics.headline.ssim
            d["flip_cost"] = self.metrics.headline.flip - baseline.metrics.headline.flip
        return d


@dataclass(frozen=True)
class Part:
    """One separable part of what no switch removes: the error between two images."""
    name: str
    what: str
    how: str
    ssim_error: float   # 1 - SSIM between the two images
    flip: float         # mean FLIP between them

    def as_dict(self) -> dict:
        return {"name": self.name, "what": self.what, "how": self.how,
                "ssim_error": self.ssim_error, "flip": self.flip}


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
        d = {"scene": self.scene.title, "base": self.base,
             "rungs": [r.as_dict(self.baseline) for r in self.rungs],
             "left_out": [{"name": n, "reason": why} for n, why in self.left_out]}
        if self.d_ref:
            d["d_ref"] = self.d_ref
        if self.mistakes is not None:
            d["mistakes"] = self.mistakes.as_dict()
        if self.base == "physical":
            d["leftover"] = [p.as_dict() for p in self.leftover]
        return d


def _rung(scene, renders, config, ref, name, repeats, what="", drops="", hdr_flip=True,
          kind="switch", switch=None) -> Rung:
    """One rung; ``renders`` (:class:`LocalRenders`) renders each distinct (scene, config) once."""
    image, timing, m = renders.measure(scene, config, ref, hdr_flip)
    return Rung(name, config, m, timing.warm_ms, timing.cold_ms, image, what, drops, kind, switch)


def reference_distance(scene, light) -> float:
    """d_ref of a point-like light: a spot's distance to its target, else to the scene's
    centre, which is the camera's target (the point the view is aimed at)."""
    aim = light.target if light.type == "spot" else scene.camera.target
    return float(math.dist(light.position, aim))


def matched_lights(scene):
    """The scene with each point, spot and area light's colour scaled by 1/d_ref^2: an
    unattenuated light then delivers at d_ref what the attenuated one does."""
    lights = []
    for light in scene.lights:
        if light.type != "directional":
            d = max(reference_distance(scene, light), 1e-12)
            light = light.model_copy(update={"color": tuple(c / (d * d) for c in light.color)})
        lights.append(light)
    return scene.model_copy(update={"lights": lights})


def phong_everywhere(scene):
    """The scene with every object's own ``shading`` removed (the config's applies)."""
    return scene.model_copy(update={"objects": [o.model_copy(update={"shading": None})
                                                for o in scene.objects]})


def _climb(scene, renders, base_config, base_rung, switches, ref, repeats, hdr_flip, progress,
           scene_for=None):
    rungs, left_out = [], []
    ctx = Context(scene, base_config, base_rung.image)
    for switch in switches:
        why = switch.relevant(ctx)
        if why is not None:
            left_out.append((switch.name, why))
            continue
        s = matched_lights(scene) if switch.scale_lights else scene
        rungs.append(_rung(s, renders, replace(base_config, **switch.changes), ref, switch.name,
                           repeats, switch.what, switch.drops, hdr_flip, "switch", switch))
        if progress:
            progress()
    return rungs, left_out


def ladder(scene, ref: np.ndarray, repeats: int = 3, progress=None,
           hdr_flip: bool = True, mistakes: bool = True, leftover: bool = True,
           renders: LocalRenders | None = None, remember=None,
           noise: dict | None = None) -> Ladder:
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
    first = _rung(phong, renders, physical, ref, "physical", repeats,
                  "the physical preset, Phong shading on every object",
                  "nothing the reference has but shadows, light size, ambient occlusion and "
                  "indirect light", hdr_flip, "baseline")
    rungs, left_out = _climb(phong, renders, physical, first, APPROXIMATIONS, ref, repeats,
                             hdr_flip, progress)
    rungs = [first] + rungs
    if scene.effects.shadows:
        rungs.append(_rung(phong, renders, replace(physical, shadows=True), ref, "+ shadow rays",
                           repeats, "physical, plus local shadow rays (an extension)",
                           "light size, ambient occlusion and indirect light only", hdr_flip,
                           "extension"))
    rungs.append(_rung(scene, renders, PRESETS["classic"], ref, "classic", repeats,
                       "the classic preset: every approximation at once", "everything above",
                       hdr_flip, "total"))
    # the mistakes change what a viewer sees, not light above white: display figures only
    mistake_ladder = mistakes_ladder(scene, ref, repeats, progress, False, renders) \
        if mistakes else None
    d_ref = [{"light": i, "type": light.type, "d_ref": reference_distance(scene, light),
              "to": "target" if light.type == "spot" else "camera target"}
             for i, light in enumerate(scene.lights) if light.type != "directional"]
    parts = leftover_parts(scene, ref, physical, remember, noise) if leftover else []
    return Ladder(scene, rungs, left_out, "physical", mistake_ladder, parts, d_ref)


def mistakes_ladder(scene, ref: np.ndarray, repeats: int = 3, progress=None,
                    hdr_flip: bool = True, renders: LocalRenders | None = None) -> Ladder:
    """The mistakes, each alone on top of ``classic``, then ``naive`` (all of them).

    The base is ``classic`` with the scene's own pipeline: the ``[local] shading`` the
    file sets (objects keep theirs), since the mistakes of the fragment stage exist only
    where something is Phong-shaded. The scene's other ``[local]`` keys are not used.
    """
    renders = renders if renders is not None else LocalRenders(repeats)
    own = {"shading": scene.local.shading} if scene.local.shading else {}
    classic = replace(PRESETS["classic"], **own)
    base = _rung(scene, renders, classic, ref, "classic", repeats,
                 "the classic preset" + (f" with the scene's {own['shading']} shading" if own else ""),
                 "the lecture as taught, done right", hdr_flip, "baseline")
    rungs, left = _climb(scene, renders, classic, base, MISTAKES, ref, repeats, hdr_flip, progress)
    rungs = [base] + rungs
    rungs.append(_rung(scene, renders, replace(PRESETS["naive"], **own), ref, "naive", repeats,
                       "the naive preset: classic with every mistake", "everything above",
                       hdr_flip, "total"))
    return Ladder(scene, rungs, left, base="classic")


# -- what no switch removes ---------------------------------------------------------------------

def _error_against(other):
    """The part's own error (1 - SSIM against ``other``) as the convergence target's scale: a
    part's reference converges to a tenth of the difference it measures, as the scene's does."""
    return lambda estimate: 1.0 - metrics.ssim(estimate, other)[0]


def _part_budget(variant, noise: dict | None):
    """The spend of a part's reference: its integrator's budget, aiming no lower than the scene's
    own reference's noise figure (a part measured against that reference, or listed beside its
    noise floor, gains nothing from being more precise than it)."""
    budget = reference.converge.BUDGETS[plan(variant).integrator]
    if noise and noise.get("ssim_error") is not None:
        budget = replace(budget, target=max(budget.target, float(noise["ssim_error"])))
    return budget


def _part(name, what, how, image, ref, mask) -> Part:
    """The part as the error between ``image`` and ``ref`` over the covered pixels ``mask``."""
    f = metrics.compare(image, ref, hdr_flip=False, mask=mask).headline
    return Part(name, what, how, 1.0 - f.ssim, f.flip)


def leftover_parts(scene, ref, physical, remember=None, noise: dict | None = None) -> list[Part]:
    """The parts of what no switch removes that the scene has, each measured on its own
    over the covered pixels; empty where it has at most one (the leftover is then that
    part, undivided).

    The noise floor is the reference's own two halves where ``noise`` (its
    ``reference.converge.Noise`` as a dict) has their figures: nothing is rendered.
    Each part's reference converges to a tenth of the difference it measures, but no
    further than the scene's reference's own noise figure (:func:`_part_budget`).
    Otherwise it renders a whole second reference (the plan's spp, seed 1): its
    figures are deterministic, so ``remember(name, compute)`` (the report's cache,
    keyed by the reference) may return them instead of rendering again."""
    has_area = any(light.type == "area" for light in scene.lights)
    has_ambient = any(c > 0 for c in scene.ambient.color)
    occluders = has_ambient and (len(scene.objects) > 1 or any(
        o.shape not in ("sphere", "cube", "plane") for o in scene.objects))
    p = plan(scene)
    monte_carlo = not p.delta_only or p.integrator == "path"
    present = [has_area, occluders, scene.effects.indirect, monte_carlo]
    if sum(present) <= 1:
        return []
    parts = []
    mask = stage_module.covered_mask(scene)
    direct = direct_ref = None
    if scene.effects.indirect:
        direct = scene.model_copy(update={"effects": scene.effects.model_copy(
            update={"indirect": False})})
        direct_ref = reference.render_cached(direct, local_error=_error_against(ref),
                                             budget=_part_budget(direct, noise))[0]
    if has_area:
        # with indirect light the size is measured on the direct light (the indirect part is
        # measured apart): a chain path(area) -> direct(area) -> direct(points), one effect a step
        sized, sized_ref = (direct, direct_ref) if direct is not None else (scene, ref)
        points = sized.model_copy(update={"lights": [
            light if light.type != "area" else _point_of(light) for light in sized.lights]})
        img = reference.render_cached(points, local_error=_error_against(sized_ref),
                                      budget=_part_budget(points, noise))[0]
        against = ("the direct-light reference (the indirect part is measured apart)"
                   if direct is not None else "the reference")
        parts.append(_part("light size", "penumbrae and highlights broadened by area lights",
                           "reference with each area light replaced by a point of the same "
                           f"intensity, against {against}", img, sized_ref, mask))
    if occluders:
        ambient_only = scene.model_copy(update={"lights": []})
        local = localmodel.Renderer(phong_everywhere(ambient_only), config=physical).render()
        img = reference.render_cached(ambient_only, local_error=_error_against(local),
                                      budget=_part_budget(ambient_only, noise))[0]
        parts.append(_part("ambient occlusion", "the environment hidden by the scene itself",
                           "local model's unoccluded ambient against the reference's "
                           "ambient-only render", local, img, mask))
    if direct is not None:
        parts.append(_part("indirect light", "light bounced between surfaces",
                           "reference with direct light only against the path-traced reference",
                           direct_ref, ref, mask))
    if monte_carlo and noise and noise.get("flip") is not None:
        parts.append(Part("noise floor", "the reference's own Monte Carlo noise",
                          f"the reference's two independent halves ({int(noise['spp']) // 2} spp "
                          "each) against each other", float(noise["ssim_error"]),
                          float(noise["flip"])))
    elif monte_carlo:
        def noise_floor() -> dict:
            img = reference.Renderer(scene).render(seed=1)
            return _part("noise floor", "the reference's own Monte Carlo noise",
                         "two references with independent seeds", img, ref, mask).as_dict()
        try:
            parts.append(Part(**(remember("noise floor", noise_floor) if remember else noise_floor())))
        except TypeError:  # a damaged cache entry: measure again
            parts.append(Part(**noise_floor()))
    return parts


def _point_of(light):
    return PointLight(type="point", position=light.position, color=light.color)


def table_lines(lad: Ladder) -> list[str]:
    lines = []
    for title, part in (("approximations, on top of physical", lad),
                        ("mistakes the lecture warns about, on top of classic", lad.mistakes)):
        if part is None:
            continue
        base = part.baseline
        lines.append(f"-- {title}")
        lines.append(f"{'rung':40s} {'SSIM':>7s} {'FLIP':>7s} {'relMSE':>9s} {'energy':>7s} "
                     f"{'dSSIM':>7s} {'dFLIP':>7s} {'warm ms':>8s}")
        for r in part.rungs:
            m = r.metrics
            lines.append(f"{r.name:40s} {m.ssim:7.4f} {m.flip:7.4f} {m.relmse:9.3g} "
                         f"{m.energy_ratio:7.3f} {base.metrics.ssim - m.ssim:+7.4f} "
                         f"{m.flip - base.metrics.flip:+7.4f} {r.warm_ms:8.2f}")
        for name, why in part.left_out:
            lines.append(f"(left out: {name}: {why})")
    for d in lad.d_ref:
        lines.append(f"(no attenuation: light {d['light']} ({d['type']}) matched at d_ref = "
                     f"{d['d_ref']:.3g}, its distance to the {d['to']})")
    if lad.leftover:
        lines.append("-- what no switch removes, part by part (1 - SSIM, FLIP of the pair)")
        for p in lad.leftover:
            lines.append(f"{p.name:40s} {p.ssim_error:7.4f} {p.flip:7.4f}   {p.how}")
    return lines
