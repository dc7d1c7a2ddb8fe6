"""What each Monte Carlo library reference needs to converge: spp, seconds, the noise reached.

For each scene given (default: the library scenes whose reference is Monte
Carlo), at its library resolution, it converges the reference by measurement
(``reference.converge``: passes with independent seeds until two halves agree
to 1 - SSIM <= target over covered pixels, or a cap) and prints the spp
reached, the passes, the seconds, the figure and whether the cap was hit. It
then measures the local model's own error against that reference (1 - SSIM,
covered pixels) and, from the loop's history, the spp at which the halves
first met ``max(target, local error / 10)`` (the target the lightcheck layer
asks for when it passes ``local_error``).

Run: ``python benchmarks/convergence.py [--max-seconds S] [--max-spp N] [SCENES...]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--max-seconds", type=float, default=None)
    parser.add_argument("--max-spp", type=int, default=None)
    parser.add_argument("--target", type=float, default=None)
    parser.add_argument("--resolution", default=None, help="WxH instead of the library's")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    from dataclasses import replace

    from lightcheck.runs import session

    session.start()
    from lightcheck import localmodel, reference, scenes
    from lightcheck.reference import converge
    from lightcheck.scenes import imaging
    from lightcheck.scenes import stage as stage_module

    def budget_for(integrator):
        budget = converge.BUDGETS[integrator]
        for name in ("max_seconds", "max_spp", "target"):
            if getattr(args, name) is not None:
                budget = replace(budget, **{name: getattr(args, name)})
        return budget

    paths = [Path(p) for p in args.scenes] or [
        p for p in scenes.library() if reference.plan(scenes.load(p)).converge
    ]
    print("budgets: " + "; ".join(f"{k}: {budget_for(k).as_dict()}" for k in converge.BUDGETS))
    print(
        f"{'scene':24s} {'plan':>6s} {'res':>8s} {'spp':>6s} {'passes':>6s} {'s':>6s} "
        f"{'1-SSIM':>8s} {'capped':>6s} {'local err':>9s} {'target':>7s} {'spp@target':>10s}"
    )
    rows = []
    for path in paths:
        scene = scenes.load(path)
        if args.resolution:
            w, h = (int(v) for v in args.resolution.split("x"))
            scene = scenes.with_overrides(scene, {"camera.resolution": [w, h]})
        renderer = reference.Renderer(scene)
        budget = budget_for(renderer.plan.integrator)
        start = time.perf_counter()
        mask = stage_module.covered_mask(scene)
        image, noise = converge.converge(renderer, budget, mask=mask)
        seconds = time.perf_counter() - start
        local = localmodel.Renderer(scene).render()
        local_error = 1.0 - imaging.covered_ssim(local, image, mask)
        loose = budget.target_for(local_error)
        at = next((spp for spp, e in noise.history if e <= loose), None)
        row = {
            "scene": path.stem,
            "integrator": renderer.plan.integrator,
            "resolution": list(scene.camera.resolution),
            "seconds": seconds,
            "local_error": local_error,
            "loose_target": loose,
            "spp_at_loose_target": at,
            **noise.as_dict(),
        }
        rows.append(row)
        res = "x".join(str(v) for v in scene.camera.resolution)
        print(
            f"{path.stem:24s} {renderer.plan.integrator:>6s} {res:>8s} {noise.spp:6d} "
            f"{noise.passes:6d} {seconds:6.1f} {noise.ssim_error:8.5f} {str(noise.capped):>6s} "
            f"{local_error:9.4f} {loose:7.4f} {at if at else '-':>10}",
            flush=True,
        )
        print(f"    history (spp, 1-SSIM): {noise.history}", flush=True)
    if args.json:
        print(json.dumps({"rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
