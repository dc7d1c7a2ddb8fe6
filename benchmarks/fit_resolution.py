"""Is the report's low-resolution fit the full-resolution optimum? (docs/fitting.md, "In the report")

For each scene and rung: fit the rung's parameters the report's way (at the card's width
over ``report.measure.fit_factor``, the reference box-averaged, the report's stopping rule
and caps), render the fitted parameters at the scene's own resolution, and compare that
loss with a fit at the full resolution (``lightcheck fit``'s strict rule, capped by
``--full-iterations`` / ``--full-budget``), both against the same full-resolution reference:

    excess = (loss of the low-res optimum at full res - loss of the full-res fit)
             / (loss as given - loss of the full-res fit)

the share of what the full fit recovers that the low-res fit misses (0: the same optimum;
negative: the low-res fit did better than the capped full one). Also the covered SSIM of
each, the steps, the stop reasons and the CPU seconds (``time.process_time``).

    python benchmarks/fit_resolution.py [scenes/a.toml ...] [--rungs classic] [--spp 64]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

DEFAULT_SCENES = ("point_pawns", "specular_spheres", "coloured_light", "grazing_plane", "spot_pawns")


def measure(path: Path, rungs: list[str], spp: int, full_iterations: int, full_budget: float) -> list[dict]:
    from lightcheck import reference, scenes
    from lightcheck.figures import metrics
    from lightcheck.localmodel.renderer import Renderer
    from lightcheck.report import measure as report
    from lightcheck.runs import fit
    from lightcheck.scenes import stage

    scene = scenes.load(path)
    ref, _ = reference.render_cached(scene, spp)
    width, height = scene.camera.resolution
    f = report.fit_factor(width, height)
    small = scenes.with_overrides(scene, {"camera.resolution": [width // f, height // f]}, name="low")
    small_ref = ref.reshape(height // f, f, width // f, f, 3).mean(axis=(1, 3))
    mask = stage.covered_mask(scene)
    ladder = {name: (s, config) for name, s, config in fit.rungs(scene)}
    small_ladder = {name: (s, config) for name, s, config in fit.rungs(small)}
    out = []
    for name in rungs:
        if name not in ladder:
            continue
        s_full, config = ladder[name]
        s_small, _ = small_ladder[name]
        t0 = time.process_time()
        low = fit.Fitter(s_small, config, small_ref, stage.covered_mask(small)).run(
            report.FIT_ITERATIONS, report.FIT_BUDGET_S, stopping=report.FIT_STOPPING
        )
        low_cpu = time.process_time() - t0
        full_fitter = fit.Fitter(s_full, config, ref, mask)
        at_full = fit.with_parameters(s_full, full_fitter.parameters, low.values())
        low_image = Renderer(at_full, config, full_fitter.spp).render()
        t0 = time.process_time()
        full = full_fitter.run(full_iterations, full_budget)
        full_cpu = time.process_time() - t0
        given = full_fitter.image_loss(full_fitter.given_image)
        low_loss = full_fitter.image_loss(low_image)
        recoverable = given - full.loss_fitted

        def ssim(image):
            return metrics.compare(image, ref, hdr_flip=False, mask=mask).headline.ssim

        out.append(
            {
                "scene": path.stem,
                "rung": name,
                "low_resolution": [width // f, height // f],
                "full_resolution": [width, height],
                "loss_given": given,
                "loss_low_at_full": low_loss,
                "loss_full_fit": full.loss_fitted,
                "excess": (low_loss - full.loss_fitted) / recoverable if recoverable > 1e-12 else 0.0,
                "ssim_given": ssim(full_fitter.given_image),
                "ssim_low_at_full": ssim(low_image),
                "ssim_full_fit": ssim(full.image),
                "low_steps": low.iterations,
                "low_stop": low.stop,
                "low_cpu_s": low_cpu,
                "full_steps": full.iterations,
                "full_stop": full.stop,
                "full_cpu_s": full_cpu,
            }
        )
        r = out[-1]
        print(
            f"{r['scene']:<18} {name:<18} {width // f}x{height // f}: {r['low_steps']:>3} steps "
            f"({r['low_stop']}, {low_cpu:5.1f} s CPU) | {width}x{height}: {r['full_steps']:>3} steps "
            f"({r['full_stop']}, {full_cpu:6.1f} s CPU) | loss given {given:.4f} low@full {low_loss:.4f} "
            f"full {full.loss_fitted:.4f} excess {r['excess']:+.3f} | SSIM {r['ssim_given']:.3f} -> "
            f"{r['ssim_low_at_full']:.3f} / {r['ssim_full_fit']:.3f}",
            flush=True,
        )
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", help=f"scene files (default: {', '.join(DEFAULT_SCENES)})")
    parser.add_argument("--rungs", default="classic", help="comma-separated rungs (default: classic)")
    parser.add_argument("--spp", type=int, default=64, help="the reference's spp (default 64)")
    parser.add_argument("--full-iterations", type=int, default=300)
    parser.add_argument("--full-budget", type=float, default=600.0)
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)
    from lightcheck.runs import session

    session.start()
    paths = [Path(p) for p in args.scenes] or [ROOT / "scenes" / f"{n}.toml" for n in DEFAULT_SCENES]
    rows = []
    for p in paths:
        rows += measure(p, args.rungs.split(","), args.spp, args.full_iterations, args.full_budget)
    if rows:
        worst = max(rows, key=lambda r: r["excess"])
        print(f"worst excess {worst['excess']:+.3f} ({worst['scene']}, {worst['rung']}); {len(rows)} fits")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
