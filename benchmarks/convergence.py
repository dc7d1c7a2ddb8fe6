"""Is the reference converged? Two renders with different seeds, and one at 4x the spp.

For each scene given (default: the library scenes whose reference is Monte
Carlo), prints 1 - SSIM and mean FLIP between the planned reference (seed 0)
and (a) the same plan with seed 7, (b) 4x the spp with seed 3, for the
planned sampler and for the ``independent`` sampler. The plan's spp counts as
converged when (a) and (b) are both below 1 - SSIM = 0.002.
Run: ``python benchmarks/convergence.py [SCENES...]``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main(argv: list[str]) -> int:
    from lightcheck import metrics, session
    session.start()
    from lightcheck import reference
    from lightcheck import scenes

    paths = [Path(p) for p in argv] or [p for p in scenes.library()
                                        if not reference.plan(scenes.load(p)).delta_only]
    print(f"{'scene':26s} {'plan':>14s} {'sampler':>12s} {'seed 1-SSIM':>12s} "
          f"{'4x 1-SSIM':>10s} {'4x FLIP':>8s} {'s':>6s}")
    for path in paths:
        scene = scenes.load(path)
        for sampler in ("multijitter", "independent"):
            r = reference.Renderer(scene, sampler=sampler)
            start = time.perf_counter()
            a = r.render(seed=0)
            b = r.render(seed=7)
            c = r.render(seed=3, spp=4 * r.spp)
            s = time.perf_counter() - start
            print(f"{path.stem:26s} {r.plan.integrator + ' ' + str(r.spp):>14s} "
                  f"{sampler:>12s} {1 - metrics.ssim(a, b)[0]:12.5f} "
                  f"{1 - metrics.ssim(a, c)[0]:10.5f} {metrics.flip(a, c)[0]:8.5f} {s:6.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
