"""Where a scene's ablation and accuracy sweep spend their CPU: HDR-FLIP per rung, the rest.

    python benchmarks/ablation_cpu.py scenes/spot_pawns.toml scenes/specular_spheres.toml

Per scene, as the report measures it (``measure.measure_scene``'s steps, one process, no
pool): the comparison (its reference from ``LIGHTCHECK_CACHE`` where there, else rendered
and not counted below), then the two ladders with their leftover, then the sweep (the local
points and the Monte Carlo ladder, rendered again: the sweep cache is not read). Printed:
CPU seconds (``time.process_time``: every thread of the process) of the ablation and of the
sweep, and within the ablation HDR-FLIP in all and per rung (the comparison's own, computed
in the compare step, is ``(comparison)``), LDR-FLIP and SSIM. The HDR-FLIP of the rungs is
what a page that showed it on fewer rungs would save (docs/benchmarks.md, "The cold report's
CPU"). On a shared machine the CPU seconds still grow with the load: compare scenes run
side by side, not against an old run.
"""

from __future__ import annotations

import argparse
import collections
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    ns = parser.parse_args()

    from lightcheck import scenes
    from lightcheck.figures import metrics
    from lightcheck.runs import accuracy, session
    from lightcheck.runs.ablate import ladders
    from lightcheck.runs.compare import compare
    from lightcheck.runs.local_renders import LocalRenders

    session.start(None)
    cpu: collections.Counter = collections.Counter()
    per_rung: collections.Counter = collections.Counter()
    rung = ["(comparison)"]

    def clocked(name, fn, by_rung=False):
        def run(*args, **kwargs):
            start = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                spent = time.process_time() - start
                cpu[name] += spent
                if by_rung:
                    per_rung[rung[0]] += spent

        return run

    real_rung = ladders._rung

    def named_rung(scene, renders, config, ref, name, *args, **kwargs):
        rung[0] = name
        return real_rung(scene, renders, config, ref, name, *args, **kwargs)

    ladders._rung = named_rung
    metrics._hdr_flip = clocked("hdr_flip", metrics._hdr_flip, by_rung=True)
    metrics._ldr_flip = clocked("ldr_flip", metrics._ldr_flip)
    metrics._ssim = clocked("ssim", metrics._ssim)
    for path in ns.scenes:
        cpu.clear()
        per_rung.clear()
        rung[0] = "(comparison)"
        scene = scenes.load(path)
        renders = LocalRenders(3)
        c = compare(scene, repeats=3, renders=renders)
        before = dict(cpu)
        start = time.process_time()
        ladders.scene_ladder(scene, c.reference, c.reference_info.details, repeats=3, renders=renders)
        ablation = time.process_time() - start
        during = {k: cpu[k] - before.get(k, 0.0) for k in cpu}
        start = time.process_time()
        points = accuracy.local_points(scene, c.reference, 3, renders=renders)
        meta = c.reference_info.details
        accuracy.monte_carlo_points(
            scene,
            c.reference,
            int(meta["spp"]),
            local_error=min(p.ssim_error for p in points),
            noise=meta.get("noise"),
            mask=renders.covered(scene),
        )
        sweep = time.process_time() - start
        rungs = {k: v for k, v in per_rung.items() if k != "(comparison)"}
        print(
            f"{Path(path).stem}: ablation {ablation:.1f} s CPU (HDR-FLIP {sum(rungs.values()):.1f} s "
            f"on {len(rungs)} rungs, LDR-FLIP {during.get('ldr_flip', 0.0):.1f} s, SSIM "
            f"{during.get('ssim', 0.0):.1f} s), sweep {sweep:.1f} s CPU"
        )
        for name, spent in per_rung.items():
            print(f"    HDR-FLIP {spent:5.2f} s  {name}")


if __name__ == "__main__":
    main()
