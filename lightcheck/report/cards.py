"""One scene's card: the images on disk and the plain dict the ``scene_card`` macro draws.

Both the full report (:func:`lightcheck.report.build`) and the pytest
plugin's failure page (:func:`lightcheck.report.failure_summary`) go through
:func:`card`, so a scene looks the same in both.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .. import colormaps
from .. import metrics as metrics_module
from ..images import srgb8, write_png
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


def slug(text: str, taken: set | None = None) -> str:
    """A file-system and URL-safe name for ``text``, unique within ``taken`` (updated)."""
    base = re.sub(r"[^a-z0-9]+", "-", str(text).lower()).strip("-")[:60] or "scene"
    name, i = base, 2
    while taken is not None and name in taken:
        name, i = f"{base}-{i}", i + 1
    if taken is not None:
        taken.add(name)
    return name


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


def _check_dict(check) -> dict:
    d = check.as_dict() if hasattr(check, "as_dict") else dict(check)
    if "op" not in d:
        d["op"] = ">=" if d.get("at_least") else "<="
    if "passed" not in d:
        v, t = d["value"], d["threshold"]
        d["passed"] = v >= t if d["op"] == ">=" else v <= t
    return d


def case_title(case) -> str:
    title = getattr(case, "title", None)
    if title is None and getattr(case, "scene", None) is not None:
        title = case.scene.title
    return str(title if title is not None else "untitled")


def case_description(case) -> str:
    text = getattr(case, "description", None)
    if text is None and getattr(case, "scene", None) is not None:
        text = getattr(case.scene, "description", "")
    return str(text or "")


def status(checks: list[dict]) -> str:
    """``"fail"`` if any threshold fails, ``"pass"`` if all pass, ``"none"`` without thresholds."""
    if not checks:
        return "none"
    return "pass" if all(c["passed"] for c in checks) else "fail"


def write_images(out: Path, local: np.ndarray, reference: np.ndarray, m) -> dict:
    """The five display PNGs of a comparison under ``out``; returns their scales.

    local.png and reference.png: sRGB-encoded, clipped (``images.srgb8``);
    diff.png: linear ``|local - reference|`` (channel mean), magma on
    ``[0, vmax]``, vmax its 99.5th percentile; ssim.png: ``1 - SSIM`` map on
    ``[0, 1]``; flip.png: the LDR-FLIP map on ``[0, 1]``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_png(out / "local.png", srgb8(local))
    write_png(out / "reference.png", srgb8(reference))
    diff = colormaps.error_map(np.nan_to_num(m.abs_diff, nan=0.0))
    write_png(out / "diff.png", diff.image)
    write_png(out / "ssim.png", colormaps.ssim_map_image(np.nan_to_num(m.ssim_map, nan=0.0)).image)
    write_png(out / "flip.png", colormaps.flip_map_image(np.nan_to_num(m.flip_map, nan=0.0)).image)
    return {"diff_vmax": diff.vmax, "cmap": diff.cmap}


def card(case, out_dir: Path, rel: str, *, card_id: str, extra: dict | None = None) -> dict:
    """Write ``case``'s images under ``out_dir / rel`` and return its card dict.

    ``case`` is Comparison-like: ``local``, ``reference`` (linear float32
    HxWx3), ``metrics`` (:class:`lightcheck.metrics.Metrics`, or None to
    compute it), ``checks`` (``compare.Check`` or dicts), and a title (its
    own ``title`` or ``scene.title``). Optional: ``description``,
    ``local_timing``, ``reference_meta``. ``extra`` entries are merged into
    the card (``ablation``, ``accuracy``, ``reference_warm_ms``, ``note``, ...).
    """
    checks = [_check_dict(c) for c in (getattr(case, "checks", None) or [])]
    if getattr(case, "local", None) is None:  # nothing rendered (e.g. the scene file was refused)
        data = {"id": card_id, "title": case_title(case), "description": case_description(case),
                "status": status(checks), "checks": checks, "metrics": [], "images": None,
                "local": None, "reference": None}
        data.update(extra or {})
        return data
    local = np.asarray(case.local, dtype=np.float32)
    reference = np.asarray(case.reference, dtype=np.float32)
    m = getattr(case, "metrics", None)
    if m is None:
        m = metrics_module.compare(local, reference)
    by_metric = {c["metric"]: c for c in checks}
    values = m.as_dict() if hasattr(m, "as_dict") else dict(m)
    rows = []
    for key, label, reading, pattern in METRIC_ROWS:
        chk = by_metric.get(key)
        rows.append({
            "key": key, "label": label, "reading": reading,
            "value": fmt(values.get(key), pattern),
            "pipeline": metrics_module.PIPELINE.get(key, ""),
            "threshold": (f"{chk['op']} {chk['threshold']:g}" if chk else ""),
            "passed": (chk["passed"] if chk else None),
        })
    scales = write_images(out_dir / rel, local, reference, m)
    timing = getattr(case, "local_timing", None)
    meta = dict(getattr(case, "reference_meta", None) or {})
    height, width = local.shape[:2]
    data = {
        "id": card_id,
        "title": case_title(case),
        "description": case_description(case),
        "status": status(checks),
        "checks": checks,
        "metrics": rows,
        "images": {name.removesuffix(".png"): f"{rel}/{name}" for name in IMAGE_FILES},
        "hdr": viewer.pair(out_dir / rel, rel, local, reference),  # the viewer's linear pixels
        "width": width, "height": height,
        "diff_vmax": fmt(scales["diff_vmax"], "{:.3g}"),
        "diff_vmax_value": scales["diff_vmax"],
        "local": ({"cold": fmt_ms(timing.cold_ms), "warm": fmt_ms(timing.warm_ms),
                   "runs": len(getattr(timing, "warm_runs", ()) or ())} if timing else None),
        "reference": ({"integrator": meta.get("integrator", "?"), "spp": meta.get("spp", "?"),
                       "reason": meta.get("reason", ""),
                       "cold": fmt_ms(meta.get("render_ms")),
                       "cached": bool(meta.get("cached"))} if meta else None),
    }
    data.update(extra or {})
    return data
