"""The ladders as the text table ``lightcheck ablate`` prints."""

from __future__ import annotations

from .ladders import Ladder


def table_lines(lad: Ladder) -> list[str]:
    """The ladders as a text table: each rung's headline figures (over the covered pixels, as
    the report's; the header says which) and its cost against the ladder's base rung."""
    lines = []
    for title, part in (
        ("approximations, on top of physical", lad),
        ("mistakes the lecture warns about, on top of classic", lad.mistakes),
    ):
        if part is None:
            continue
        base = part.baseline.metrics.headline
        pixels = "covered pixels" if part.baseline.metrics.covered is not None else "full frame"
        lines.append(f"-- {title} (figures over the {pixels})")
        lines.append(
            f"{'rung':40s} {'SSIM':>7s} {'FLIP':>7s} {'relMSE':>9s} {'energy':>7s} "
            f"{'dSSIM':>7s} {'dFLIP':>7s} {'warm ms':>8s}"
        )
        for r in part.rungs:
            m = r.metrics.headline
            lines.append(
                f"{r.name:40s} {m.ssim:7.4f} {m.flip:7.4f} {m.relmse:9.3g} "
                f"{m.energy_ratio:7.3f} {base.ssim - m.ssim:+7.4f} "
                f"{m.flip - base.flip:+7.4f} {r.warm_ms:8.2f}"
            )
        for name, why in part.left_out:
            lines.append(f"(left out: {name}: {why})")
    for d in lad.d_ref:
        lines.append(
            f"(no attenuation: light {d['light']} ({d['type']}) matched at d_ref = "
            f"{d['d_ref']:.3g}, its distance to the {d['to']})"
        )
    if lad.leftover:
        lines.append("-- what no switch removes, part by part (1 - SSIM, FLIP of the pair)")
        for p in lad.leftover:
            lines.append(f"{p.name:40s} {p.ssim_error:7.4f} {p.flip:7.4f}   {p.how}")
    return lines
