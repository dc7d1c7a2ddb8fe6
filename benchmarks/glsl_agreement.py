"""The built-in GLSL shaders against the local model on every library scene.

For each scene (``scenes/*.toml``, ``scenes/calibration/*.toml``) at a small resolution,
both renderers configured as the lecture-correct classic (testkit/glsl_agreement.py:
CLASSIC_AS_TAUGHT), it prints the median and 99th percentile of |diff| (max over channels)
over covered pixels away from the silhouette band, the band's share of the image, and the
median with the local model's own ``independent`` sampler (its sampling noise included).
Run: ``python benchmarks/glsl_agreement.py [--resolution 64x48]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", default="64x48")
    args = parser.parse_args()
    w, h = (int(x) for x in args.resolution.split("x"))

    from lightcheck.scenes import runtime

    runtime.init()
    import numpy as np

    from lightcheck import glsl, localmodel, scenes

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # testkit/ (not installed)
    from testkit import glsl_agreement as helpers

    paths = scenes.library() + scenes.library("calibration/*.toml")
    print(
        f"{'scene':34s} {'median':>9s} {'p99':>9s} {'interior':>8s} {'band':>6s} "
        f"{'indep. median':>13s}  not built in"
    )
    for path in paths:
        scene = scenes.with_overrides(
            scenes.load(path), {**helpers.CLASSIC_AS_TAUGHT, "camera.resolution": [w, h]}
        )
        a = helpers.agreement(scene)
        independent = localmodel.Renderer(scene).render()
        r = glsl.Renderer(scene, config=helpers.glsl_config(scene))
        inner, _ = r.interior()
        noisy = float(np.median(np.abs(a["image"] - independent).max(axis=2)[inner]))
        name = path.relative_to(scenes.LIBRARY_DIR)
        print(
            f"{str(name):34s} {a['median']:9.2e} {a['p99']:9.2e} {a['interior']:8.2f} "
            f"{a['band']:6.2f} {noisy:13.2e}  {'; '.join(glsl.unsupported(scene)) or '-'}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
