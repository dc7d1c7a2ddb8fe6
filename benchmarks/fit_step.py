"""What one Adam step of the report's fits costs: CPU ms and Dr.Jit kernels per step.

Per (scene, rung): the rung's ``Fitter`` at the report's fit resolution
(``report.measure.fit_factor``), fitted to the physical rung's local render (the step's cost
does not depend on the target), on one Dr.Jit thread as ``Fitter.run(deterministic=True)``
fits. A step is what ``Fitter._run`` does per iteration: the loss, ``dr.backward``, the
gradients read, ``opt.step()`` and the projection. Timed: ``time.process_time`` over
``--steps`` steps after 3 that compile; then one more step with ``dr.JitFlag.KernelHistory``
on, its kernels counted by type and width (docs/fitting.md "What a step costs").

    python benchmarks/fit_step.py [scenes/a.toml:RUNG ...] [--steps 20]

Default: specular_spheres' physical (Phong) and classic (Gouraud, six materials) rungs,
shading_modes' classic (flat, Gouraud and Phong in one scene), point_pawns' classic.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = (
    "scenes/specular_spheres.toml:physical",
    "scenes/specular_spheres.toml:classic",
    "scenes/shading_modes.toml:classic",
    "scenes/point_pawns.toml:classic",
)


def measure(path: Path, rung: str, steps: int) -> dict:
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    from lightcheck import localmodel, scenes
    from lightcheck.report.measure import downsized, fit_factor
    from lightcheck.runs import fit

    scene = scenes.load(path)
    scene, _ = downsized(scene, None, fit_factor(*scene.camera.resolution))
    ladder = {name: (s, config) for name, s, config in fit.rungs(scene)}
    if rung not in ladder:
        raise SystemExit(f"{path}: no rung {rung!r} (its rungs: {', '.join(ladder)})")
    target = localmodel.Renderer(scene, localmodel.PRESETS["physical"]).render()
    s, config = ladder[rung]
    fitter = fit.Fitter(s, config, target)
    keys = [p.key for p in fitter.parameters]
    threads = dr.thread_count()
    dr.set_thread_count(1)
    try:
        opt = mi.ad.Adam(lr=1.0)
        for key, value in fitter.initial().items():
            opt[key] = value
        opt.set_learning_rate({p.key: fit.LEARNING_RATES[p.kind] for p in fitter.parameters})

        def step():  # Fitter.run's step: the forward, the backward and Adam's move
            fitter.loss_and_gradients(opt, keys)
            fitter.advance(opt, keys)

        for _ in range(3):
            step()
        cpu = time.process_time()
        for _ in range(steps):
            step()
        cpu = (time.process_time() - cpu) / steps
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        try:
            dr.kernel_history()
            step()
            history = dr.kernel_history()
        finally:
            dr.set_flag(dr.JitFlag.KernelHistory, False)
    finally:
        dr.set_thread_count(threads)
    kinds = Counter((str(k["type"]).split(".")[-1], k["size"]) for k in history)
    return {
        "scene": path.stem,
        "rung": rung,
        "resolution": list(scene.camera.resolution),
        "spp": fitter.spp,
        "scalars": sum(len(np.ravel(p.given)) for p in fitter.parameters),
        "cpu_ms": cpu * 1e3,
        "kernels": len(history),
        "by_kind": kinds,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("points", nargs="*", help="SCENE.toml:RUNG (default: four)")
    parser.add_argument("--steps", type=int, default=20)
    args = parser.parse_args(argv)
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    print(f"load {os.getloadavg()[0]:.2f}; one Dr.Jit thread; {args.steps} steps timed", flush=True)
    for point in args.points or DEFAULT:
        name, _, rung = point.rpartition(":")
        path = Path(name) if Path(name).exists() else ROOT / name
        r = measure(path, rung, args.steps)
        big = ", ".join(
            f"{n} {t} x{w}" for (t, w), n in sorted(r["by_kind"].items(), key=lambda x: -x[1]) if w > 1
        )
        print(
            f"{r['scene']:<18} {r['rung']:<10} {r['resolution'][0]}x{r['resolution'][1]} {r['spp']} spp, "
            f"{r['scalars']} scalars: {r['cpu_ms']:6.1f} ms CPU a step, {r['kernels']} kernels ({big})",
            flush=True,
        )
    print(f"load {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
