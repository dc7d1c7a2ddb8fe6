"""Print the null-test figures: physical preset vs reference on scenes/calibration/*.toml.

For each scene: max and mean |local - reference| (linear), the share of pixels
within 1e-4 relative (+1e-6 absolute), and SSIM. Run: ``python benchmarks/null_test.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> int:
    from lightcheck.figures import metrics
    from lightcheck.runs import session

    session.start()
    from lightcheck import localmodel, reference, scenes

    print(f"{'scene':22s} {'max |d|':>10s} {'mean |d|':>10s} {'within 1e-4':>12s} {'SSIM':>8s}")
    for path in scenes.library("calibration/*.toml"):
        scene = scenes.load(path)
        local, ref = localmodel.render(scene), reference.Renderer(scene).render()
        a = metrics.agreement(local, ref)
        s = metrics.ssim(local, ref)[0]
        print(
            f"{path.stem:22s} {a['max_abs']:10.2e} {a['mean_abs']:10.2e} "
            f"{100 * a['share_within']:11.3f}% {s:8.6f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
