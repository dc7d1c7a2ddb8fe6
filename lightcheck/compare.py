"""Local model against reference for one scene: metrics, times, thresholds, artefacts."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import colormaps, metrics
from .images import write_exr, write_png
from .timing import Timing, cold_and_warm


@dataclass(frozen=True)
class Check:
    """One ``[expect]`` threshold: ``value`` measured, ``threshold`` and which way it must lie."""
    metric: str
    value: float
    threshold: float
    at_least: bool

    @property
    def passed(self) -> bool:
        return self.value >= self.threshold if self.at_least else self.value <= self.threshold

    def describe(self) -> str:
        op = ">=" if self.at_least else "<="
        verdict = "pass" if self.passed else "FAIL"
        return f"{self.metric} {self.value:.4f} (expect {op} {self.threshold:g}): {verdict}"

    def as_dict(self) -> dict:
        return {"metric": self.metric, "value": self.value, "threshold": self.threshold,
                "op": ">=" if self.at_least else "<=", "passed": self.passed}


def checks(expect, m: metrics.Metrics) -> list[Check]:
    """The scene's ``[expect]`` thresholds applied to ``m`` (SSIM at least, mean FLIP at most)."""
    out = []
    if expect.ssim is not None:
        out.append(Check("ssim", m.ssim, expect.ssim, True))
    if expect.flip is not None:
        out.append(Check("flip", m.flip, expect.flip, False))
    return out


@dataclass(frozen=True)
class Comparison:
    scene: object
    local: np.ndarray
    reference: np.ndarray
    metrics: metrics.Metrics
    local_timing: Timing
    reference_meta: dict
    checks: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def as_dict(self) -> dict:
        return {
            "scene": self.scene.title,
            "resolution": list(self.scene.camera.resolution),
            "metrics": self.metrics.as_dict(),
            "local": {"spp": self.scene.camera.spp, **self.local_timing.as_dict()},
            "reference": {k: v for k, v in self.reference_meta.items() if k != "sha256"},
            "checks": [c.as_dict() for c in self.checks],
            "passed": self.passed,
        }

    def write(self, out: Path) -> list[Path]:
        """local.exr, reference.exr, diff.png, ssim.png, flip.png under ``out``."""
        out = Path(out)
        write_exr(out / "local.exr", self.local)
        write_exr(out / "reference.exr", self.reference)
        write_png(out / "diff.png", colormaps.error_map(self.metrics.abs_diff).image)
        write_png(out / "ssim.png", colormaps.ssim_map_image(self.metrics.ssim_map).image)
        write_png(out / "flip.png", colormaps.flip_map_image(self.metrics.flip_map).image)
        return [out / n for n in ("local.exr", "reference.exr", "diff.png", "ssim.png", "flip.png")]


def compare(scene, config=None, reference_spp: int | None = None, use_cache: bool = True,
            repeats: int = 3) -> Comparison:
    """Render both, measure everything; the reference comes from the cache when present."""
    from lightcheck import localmodel
    from lightcheck import reference

    renderer = localmodel.Renderer(scene, config=config)
    local, timing = cold_and_warm(renderer.render, repeats)
    ref, meta = reference.render_cached(scene, reference_spp, use_cache=use_cache)
    m = metrics.compare(local, ref)
    return Comparison(scene, local, ref, m, timing, meta, checks(scene.expect, m))


def summary_lines(c: Comparison) -> list[str]:
    m = c.metrics
    ref = c.reference_meta
    lines = [
        f"scene      {c.scene.title}",
        f"metrics    SSIM {m.ssim:.4f}  FLIP {m.flip:.4f}  HDR-FLIP {m.hdr_flip:.4f}  "
        f"PSNR {m.psnr:.2f} dB  relMSE {m.relmse:.3g}  energy {m.energy_ratio:.3f}",
        f"local      cold {c.local_timing.cold_ms:.1f} ms  warm {c.local_timing.warm_ms:.2f} ms "
        f"(median of {len(c.local_timing.warm_runs)})",
        f"reference  {ref['integrator']} at {ref['spp']} spp: {ref.get('render_ms', 0):.0f} ms"
        f"{' (cached)' if ref.get('cached') else ''}",
        f"           why: {ref['reason']}",
    ]
    lines += [f"expect     {chk.describe()}" for chk in c.checks] or ["expect     (no thresholds)"]
    return lines
