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
Carlo: we take ``CONVERGED_SPP`` with the ``multijitter`` sampler. How we
decided: two renders with different seeds must agree to 1 - SSIM < 0.002.
Measured on area_pawn.toml (320x240, direct + MIS): independent sampler at 256
spp gives 0.16 (!), multijitter at 256 spp 0.0013, and multijitter 256 against
a 1024 spp render 0.0008 (``benchmarks/convergence.py`` reprints these).
"""

from __future__ import annotations

from dataclasses import dataclass

CONVERGED_SPP = {"direct": 256, "path": 1024, "lc_direct": 256}


@dataclass(frozen=True)
class Plan:
    integrator: str       # "direct" | "path" | "lc_direct"
    spp: int
    reason: str
    delta_only: bool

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

    def as_dict(self) -> dict:
        return {"integrator": self.integrator, "spp": self.spp, "reason": self.reason}


def plan(scene, spp: int | None = None) -> Plan:
    """The reference integrator for ``scene`` and why; ``spp`` overrides the sample count."""
    area = any(light.type == "area" for light in scene.lights)
    ambient = any(c > 0 for c in scene.ambient.color)
    delta_only = not (area or ambient)
    if scene.effects.indirect:
        kind = "path"
        reason = f"effects.indirect = true: path tracing to depth {scene.effects.max_depth}"
    elif not scene.effects.shadows:
        kind = "lc_direct"
        reason = "effects.shadows = false: direct light from every emitter, no shadow rays"
    elif delta_only:
        kind = "lc_direct"
        reason = ("delta lights only: every emitter sampled once and summed, with shadow rays; "
                  "spp buys only antialiasing")
    else:
        kind = "direct"
        what = " and ".join(w for w, on in (("area lights", area), ("ambient", ambient)) if on)
        reason = f"{what}: direct with MIS (1 emitter + 1 BSDF sample per pass)"
    if spp is None:
        spp = scene.reference.spp
    if spp is None:
        spp = scene.camera.spp if (delta_only and kind != "path") else CONVERGED_SPP[kind]
        source = "camera spp (antialiasing only)" if (delta_only and kind != "path") \
            else f"converged default for {kind}"
    else:
        source = "given"
    return Plan(kind, int(spp), f"{reason}; {spp} spp ({source})", delta_only)
