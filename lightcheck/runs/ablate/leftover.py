"""What no switch removes, split into its parts: light size, ambient occlusion, indirect light
and the reference's own noise floor."""

from __future__ import annotations

from dataclasses import dataclass, replace

from lightcheck import localmodel, reference
from lightcheck.reference.plan import plan
from lightcheck.scenes import stage as stage_module
from lightcheck.scenes.schema import PointLight

from ...figures import metrics
from .variants import phong_everywhere


@dataclass(frozen=True)
class Part:
    """One separable part of what no switch removes: the error between two images."""

    name: str
    what: str
    how: str
    ssim_error: float  # 1 - SSIM between the two images
    flip: float  # mean FLIP between them

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "what": self.what,
            "how": self.how,
            "ssim_error": self.ssim_error,
            "flip": self.flip,
        }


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


def leftover_parts(scene, ref, physical, remember=None, noise: dict | None = None, mask=None) -> list[Part]:
    """The parts of what no switch removes that the scene has, each measured on its own
    over the covered pixels; empty where it has at most one (the leftover is then that
    part, undivided).

    The noise floor is the reference's own two halves where ``noise`` (its
    ``reference.converge.Noise`` as a dict) has their figures: nothing is rendered.
    Each part's reference converges to a tenth of the difference it measures, but no
    further than the scene's reference's own noise figure (:func:`_part_budget`).
    Otherwise it renders a whole second reference (the plan's spp, seed 1): its
    figures are deterministic, so ``remember(name, compute)`` (the report's cache,
    keyed by the reference) may return them instead of rendering again. ``mask``: the scene's
    covered pixels where the caller has them (every part's scene has the scene's objects and
    camera, so its mask is the same); None: found here."""
    has_area = any(light.type == "area" for light in scene.lights)
    has_ambient = scene.has_ambient
    occluders = has_ambient and (
        len(scene.objects) > 1 or any(o.shape not in ("sphere", "cube", "plane") for o in scene.objects)
    )
    p = plan(scene)
    monte_carlo = not p.delta_only or p.integrator == "path"
    present = [has_area, occluders, scene.effects.indirect, monte_carlo]
    if sum(present) <= 1:
        return []
    parts = []
    mask = stage_module.covered_mask(scene) if mask is None else mask
    direct = direct_ref = None
    if scene.effects.indirect:
        direct = scene.model_copy(update={"effects": scene.effects.model_copy(update={"indirect": False})})
        direct_ref = reference.render_cached(
            direct, local_error=_error_against(ref), budget=_part_budget(direct, noise), mask=mask
        )[0]
    if has_area:
        # with indirect light the size is measured on the direct light (the indirect part is
        # measured apart): a chain path(area) -> direct(area) -> direct(points), one effect a step
        sized, sized_ref = (direct, direct_ref) if direct is not None else (scene, ref)
        points = sized.model_copy(
            update={"lights": [light if light.type != "area" else _point_of(light) for light in sized.lights]}
        )
        img = reference.render_cached(
            points, local_error=_error_against(sized_ref), budget=_part_budget(points, noise), mask=mask
        )[0]
        against = (
            "the direct-light reference (the indirect part is measured apart)"
            if direct is not None
            else "the reference"
        )
        parts.append(
            _part(
                "light size",
                "penumbrae and highlights broadened by area lights",
                "reference with each area light replaced by a point of the same "
                f"intensity, against {against}",
                img,
                sized_ref,
                mask,
            )
        )
    if occluders:
        ambient_only = scene.model_copy(update={"lights": []})
        local = localmodel.Renderer(phong_everywhere(ambient_only), config=physical).render()
        img = reference.render_cached(
            ambient_only,
            local_error=_error_against(local),
            budget=_part_budget(ambient_only, noise),
            mask=mask,
        )[0]
        parts.append(
            _part(
                "ambient occlusion",
                "the environment hidden by the scene itself",
                "local model's unoccluded ambient against the reference's ambient-only render",
                local,
                img,
                mask,
            )
        )
    if direct is not None:
        parts.append(
            _part(
                "indirect light",
                "light bounced between surfaces",
                "reference with direct light only against the path-traced reference",
                direct_ref,
                ref,
                mask,
            )
        )
    if monte_carlo and noise and noise.get("flip") is not None:
        parts.append(
            Part(
                "noise floor",
                "the reference's own Monte Carlo noise",
                f"the reference's two independent halves ({int(noise['spp']) // 2} spp "
                "each) against each other",
                float(noise["ssim_error"]),
                float(noise["flip"]),
            )
        )
    elif monte_carlo:

        def noise_floor() -> dict:
            img = reference.Renderer(scene).render(seed=1)
            return _part(
                "noise floor",
                "the reference's own Monte Carlo noise",
                "two references with independent seeds",
                img,
                ref,
                mask,
            ).as_dict()

        try:
            parts.append(Part(**(remember("noise floor", noise_floor) if remember else noise_floor())))
        except TypeError:  # a damaged cache entry: measure again
            parts.append(Part(**noise_floor()))
    return parts


def _point_of(light):
    return PointLight(type="point", position=light.position, color=light.color)
