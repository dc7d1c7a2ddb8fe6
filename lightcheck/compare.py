"""Local model against reference for one scene: metrics, times, thresholds (``lightcheck compare``)."""

from __future__ import annotations

from lightcheck import localmodel, reference
from lightcheck.scenes import stage as stage_module

from . import metrics, session
from .result import Comparison, RenderInfo, thresholds
from .timing import cold_and_warm


def compare(scene, config=None, reference_spp: int | None = None, use_cache: bool = True,
            repeats: int = 3, *, name: str | None = None, scene_path=None,
            hdr_flip: bool = True) -> Comparison:
    """Render both, measure everything; the reference comes from the cache when present.

    The local model is timed cold and warm (``repeats`` warm runs, median);
    the checks are the scene's ``[expect]`` thresholds (none if it sets none),
    on the figures over the covered pixels (:func:`lightcheck.scenes.stage.covered_mask`).
    """
    session.ensure()
    renderer = localmodel.Renderer(scene, config=config)
    local, timing = cold_and_warm(renderer.render, repeats)
    ref, meta = reference.render_cached(scene, reference_spp, use_cache=use_cache)
    mask = stage_module.covered_mask(scene, renderer.stage)
    m = metrics.compare(local, ref, hdr_flip=hdr_flip, mask=mask)
    return Comparison(
        name=name or scene.title, scene=scene, scene_path=scene_path, local=local, reference=ref,
        metrics=m, thresholds=thresholds(m, scene.expect),
        local_info=RenderInfo("local", renderer.spp, timing),
        reference_info=RenderInfo("reference", meta.get("spp"), details=meta))


def figure_line(f: metrics.Figures) -> str:
    """The six figures of ``f`` on one line."""
    return (f"SSIM {f.ssim:.4f}  FLIP {f.flip:.4f}  HDR-FLIP {f.hdr_flip:.4f}  "
            f"PSNR {f.psnr:.2f} dB  relMSE {f.relmse:.3g}  energy {f.energy_ratio:.3f}")


def summary_lines(c: Comparison) -> list[str]:
    """What ``lightcheck compare`` prints: figures, times, the reference's plan, the checks."""
    m = c.metrics
    ref = c.reference_info.details
    timing = c.local_info.timing
    lines = [f"scene      {c.title}"]
    if m.covered is not None:
        lines.append(f"covered    {figure_line(m.covered)}  "
                     f"({100 * m.covered.coverage:.1f}% of the frame; the thresholds read these)")
    lines += [
        f"full frame {figure_line(m.full)}",
        f"local      cold {timing.cold_ms:.1f} ms  warm {timing.warm_ms:.2f} ms "
        f"(median of {len(timing.warm_runs)})",
        f"reference  {ref['integrator']} at {ref['spp']} spp: {ref.get('render_ms', 0):.0f} ms"
        f"{' (cached)' if ref.get('cached') else ''}",
        f"           why: {ref['reason']}",
    ]
    if m.exposures is not None:
        e = m.exposures
        lines.insert(-3, f"HDR-FLIP   {e.count} exposures, {e.start:+.2f} to {e.stop:+.2f} stops "
                         f"(range from the {e.source})")
    lines += [f"expect     {chk.describe()}" for chk in c.thresholds] or ["expect     (no thresholds)"]
    return lines
