"""How render time grows with pixels, lights, triangles and objects: a table and one plot.

Four sweeps, each from a base scene (spheres on a plane, point lights, Phong,
physical preset, ``--spp`` samples) with one quantity varied:

- pixels: 128^2, 256^2, 512^2, 1024^2 (the other sweeps are at 512^2);
- lights: 1, 2, 4, 8, 16 point lights;
- triangles: one sphere tessellated to ~1e3, 1e4, 1e5, 1e6 triangles;
- objects: 1, 4, 16, 64 spheres (962 triangles each, plus the 2-triangle plane).

Each point times the local model, the local model on the same scene with ``gltf``
(microfacet, metallic-roughness) materials (``local_gltf``, ``bench_local.gltf_scene``),
Mitsuba's ``aov`` (visibility only) and the reference's ``lc_direct`` (shadow rays,
every emitter once): one cold run, then the median of ``--repeats`` warm runs
(``dr.sync_thread()`` before the clock stops).

The fitted cost (``lightcheck.runs.fit``, docs/fitting.md) has its own two sweeps: the time of
one Adam step of the ``classic`` rung's fit (``fit.Fitter.run``, one thread, as the report
fits) against the pixels (``fit pixels``) and against the free parameters (``fit params``:
more point lights, each an RGB colour to fit, at 128^2). A step is timed as the difference
of a 2-step and a 10-step fit over their step counts (the set-up and the final real render
cancel out), after one fit that compiles the kernels. Printed: ms per point and, per renderer, the log-log slope between the
sweep's last two points (1 = linear) and a least-squares fit ``t = a + b x``:
``a`` is the cost that does not grow with the quantity (kernel launch, the
camera rays, visibility), ``b x`` the part that does. Written: ``benchmarks/scaling.png``
(not committed). Run: ``python benchmarks/scaling.py [--spp 4] [--repeats 3] [--small]``
(``--small``: each sweep's largest point left out and the base scene at 256^2, for a loaded
machine).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.bench_local import gltf_scene, stage_text  # noqa: E402  (shared with the kernel bench)

BASE = """[materials.board]
kd = [0.35, 0.3, 0.25]
[local]
preset = "physical"
shading = "phong"
[[objects]]
shape = "plane"
material = "board"
scale = [6.0, 1.0, 6.0]
"""

SPHERE = """[[objects]]
shape = "sphere"
detail = {detail}
material = "ivory"
translate = [{x}, {y}, {z}]
scale = [{s}, {s}, {s}]
"""

LIGHT = """[[lights]]
type = "point"
position = [{x}, 3.5, {z}]
color = [{c}, {c}, {c}]
"""


def scene_text(res=512, spp=4, lights=3, objects=4, detail=32) -> str:
    """The base scene: ``objects`` spheres on a grid, ``lights`` point lights on a circle."""
    side = math.ceil(math.sqrt(objects))
    size = 5.0 / side
    parts = [stage_text("scaling", (0.0, 4.0, 9.0), (0.0, 0.5, 0.0), res, spp), BASE]
    for i in range(objects):
        x = -2.5 + size * (i % side + 0.5)
        z = -2.5 + size * (i // side + 0.5)
        parts.append(SPHERE.format(detail=detail, x=x, y=0.4 * size, z=z, s=0.4 * size))
    for k in range(lights):
        angle = 2 * math.pi * k / lights
        parts.append(LIGHT.format(x=3.0 * math.cos(angle), z=3.0 * math.sin(angle), c=12.0 / lights))
    return "".join(parts)


def detail_for(triangles: int) -> int:
    """Sphere segments giving about ``triangles`` triangles (detail^2 - 2 detail for detail // 2 rings)."""
    return max(3, round(1 + math.sqrt(1 + triangles)))


def sweeps(spp: int, small: bool = False) -> dict[str, list[tuple[float, dict]]]:
    """Per sweep: (x value, scene_text keywords) points (``small``: the largest left out, the
    base at 256^2)."""
    base = {"res": 256} if small else {}
    out = {
        "pixels": [(r * r, {"res": r, "spp": spp}) for r in (128, 256, 512, 1024)],
        "lights": [(n, {**base, "lights": n, "spp": spp}) for n in (1, 2, 4, 8, 16)],
        "triangles": [
            (t, {**base, "objects": 1, "detail": detail_for(t), "spp": spp})
            for t in (1_000, 10_000, 100_000, 1_000_000)
        ],
        "objects": [(n, {**base, "objects": n, "spp": spp}) for n in (1, 4, 16, 64)],
    }
    return {k: v[:-1] for k, v in out.items()} if small else out


def fit_sweeps(spp: int, small: bool = False) -> dict[str, list[tuple[float, dict]]]:
    """The fit's sweeps: (x, scene_text keywords); x is pixels, or None (free parameters,
    counted once the fitter is built)."""
    sizes = (32, 64, 128) if small else (32, 64, 128, 256)
    lights = (1, 2, 4, 8) if small else (1, 2, 4, 8, 16)
    return {
        "fit pixels": [(r * r, {"res": r, "spp": spp}) for r in sizes],
        "fit params": [(None, {"res": 128, "lights": n, "spp": spp}) for n in lights],
    }


def warm_median(fn, repeats: int) -> tuple[float, float]:
    """(cold ms, median warm ms) of ``fn``, the clock stopped after ``dr.sync_thread()``."""
    import drjit as dr

    times = []
    for _ in range(repeats + 1):
        start = time.perf_counter()
        fn()
        dr.sync_thread()
        times.append((time.perf_counter() - start) * 1e3)
    return times[0], statistics.median(times[1:])


def measure_point(kwargs: dict, repeats: int) -> dict:
    import mitsuba as mi

    from lightcheck import localmodel, reference, scenes
    from lightcheck.scenes import stage as stage_module

    scene = scenes.loads(scene_text(**kwargs), "scaling.toml")
    triangles = sum(int(stage.face_count()) for stage in stage_module.load(scene).shapes())
    out = {"triangles": triangles}
    local = localmodel.Renderer(scene)
    aov = mi.load_dict({"type": "aov", "aovs": "nn:sh_normal"})
    ref = reference.Renderer(scene, spp=scene.camera.spp, sampler="independent")
    lc = mi.load_dict({"type": "lc_direct", "shadows": True})
    gltf = localmodel.Renderer(gltf_scene(scene))
    spp = scene.camera.spp
    for name, fn in (
        ("local", local.render_tensor),
        ("local_gltf", gltf.render_tensor),
        ("aov", lambda: mi.render(local.stage, integrator=aov, spp=spp)),
        ("lc_direct", lambda: mi.render(ref.stage, integrator=lc, spp=spp)),
    ):
        out[f"{name}_cold_ms"], out[f"{name}_ms"] = warm_median(fn, repeats)
    return out


def free_values(fitter) -> int:
    """The number of free scalars of a fit (an RGB parameter is three)."""
    return sum(len(p.given) if isinstance(p.given, tuple) else 1 for p in fitter.parameters)


def measure_fit_point(kwargs: dict) -> dict:
    """ms per Adam step of the classic rung's fit (lightcheck.runs.fit) to the physical render."""
    from lightcheck import localmodel, scenes
    from lightcheck.runs import fit
    from lightcheck.scenes import stage as stage_module

    scene = scenes.loads(scene_text(**kwargs), "scaling.toml")
    target = localmodel.Renderer(scene, localmodel.PRESETS["physical"]).render()
    name, rung_scene, config = next(r for r in fit.rungs(scene) if r[0] == "classic")
    fitter = fit.Fitter(rung_scene, config, target, stage_module.covered_mask(scene))
    fitter.run(2, 600.0)  # compiles the kernels
    runs = []
    for steps in (2, 10):
        start = time.perf_counter()
        result = fitter.run(steps, 600.0)
        runs.append(((time.perf_counter() - start) * 1e3, result.iterations))
    (t_a, n_a), (t_b, n_b) = runs
    return {
        "fit_ms": (t_b - t_a) / max(n_b - n_a, 1),
        "parameters": free_values(fitter),
        "pixels": int(scene.camera.resolution[0] * scene.camera.resolution[1]),
        "steps": [n_a, n_b],
    }


def slope(xs, ys) -> float:
    """d log t / d log x between the last two points (1 = linear)."""
    return math.log(ys[-1] / ys[-2]) / math.log(xs[-1] / xs[-2])


def affine_fit(xs, ys) -> tuple[float, float]:
    """Least squares ``t = a + b x``: (a ms, b ms per unit of x)."""
    import numpy as np

    b, a = np.polyfit(np.asarray(xs, float), np.asarray(ys, float), 1)
    return float(a), float(b)


RENDERERS = ("local", "local_gltf", "aov", "lc_direct")
COLOURS = ("#d95f02", "#7570b3", "#555555", "#1b9e77")


def plot(results: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(results), figsize=(3.5 * len(results), 3.4), constrained_layout=True)
    for ax, (sweep, points) in zip(np.atleast_1d(axes), results.items()):
        xs = [p["x"] for p in points]
        if sweep.startswith("fit"):
            ax.plot(xs, [p["fit_ms"] for p in points], "o-", color="#e7298a", ms=4, label="fit: ms per step")
            ax.set_xscale("log")
            ax.set_xlabel("pixels" if sweep == "fit pixels" else "free parameters (at 128^2)")
            ax.set_ylabel("ms per Adam step")
            ax.grid(True, which="both", alpha=0.25)
            ax.legend(fontsize=7)
            continue
        for name, colour in zip(RENDERERS, COLOURS):
            ys = [p[f"{name}_ms"] for p in points]
            ax.plot(xs, ys, "o-", color=colour, ms=4, label=name)
        a, b = affine_fit(xs, [p["local_ms"] for p in points])
        ax.plot(xs, [a + b * x for x in xs], ":", color="#d95f02", lw=0.8, label="local: fit a + b x")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(sweep)
        ax.set_ylabel("warm ms (log)")
        ax.grid(True, which="both", alpha=0.25)
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--only", choices=["pixels", "lights", "triangles", "objects", "fit pixels", "fit params"], nargs="*"
    )
    parser.add_argument("--small", action="store_true", help="leave each sweep's largest point out")
    parser.add_argument("--out", default=str(Path(__file__).with_name("scaling.png")))
    parser.add_argument("--variant", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    from lightcheck.runs import session

    session.start(args.variant)
    import mitsuba as mi

    results = {}
    for sweep, points in sweeps(args.spp, args.small).items():
        if args.only and sweep not in args.only:
            continue
        results[sweep] = []
        for x, kwargs in points:
            point = dict(measure_point(kwargs, args.repeats), x=x)
            results[sweep].append(point)
            print(
                f"{sweep:9s} {x:>9,.0f}  tris {point['triangles']:>9,d}  "
                + "  ".join(f"{n} {point[f'{n}_ms']:8.1f} ms" for n in RENDERERS),
                flush=True,
            )
        xs = [p["x"] for p in results[sweep]]
        print(
            f"{sweep:9s} last log-log slope: "
            + "  ".join(f"{n} {slope(xs, [p[f'{n}_ms'] for p in results[sweep]]):.2f}" for n in RENDERERS)
        )
        fits = {n: affine_fit(xs, [p[f"{n}_ms"] for p in results[sweep]]) for n in RENDERERS}
        print(
            f"{sweep:9s} fit t = a + b x: "
            + "  ".join(
                f"{n} a {a:.1f} ms, b x at the largest point {b * xs[-1]:.1f} ms"
                for n, (a, b) in fits.items()
            ),
            flush=True,
        )
    for sweep, points in fit_sweeps(args.spp, args.small).items():
        if args.only and sweep not in args.only:
            continue
        results[sweep] = []
        for x, kwargs in points:
            point = measure_fit_point(kwargs)
            point["x"] = point["pixels"] if x is not None else point["parameters"]
            results[sweep].append(point)
            print(
                f"{sweep:10s} pixels {point['pixels']:>7,d}  parameters {point['parameters']:>3d}  "
                f"fit {point['fit_ms']:8.1f} ms per step (steps {point['steps']})",
                flush=True,
            )
        xs, ys = [p["x"] for p in results[sweep]], [p["fit_ms"] for p in results[sweep]]
        a, b = affine_fit(xs, ys)
        print(
            f"{sweep:10s} last log-log slope {slope(xs, ys):.2f}; fit t = a + b x: a {a:.1f} ms, "
            f"b x at the largest point {b * xs[-1]:.1f} ms",
            flush=True,
        )
    base = "256^2" if args.small else "512^2"
    title = (
        f"warm render time vs size ({mi.variant()}, {args.spp} spp, median of "
        f"{args.repeats}; base {base}, 3 point lights, 4 spheres)"
    )
    plot(results, Path(args.out), title)
    print(f"wrote {args.out}")
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
