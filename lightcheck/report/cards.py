"""One scene's card: the images on disk and the plain dict the ``scene_card`` macro draws.

Both the full report (:func:`lightcheck.report.build`) and the pytest
plugin's failure page (:func:`lightcheck.report.failure_summary`) go through
:func:`card`, so a scene looks the same in both. A card is drawn from a
:class:`lightcheck.result.Comparison`; every check draws its own line (``row()``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..figures import colormaps
from ..figures import metrics as metrics_module
from ..reference import ReferenceInfo
from ..store import storage
from ..store.result import Comparison
from . import viewer

#: The figures of a card, in order: (key, label, how to read it, number format).
METRIC_ROWS = (
    ("ssim", "SSIM", "1 = identical structure; higher is better", "{:.4f}"),
    ("flip", "FLIP (LDR, mean)", "0 = no visible difference; lower is better", "{:.4f}"),
    ("hdr_flip", "HDR-FLIP (mean)", "0 = no visible difference; lower is better", "{:.4f}"),
    ("psnr", "PSNR", "dB; higher is better", "{:.2f} dB"),
    ("relmse", "relMSE", "0 = identical; lower is better", "{:.3g}"),
    ("energy_ratio", "energy ratio", "mean luminance local / reference; 1 = same", "{:.3f}"),
)

#: The image files of a card, in the order they are shown.
IMAGE_FILES = ("local.png", "reference.png", "diff.png", "ssim.png", "flip.png")


def fmt(value, pattern: str = "{:.4f}") -> str:
    """A number for display; ``None``/NaN as an em dash, infinity as the sign."""
    if value is None:
        return "\u2014"
    value = float(value)
    if math.isnan(value):
        return "\u2014"
    if math.isinf(value):
        return "\u221e" if value > 0 else "-\u221e"
    text = pattern.format(value)
    if text.lstrip("+-").strip("0.") == "" and text[:1] in "+-":  # -0.0000: no sign on a zero
        text = text[1:]
    return text


def fmt_ms(ms) -> str:
    """Milliseconds for display: ``0.42 ms``, ``12.3 ms``, ``4.1 s``, ``2 min 5 s``."""
    if ms is None:
        return "\u2014"
    ms = float(ms)
    if ms < 10:
        return f"{ms:.2f} ms"
    if ms < 1000:
        return f"{ms:.1f} ms"
    if ms < 60_000:
        return f"{ms / 1000:.2f} s"
    return f"{int(ms // 60_000)} min {ms % 60_000 / 1000:.0f} s"


def write_images(out: Path, local: np.ndarray, reference: np.ndarray, m) -> dict:
    """The five display PNGs of a comparison under ``out``; returns their scales.

    local.png and reference.png: sRGB-encoded, clipped (``colormaps.srgb8``);
    diff.png, ssim.png, flip.png: the maps of ``m`` (:func:`lightcheck.storage.write_maps`).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    storage.write_png(out / "local.png", colormaps.srgb8(local))
    storage.write_png(out / "reference.png", colormaps.srgb8(reference))
    return storage.write_maps(out, m)


def _shown_reference(c: Comparison) -> tuple[np.ndarray, object]:
    """The image a card shows as the reference, and the figures against it.

    A golden-only comparison (no reference) shows its golden (or the local
    image itself when the golden cannot be read), and measures against that.
    """
    if c.reference is not None:
        return c.reference, c.metrics
    golden = c.golden
    if golden is not None and golden.shape_mismatch is None and Path(golden.path).is_file():
        return storage.read_image(golden.path), None
    return c.local, None


def card(c: Comparison, out_dir: Path, rel: str, *, card_id: str, extra: dict | None = None) -> dict:
    """Write ``c``'s images under ``out_dir / rel`` and return its card dict.

    ``extra`` entries are merged into the card (``ablation``, ``accuracy``,
    ``reference_warm``, ``note``, ...).
    """
    origins = [o.as_dict() | {"line": o.line()} for o in getattr(c.scene, "origins", ())]
    description = c.description
    if any(not o["embedded"] and description.startswith(f"imported from {o['file']} ") for o in origins):
        description = ""  # the importer's own description: the origin line says it
    head = {
        "id": card_id,
        "title": c.title,
        "description": description,
        "origins": origins,
        "status": c.status,
        "checks": [chk.row() for chk in c.checks],
    }
    if c.local is None:  # nothing rendered (e.g. the scene file was refused)
        data = {
            **head,
            "metrics": [],
            "images": None,
            "local": None,
            "reference": None,
        }
        data.update(extra or {})
        return data
    local = np.asarray(c.local, dtype=np.float32)
    reference, m = _shown_reference(c)
    reference = np.asarray(reference, dtype=np.float32)
    if m is None:
        m = metrics_module.compare(local, reference)
    by_metric = {t.metric: t for t in c.thresholds}
    values, full = m.headline.as_dict(), m.full.as_dict()
    rows = []
    for key, label, reading, pattern in METRIC_ROWS:
        chk = by_metric.get(key)
        rows.append(
            {
                "key": key,
                "label": label,
                "reading": reading,
                "value": fmt(values.get(key), pattern),  # covered pixels where known
                "full": fmt(full.get(key), pattern),  # the whole frame
                "pipeline": metrics_module.PIPELINE.get(key, ""),
                "threshold": (f"{'>=' if chk.at_least else '<='} {chk.threshold:g}" if chk else ""),
                "passed": (chk.passed if chk else None),
            }
        )
    scales = write_images(out_dir / rel, local, reference, m)
    timing = c.local_info.timing if c.local_info is not None else None
    ref = ReferenceInfo.of(c.reference_info.details) if c.reference_info is not None else None
    height, width = local.shape[:2]
    e = m.exposures
    data = {
        **head,
        "metrics": rows,
        "coverage": (fmt(100 * m.coverage, "{:.1f}%") if m.coverage is not None else None),
        "hdr_exposures": (
            f"{e.count} exposures, {e.start:+.2f} to {e.stop:+.2f} stops, range from the {e.source}"
            if e is not None
            else None
        ),
        "images": {name.removesuffix(".png"): f"{rel}/{name}" for name in IMAGE_FILES},
        "hdr": viewer.pair(out_dir / rel, rel, local, reference),  # the viewer's linear pixels
        "width": width,
        "height": height,
        "diff_vmax": fmt(scales["diff_vmax"], "{:.3g}"),
        "diff_vmax_value": scales["diff_vmax"],
        "local": (
            {"cold": fmt_ms(timing.cold_ms), "warm": fmt_ms(timing.warm_ms), "runs": len(timing.warm_runs)}
            if timing
            else None
        ),
        "reference": (
            {
                "integrator": ref.integrator,
                "spp": ref.spp if ref.spp is not None else "?",
                "reason": ref.reason,
                "cold": fmt_ms(ref.render_ms),
                "cached": ref.cached,
            }
            if ref is not None
            else None
        ),
    }
    data.update(extra or {})
    return data
