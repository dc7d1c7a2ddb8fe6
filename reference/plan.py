"""Which integrator and how many samples the reference needs: it follows the scene's effects.

| the scene calls for                          | integrator                                         |
| -------------------------------------------- | -------------------------------------------------- |
| ``effects.indirect``                         | ``path`` with ``effects.max_depth``                |
| area lights or ambient (a non-delta emitter) | ``direct`` with MIS (1 emitter + 1 BSDF sample)    |
| delta lights only                            | ``lc_direct``: each emitter sampled once, summed   |
| ``effects.shadows = false`` (no indirect)    | ``lc_direct`` with ``shadows = false``             |

Never ``emitter_samples > 1`` with delta lights: Mitsuba 3.9 multiplies their
contribution by that number (mitsuba3 issue #1861). Mitsuba's ``direct``
picks one emitter at random per sample, so with several delta lights it is
noisy; ``lc_direct`` (emitter_sum.py) sums them instead and is exact up to
antialiasing; with one light it equals ``direct`` with ``emitter_samples=1,
bsdf_samples=0`` (tested). Without shadows it samples area and ambient
emitters by emitter sampling alone (unbiased, no MIS).

Samples per pixel: ``[reference].spp`` (or ``--spp``) when given. Otherwise
delta lights only need antialiasing, so the camera's spp with the shared
``independent`` sampler: the reference's pixel sample positions are then the
local model's. With non-delta emitters (or path tracing) the estimate is Monte
Carlo, with the ``multijitter`` sampler (on area_pawn.toml at 256 spp the
``independent`` sampler left 1 - SSIM = 0.16 between two seeds, multijitter
0.0013), and it is *converged by measurement* (``converge.py``): passes with
independent seeds until two halves agree to the budget's target, or a cap. Such
a plan has ``converge = True``; its ``spp`` (``NOMINAL_SPP``) is only what a
single :meth:`Renderer.render` takes (timing, sweeps), not what the cached
reference spends. A given spp on a Monte Carlo scene is rendered as given (two
halves, its noise measured, no loop). ``benchmarks/convergence.py`` prints the
figures per library scene.
"""

from __future__ import annotations

from dataclasses import dataclass

#: the spp of one uncached render of a Monte Carlo plan (the cached reference converges instead)
NOMINAL_SPP = {"direct": 256, "path": 1024, "lc_direct": 256}
CONVERGED_SPP = NOMINAL_SPP  # the name before convergence by measurement


@dataclass(frozen=True)
class Plan:
    integrator: str  # "direct" | "path" | "lc_direct"
    spp: int
    reason: str
    delta_only: bool
    converge: bool = False  # Monte Carlo without a given spp: passes until the halves agree

    @property
    def sampler(self) -> str:
        """``independent`` (the local model's own samples) where the estimate is exact up to
        antialiasing; ``multijitter`` where it is Monte Carlo, as it converges far faster."""
        return "independent" if self.delta_only and self.integrator != "path" else "multijitter"

    def integrator_dict(self, scene) -> dict:
        if self.integrator == "path":
            return {"type": "path", "max_depth": scene.effects.max_depth, "hide_emitters": True}
        if self.integrator == "lc_direct":
            return {"type": "lc_direct", "shadows": scene.effects.shadows}
        return {"type": "direct", "emitter_samples": 1, "bsdf_samples": 1, "hide_emitters": True}

    @property
    def monte_carlo(self) -> bool:
        """The estimate has noise beyond antialiasing (non-delta emitters or path tracing)."""
        return not self.delta_only or self.integrator == "path"

    def as_dict(self) -> dict:
        return {
            "integrator": self.integrator,
            "spp": self.spp,
            "reason": self.reason,
            "converge": self.converge,
        }


def plan(scene, spp: int | None = None) -> Plan:
    """The reference integrator for ``scene`` and why; ``spp`` overrides the sample count."""
    area = any(light.type == "area" for light in scene.lights)
    ambient = scene.has_ambient
    delta_only = not (area or ambient)
    if scene.effects.indirect:
        kind = "path"
        reason = f"effects.indirect = true: path tracing to depth {scene.effects.max_depth}"
    elif not scene.effects.shadows:
        kind = "lc_direct"
        reason = "effects.shadows = false: direct light from every emitter, no shadow rays"
    elif delta_only:
        kind = "lc_direct"
        reason = (
            "delta lights only: every emitter sampled once and summed, with shadow rays; "
            "spp buys only antialiasing"
        )
    else:
        kind = "direct"
        what = " and ".join(w for w, on in (("area lights", area), ("ambient", ambient)) if on)
        reason = f"{what}: direct with MIS (1 emitter + 1 BSDF sample per pass)"
    monte_carlo = not delta_only or kind == "path"
    if spp is None:
        spp = scene.reference.spp
    converge = False
    if spp is not None:
        source = f"{spp} spp (given)"
    elif not monte_carlo:
        spp, source = scene.camera.spp, f"{scene.camera.spp} spp (camera spp, antialiasing only)"
    else:
        spp, converge = NOMINAL_SPP[kind], True
        source = (
            "converged by measurement: passes until two independent halves agree "
            "(1 - SSIM over covered pixels), within a cap"
        )
    return Plan(kind, int(spp), f"{reason}; {source}", delta_only, converge)
