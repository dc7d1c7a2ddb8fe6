"""Local model against reference for one scene: metrics, times, thresholds (``lightcheck compare``)."""

from __future__ import annotations

from lightcheck import localmodel, reference

from . import metrics, session
from .result import Comparison, RenderInfo, thresholds
from .local_renders import LocalRenders


def compare(scene, config=None, reference_spp: int | None = None, use_cache: bool = True,
            repeats: int = 3, *, name: str | None = None, scene_path=None,
            hdr_flip: bool = True, renders: LocalRenders | None = None) -> Comparison:
    """Render both, measure everything; the reference comes from the cache when present.

    The local model is timed cold and warm (``repeats`` warm runs, median);
    the checks are the scene's ``[expect]`` thresholds (none if it sets none).
    A Monte Carlo reference converges until its noise is at most a tenth of the
    local model's error (:func:`local_error`). ``renders``: a
    :class:`LocalRenders` shared with the rest of a scene's measurement.
    """
    session.ensure()
    renders = renders if renders is not None else LocalRenders(repeats)
    config = config or localmodel.resolve(scene.local)
    local, timing = renders.render(scene, config)
    ref, meta = reference.render_cached(scene, reference_spp, use_cache=use_cache,
                                        local_error=local_error(local, renders.stage(scene)))
    m = metrics.compare(local, ref, hdr_flip=hdr_flip)
    return Comparison(
        name=name or scene.title, scene=scene, scene_path=scene_path, local=local, reference=ref,
        metrics=m, thresholds=thresholds(m, scene.expect),
        local_info=RenderInfo("local", scene.camera.spp, timing),
        reference_info=RenderInfo("reference", meta.get("spp"), details=meta))


def local_error(local, stage):
    """The local model's error against a reference estimate, for the reference's convergence:
    ``image -> 1 - SSIM(local, image)`` over covered pixels (``reference.converge.covered_ssim``).

    A Monte Carlo reference converges until its halves agree to a tenth of this
    (or 0.002, whichever is larger), so its noise cannot change a conclusion
    about the local model. The covered-pixel mask is found once, on first use.
    """
    mask = []

    def error(image) -> float:
        if not mask:
            mask.append(reference.converge.covered_mask(stage))
        return 1.0 - reference.converge.covered_ssim(local, image, mask[0])
    return error


def noise_line(details: dict) -> str | None:
    """The reference's noise figure in one line (None for a delta-light reference: no noise).

    ``reference noise: 1 - SSIM between halves X at N spp (target T)``, or
    ``capped: ...`` where the loop stopped at its budget before the target.
    """
    noise = details.get("noise") if details else None
    if not noise:
        return None
    figure = f"1 - SSIM between halves {noise['ssim_error']:.4f} at {noise['spp']} spp"
    if noise.get("target") is None:
        return f"reference noise: {figure} (spp given, no target)"
    if noise.get("capped"):
        cap = noise.get("reason", "").split(":")[0].removeprefix("capped").strip(" ()") or "budget"
        return f"reference noise: capped at {cap}: {figure} (target {noise['target']:.4g})"
    return f"reference noise: {figure} (target {noise['target']:.4g})"


def summary_lines(c: Comparison) -> list[str]:
    """What ``lightcheck compare`` prints: figures, times, the reference's plan, the checks."""
    m = c.metrics
    ref = c.reference_info.details
    timing = c.local_info.timing
    lines = [
        f"scene      {c.title}",
        f"metrics    SSIM {m.ssim:.4f}  FLIP {m.flip:.4f}  HDR-FLIP {m.hdr_flip:.4f}  "
        f"PSNR {m.psnr:.2f} dB  relMSE {m.relmse:.3g}  energy {m.energy_ratio:.3f}",
        f"local      cold {timing.cold_ms:.1f} ms  warm {timing.warm_ms:.2f} ms "
        f"(median of {len(timing.warm_runs)})",
        f"reference  {ref['integrator']} at {ref['spp']} spp: {ref.get('render_ms', 0):.0f} ms"
        f"{' (cached)' if ref.get('cached') else ''}",
        f"           why: {ref['reason']}",
    ]
    noise = noise_line(ref)
    if noise:
        lines.append(f"           {noise}")
    lines += [f"expect     {chk.describe()}" for chk in c.thresholds] or ["expect     (no thresholds)"]
    return lines
