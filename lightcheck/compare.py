"""Local model against reference for one scene: metrics, times, thresholds (``lightcheck compare``)."""

from __future__ import annotations

from lightcheck import localmodel, reference

from . import metrics, session
from .result import Comparison, RenderInfo, thresholds
from .timing import cold_and_warm


def compare(scene, config=None, reference_spp: int | None = None, use_cache: bool = True,
            repeats: int = 3, *, name: str | None = None, scene_path=None,
            hdr_flip: bool = True, progress=None) -> Comparison:
    """Render both, measure everything; the reference comes from the cache when present.

    The local model is timed cold and warm (``repeats`` warm runs, median);
    the checks are the scene's ``[expect]`` thresholds (none if it sets none).
    ``progress(stage)`` is called as each of the three stages starts
    (``"local model"``, ``"reference"``, ``"metrics"``).
    """
    step = progress or (lambda stage: None)
    session.ensure()
    step("local model")
    renderer = localmodel.Renderer(scene, config=config)
    local, timing = cold_and_warm(renderer.render, repeats)
    step("reference")
    ref, meta = reference.render_cached(scene, reference_spp, use_cache=use_cache)
    step("metrics")
    m = metrics.compare(local, ref, hdr_flip=hdr_flip)
    return Comparison(
        name=name or scene.title, scene=scene, scene_path=scene_path, local=local, reference=ref,
        metrics=m, thresholds=thresholds(m, scene.expect),
        local_info=RenderInfo("local", renderer.spp, timing),
        reference_info=RenderInfo("reference", meta.get("spp"), details=meta))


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
    lines += [f"expect     {chk.describe()}" for chk in c.thresholds] or ["expect     (no thresholds)"]
    return lines
