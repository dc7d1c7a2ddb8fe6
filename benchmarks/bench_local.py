"""The project's performance table: every renderer as a ratio to Mitsuba finding the visible surfaces.

At 512x512, 16 spp, Phong shading and 3 lights (directional, point, spot) plus
ambient on a scene of pawns and spheres, it times in one process, against
Mitsuba's ``aov`` integrator with ``nn:sh_normal`` (visibility only, the floor):

- the local model (``physical`` and ``classic`` presets, each shading mode);
- the built-in GLSL shaders on the machine's OpenGL (``lightcheck.glsl``; the
  frame is draw + box filter to ``ctx.finish()``, no read-back); skipped, with
  the reason, when ``lightcheck.glsl`` is not importable or has no context;
- the float64 NumPy model (``numpy_local.py``: Mitsuba casts the rays, NumPy
  does the rest), timed at ``--numpy-resolution`` with 1 sample per pixel
  and scaled per sample to the table's pixels x spp;
- the reference at the same spp: ``lc_direct`` (each emitter sampled once,
  shadow rays) and Mitsuba's ``direct`` (MIS, 1 emitter + 1 BSDF sample),
  both with the ``independent`` sampler.

Method (DESIGN.md, "Timing"): each row is rendered once cold (compilation),
then timed in *pairs* with ``aov``: for each of ``--repeats`` rounds, every row
in turn is timed right next to an ``aov`` render (aov first on a row's even
pairs, second on its odd ones, so neither gets the warmer slot), the rows'
rounds interleaved (A B A C ... A B A C ...) so slow drift of the machine falls
on every row alike. A row's ratio is the median of its per-pair ratios
row / aov, its spread the interquartile range of those ratios, its precision
the median's relative standard error (from the IQR: :func:`relative_se`); its
warm time the median of its runs. Rows whose standard error is above
``--target-se`` then get more rounds, interleaved among themselves, until they
meet it, reach ``--max-pairs`` or ``--budget`` seconds are spent. The ``aov``
row pairs two ``aov`` renders: its spread is the method's own noise floor.
The table ends with the load average before and after.

Run: ``make bench`` or ``python benchmarks/bench_local.py [--resolution 512]
[--spp 16] [--repeats 20] [--target-se 0.006] [--budget 60] [--max-pairs 80]
[--json]``. ``--json`` prints one object with the keys ``resolution, spp,
repeats, variant, aov_warm_ms, rows`` (each row: ``cold_ms, warm_ms,
ratio_to_aov, operations``, plus ``ratio_q1, ratio_q3, ratio_iqr, ratio_se,
pairs, skipped, note``), ``load_average`` and ``seconds``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def stage_text(title: str, eye, target, res: int, spp: int) -> str:
    """The start of every benchmark scene (also benchmarks/scaling.py's): the camera, a dim
    ambient and the glossy ivory material of the objects."""
    return (
        f'format = 2\ntitle = "{title}"\n[camera]\neye = {list(eye)}\ntarget = {list(target)}\n'
        f"fov = 40.0\nresolution = [{res}, {res}]\nspp = {spp}\n"
        "[ambient]\ncolor = [0.03, 0.03, 0.03]\n"
        "[materials.ivory]\nkd = [0.7, 0.65, 0.55]\nks = [0.3, 0.3, 0.3]\nshininess = 40.0\n"
    )


SCENE = """[materials.board]
model = "blinn-phong"
kd = [0.35, 0.3, 0.25]
ks = [0.2, 0.2, 0.2]
shininess = 80.0
[[objects]]
shape = "plane"
material = "board"
scale = [4.0, 1.0, 4.0]
{objects}
[[lights]]
type = "directional"
direction = [-1.0, -1.5, -0.5]
color = [0.6, 0.6, 0.6]
[[lights]]
type = "point"
position = [2.0, 3.0, 2.0]
color = [12.0, 12.0, 12.0]
[[lights]]
type = "spot"
position = [-2.0, 4.0, 1.0]
target = [0.0, 0.0, 0.0]
cutoff = 35.0
color = [15.0, 15.0, 15.0]
[local]
preset = "physical"
shading = "{shading}"
"""

OBJECT = """[[objects]]
shape = "{shape}"
material = "ivory"
translate = [{x}, {y}, {z}]
scale = [{s}, {s}, {s}]
"""


def scene_text(res: int, spp: int, shading: str) -> str:
    objects = []
    for i, x in enumerate((-2.0, -0.7, 0.7, 2.0)):
        objects.append(OBJECT.format(shape="pawn", x=x, y=0.0, z=-0.5, s=0.6))
        objects.append(OBJECT.format(shape="sphere", x=x, y=0.4, z=1.0 + 0.1 * i, s=0.4))
    return stage_text(
        "benchmark: pawns and spheres under three lights", (0.0, 3.0, 7.0), (0.0, 0.8, 0.0), res, spp
    ) + SCENE.format(shading=shading, objects="".join(objects))


@dataclass
class Row:
    """One renderer of the table: ``run()`` renders once; ``scale`` turns its ms into table ms."""

    name: str
    run: Callable[[], object] | None
    scale: float = 1.0
    operations: int | None = None
    note: str = ""
    skipped: str | None = None
    cold_ms: float = float("nan")
    runs: list = field(default_factory=list)  # ms, scaled
    ratios: list = field(default_factory=list)  # per pair: row / aov


def timed_ms(fn) -> float:
    """Milliseconds of ``fn()``, the clock stopped after ``dr.sync_thread()``."""
    import drjit as dr

    start = time.perf_counter()
    fn()
    dr.sync_thread()
    return (time.perf_counter() - start) * 1e3


def quartiles(values: list[float]) -> tuple[float, float, float]:
    q1, q2, q3 = (
        statistics.quantiles(values, n=4, method="inclusive") if len(values) > 1 else (values[0],) * 3
    )
    return q1, q2, q3


def relative_se(ratios: list[float]) -> float:
    """The standard error of the median of ``ratios``, relative to it.

    From the interquartile range: sigma ~ IQR / 1.349 for a normal spread, and
    the median's standard error is sqrt(pi/2) * sigma / sqrt(n).
    """
    if len(ratios) < 4:
        return math.inf
    q1, q2, q3 = quartiles(ratios)
    return math.sqrt(math.pi / 2) * (q3 - q1) / 1.349 / math.sqrt(len(ratios)) / q2


def pair(floor: Row, row: Row) -> None:
    """One (aov, row) pair; aov goes first on the row's even pairs, second on its odd ones."""
    if len(row.ratios) % 2 == 0:
        a = timed_ms(floor.run)
        b = timed_ms(row.run) * row.scale
    else:
        b = timed_ms(row.run) * row.scale
        a = timed_ms(floor.run)
    floor.runs.append(a)
    if row is not floor:
        row.runs.append(b)
    row.ratios.append(b / a)


def measure(
    floor: Row,
    rows: list[Row],
    repeats: int,
    target_se: float | None = None,
    budget_s: float = 0.0,
    max_pairs: int = 0,
) -> None:
    """Cold runs, then ``repeats`` interleaved rounds of (aov, row) pairs (module docstring).

    Then, while ``budget_s`` seconds last, more rounds for the rows whose median
    ratio is less precise than ``target_se`` (its relative standard error, see
    :func:`relative_se`), each row up to ``max_pairs`` pairs.
    """
    live = [r for r in [floor] + rows if r.skipped is None]
    for row in live:
        if row.cold_ms != row.cold_ms:  # NaN: not yet run
            row.cold_ms = timed_ms(row.run) * row.scale
    for _ in range(repeats):
        for row in live:
            pair(floor, row)
    if target_se is None:
        return
    start = time.perf_counter()
    while time.perf_counter() - start < budget_s:
        noisy = [r for r in live if relative_se(r.ratios) > target_se and len(r.ratios) < max_pairs]
        if not noisy:
            break
        for row in noisy:
            pair(floor, row)


def row_dict(row: Row) -> dict:
    if row.skipped is not None:
        return {
            "cold_ms": None,
            "warm_ms": None,
            "ratio_to_aov": None,
            "operations": None,
            "ratio_q1": None,
            "ratio_q3": None,
            "ratio_iqr": None,
            "ratio_se": None,
            "pairs": 0,
            "skipped": row.skipped,
            "note": row.note,
        }
    q1, ratio, q3 = quartiles(row.ratios)
    return {
        "cold_ms": row.cold_ms,
        "warm_ms": statistics.median(row.runs),
        "ratio_to_aov": ratio,
        "operations": row.operations,
        "ratio_q1": q1,
        "ratio_q3": q3,
        "ratio_iqr": q3 - q1,
        "ratio_se": relative_se(row.ratios),
        "pairs": len(row.ratios),
        "skipped": None,
        "note": row.note,
    }


# -- the rows -----------------------------------------------------------------------------------


def bench_scene(args, shading: str = "phong", preset: str = "physical"):
    from lightcheck import scenes

    return scenes.loads(
        scene_text(args.resolution, args.spp, shading).replace('preset = "physical"', f'preset = "{preset}"'),
        "bench.toml",
    )


def local_rows(args, stage) -> list[Row]:
    from lightcheck import localmodel
    from lightcheck.figures.timing import kernel_operations

    rows = []
    for preset in ("physical", "classic"):
        for shading in ("phong", "gouraud", "flat"):
            renderer = localmodel.Renderer(bench_scene(args, shading, preset), stage=stage)
            cold = timed_ms(renderer.render_tensor)
            _, kernels = kernel_operations(renderer.render_tensor)
            rows.append(
                Row(
                    f"local {preset} {shading}",
                    renderer.render_tensor,
                    cold_ms=cold,
                    operations=sum(k["operation_count"] for k in kernels),
                )
            )
    # the same scene with gltf materials (the microfacet BRDF and its ambient tables)
    renderer = localmodel.Renderer(gltf_scene(bench_scene(args)), stage=stage)
    cold = timed_ms(renderer.render_tensor)
    _, kernels = kernel_operations(renderer.render_tensor)
    rows.append(
        Row(
            "local physical phong, gltf",
            renderer.render_tensor,
            cold_ms=cold,
            operations=sum(k["operation_count"] for k in kernels),
        )
    )
    return rows


def gltf_scene(scene):
    """``scene`` with each material replaced by a gltf one of its colour (roughness 0.4;
    the specular ones half metallic)."""
    from lightcheck import scenes

    data = scene.model_dump(exclude_none=True)
    data["materials"] = {
        name: {
            "model": "gltf",
            "base_color": list(m.kd),
            "roughness": 0.4,
            "metallic": 0.5 if m.has_specular else 0.0,
        }
        for name, m in scene.materials.items()
    }
    return scenes.from_dict(data, "bench-gltf.toml")


def glsl_rows(args) -> tuple[list[Row], dict]:
    """The built-in GLSL shaders (classic preset, each shading), or one skipped row saying why.

    Also returns, per shading, what ``--json``'s ``glsl`` key has held since the GLSL
    renderer came (issue 12): the frame to ``ctx.finish()``, the frame with read-back
    (timed apart, median of ``--repeats``), the supersampling factor and passes.
    """
    from lightcheck.figures.timing import cold_and_warm

    try:
        from lightcheck import glsl
    except ImportError as exc:
        return [Row("glsl classic phong", None, skipped=f"lightcheck.glsl not importable ({exc})")], {}
    try:
        info = glsl.check_context()
    except Exception as exc:  # GlslSetupError: no OpenGL context on this machine
        return [Row("glsl classic phong", None, skipped=f"no OpenGL context: {exc}")], {}
    rows, extra = [], {}
    for shading in ("phong", "gouraud", "flat"):
        renderer = glsl.Renderer(bench_scene(args, shading, "classic"))

        def frame(renderer=renderer):
            renderer.draw()
            renderer.ctx.finish()

        name = f"glsl classic {shading}"
        rows.append(
            Row(
                name,
                frame,
                note=f"{info.get('renderer', 'OpenGL')}: draw + box filter "
                f"({renderer.q}x supersampled) to ctx.finish()",
            )
        )
        _, with_readback = cold_and_warm(renderer.render, args.repeats)
        extra[name] = {
            "warm_with_readback_ms": with_readback.warm_ms,
            "supersampling": renderer.q,
            "passes": renderer.t**2,
        }
    return rows, extra


def numpy_row(args) -> Row:
    """The float64 NumPy model at a smaller size, 1 spp, scaled per sample to the table's size."""
    from benchmarks.numpy_local import NumpyLocal, cast, pinhole_rays
    from lightcheck import scenes
    from lightcheck.localmodel.config import PRESETS
    from lightcheck.scenes import stage as stage_module

    n = args.numpy_resolution
    small = scenes.with_overrides(bench_scene(args), {"camera.resolution": [n, n], "camera.spp": 1})
    stage = stage_module.load(small, 1)
    o, d = pinhole_rays(small.camera, n, n)
    model = NumpyLocal(small, PRESETS["physical"])

    def run():
        model.pixels(cast(stage, o, d))

    samples = args.resolution**2 * args.spp
    return Row(
        "numpy float64 physical phong",
        run,
        scale=samples / (n * n),
        note=f"timed at {n}x{n}, 1 spp (Mitsuba casts, NumPy shades), scaled x"
        f"{samples / (n * n):.0f} per sample",
    )


def reference_rows(args) -> list[Row]:
    """The reference's own integrators on the reference stage at the same spp and sampler."""
    import mitsuba as mi

    from lightcheck import reference

    renderer = reference.Renderer(bench_scene(args), spp=args.spp, sampler="independent")
    rows = []
    for name, spec in (
        ("reference lc_direct", {"type": "lc_direct", "shadows": True}),
        ("mitsuba direct", {"type": "direct"}),
    ):
        integrator = mi.load_dict(spec)
        rows.append(
            Row(
                name,
                lambda integrator=integrator: mi.render(
                    renderer.stage, integrator=integrator, spp=args.spp, seed=0
                ),
                note="shadow rays; "
                + ("every emitter once" if "lc" in name else "MIS, 1 emitter + 1 BSDF sample"),
            )
        )
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=512)
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=20, help="pairs per row, at least")
    parser.add_argument(
        "--target-se",
        type=float,
        default=0.006,
        help="more pairs for a row until its median ratio's relative standard error is below this",
    )
    parser.add_argument(
        "--budget", type=float, default=60.0, help="seconds for those extra pairs, all rows together"
    )
    parser.add_argument("--max-pairs", type=int, default=80, help="pairs per row, at most")
    parser.add_argument("--numpy-resolution", type=int, default=256)
    parser.add_argument("--variant", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    started, load_before = time.perf_counter(), os.getloadavg()[0]

    from lightcheck.runs import session

    session.start(args.variant)
    import mitsuba as mi

    from lightcheck.scenes import stage as stage_module

    stage = stage_module.load(bench_scene(args))
    aov = mi.load_dict({"type": "aov", "aovs": "nn:sh_normal"})
    floor = Row(
        "aov nn:sh_normal",
        lambda: mi.render(stage, integrator=aov, spp=args.spp, seed=0),
        note="visibility only: the floor",
    )
    glsl, glsl_extra = glsl_rows(args)
    rows = local_rows(args, stage) + glsl + [numpy_row(args)] + reference_rows(args)
    measure(floor, rows, args.repeats, args.target_se, args.budget, args.max_pairs)
    load_after = os.getloadavg()[0]

    out = {name: row_dict(row) for name, row in ((r.name, r) for r in [floor] + rows)}
    result = {
        "resolution": args.resolution,
        "spp": args.spp,
        "repeats": args.repeats,
        "variant": mi.variant(),
        "aov_warm_ms": out[floor.name]["warm_ms"],
        "rows": out,
        "method": "interleaved (aov, row) pairs, more for imprecise rows; ratio = median "
        "of per-pair ratios, spread = their interquartile range, ratio_se = the "
        "median's relative standard error",
        "target_se": args.target_se,
        "load_average": [load_before, load_after],
        "seconds": time.perf_counter() - started,
    }
    result["glsl"] = {}
    for name, more in glsl_extra.items():
        row = out[name]
        local = out[name.replace("glsl", "local")]
        result["glsl"][name] = {
            "cold_ms": row["cold_ms"],
            "warm_ms": row["warm_ms"],
            "local_over_glsl": local["warm_ms"] / row["warm_ms"],
            **more,
        }
    print(
        f"{args.resolution}x{args.resolution}, {args.spp} spp, 3 lights + ambient, "
        f"{mi.variant()}; {args.repeats} interleaved pairs per row with aov, more (up to "
        f"{args.max_pairs}, {args.budget:.0f} s in all) where the median's standard error "
        f"is above {100 * args.target_se:.1f}%"
    )
    print(
        f"{'renderer':30s} {'cold ms':>9s} {'warm ms':>10s} {'/ aov':>8s} {'IQR':>15s} "
        f"{'se':>6s} {'pairs':>5s} {'ops':>6s}  note"
    )
    for name, row in out.items():
        if row["skipped"]:
            print(f"{name:30s} {'skipped: ' + row['skipped']}")
            continue
        iqr = f"[{row['ratio_q1']:.2f}, {row['ratio_q3']:.2f}]"
        se = f"{100 * row['ratio_se']:.1f}%"
        print(
            f"{name:30s} {row['cold_ms']:9.1f} {row['warm_ms']:10.1f} "
            f"{row['ratio_to_aov']:8.2f} {iqr:>15s} {se:>6s} {row['pairs']:5d} "
            f"{row['operations'] or '':>6}  {row['note']}"
        )
    print(f"load average {load_before:.1f} before, {load_after:.1f} after; {result['seconds']:.0f} s in all")
    if args.json:
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
