"""Benchmark: the local model's warm render against Mitsuba finding the visible surfaces.

At 512x512, 16 spp, Phong shading and 3 lights (directional, point, spot) on
a scene of pawns and spheres, it times (same scene, same spp, same process)

- the local model (``physical`` and ``classic`` presets, each shading mode),
- Mitsuba's ``aov`` integrator with ``nn:sh_normal`` (visibility only),

and prints cold times, warm medians and the ratio local / aov. The design
target is a ratio <= 1.25 for Phong shading. Run: ``make bench`` or
``python benchmarks/bench_local.py [--resolution 512] [--spp 16] [--repeats 9]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

SCENE = """
title = "benchmark: pawns and spheres under three lights"
[camera]
eye = [0.0, 3.0, 7.0]
target = [0.0, 0.8, 0.0]
fov = 40.0
resolution = [{res}, {res}]
spp = {spp}
[ambient]
color = [0.03, 0.03, 0.03]
[materials.ivory]
kd = [0.7, 0.65, 0.55]
ks = [0.3, 0.3, 0.3]
shininess = 40.0
[materials.board]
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
    return SCENE.format(res=res, spp=spp, shading=shading, objects="".join(objects))


def glsl_rows(args, local_rows: dict) -> dict:
    """The built-in GLSL shaders (lightcheck.glsl, OpenGL) on the same scene and spp: warm
    frame = draw + box filter, timed to ``ctx.finish()`` (no read-back), for each shading
    of the classic preset; with the local model's time as a ratio to it."""
    from lightcheck import glsl, scenes
    from lightcheck.timing import cold_and_warm

    info = glsl.check_context()
    rows = {}
    for shading in ("phong", "gouraud", "flat"):
        scene = scenes.loads(scene_text(args.resolution, args.spp, shading)
                             .replace('preset = "physical"', 'preset = "classic"'))
        renderer = glsl.Renderer(scene)

        def frame():
            renderer.draw()
            renderer.ctx.finish()
        _, t = cold_and_warm(frame, args.repeats)
        _, t_read = cold_and_warm(renderer.render, args.repeats)
        local = local_rows[f"local classic {shading}"][0]
        rows[f"glsl classic {shading}"] = {
            "cold_ms": t.cold_ms, "warm_ms": t.warm_ms, "warm_with_readback_ms": t_read.warm_ms,
            "local_over_glsl": local.warm_ms / t.warm_ms,
            "supersampling": renderer.q, "passes": renderer.t ** 2}
    print(f"GLSL on {info['renderer']} ({info['version']}), {args.spp} spp as a "
          f"{rows['glsl classic phong']['supersampling']}x supersampled frame, to ctx.finish()")
    print(f"{'renderer':28s} {'cold ms':>9s} {'warm ms':>9s} {'+read ms':>9s} {'local/glsl':>10s}")
    for name, row in rows.items():
        print(f"{name:28s} {row['cold_ms']:9.1f} {row['warm_ms']:9.1f} "
              f"{row['warm_with_readback_ms']:9.1f} {row['local_over_glsl']:10.2f}")
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=512)
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--variant", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from lightcheck import session
    session.start(args.variant)
    import mitsuba as mi

    from lightcheck import localmodel
    from lightcheck import scenes
    from lightcheck.timing import cold_and_warm, kernel_operations
    from lightcheck.scenes import stage as stage_module

    rows = {}
    base = scenes.loads(scene_text(args.resolution, args.spp, "phong"), "bench.toml")
    stage = stage_module.load(base)
    aov = mi.load_dict({"type": "aov", "aovs": "nn:sh_normal"})
    _, t_aov = cold_and_warm(lambda: mi.render(stage, integrator=aov, spp=args.spp, seed=0),
                             args.repeats)
    rows["aov nn:sh_normal"] = t_aov
    for preset in ("physical", "classic"):
        for shading in ("phong", "gouraud", "flat"):
            scene = scenes.loads(scene_text(args.resolution, args.spp, shading)
                                 .replace('preset = "physical"', f'preset = "{preset}"'))
            renderer = localmodel.Renderer(scene, stage=stage)
            _, t = cold_and_warm(renderer.render_tensor, args.repeats)
            _, kernels = kernel_operations(renderer.render_tensor)
            rows[f"local {preset} {shading}"] = (t, sum(k["operation_count"] for k in kernels))

    result = {"resolution": args.resolution, "spp": args.spp, "repeats": args.repeats,
              "variant": mi.variant(), "aov_warm_ms": t_aov.warm_ms, "rows": {}}
    print(f"{args.resolution}x{args.resolution}, {args.spp} spp, 3 lights, {mi.variant()}, "
          f"median of {args.repeats} warm runs")
    print(f"{'renderer':28s} {'cold ms':>9s} {'warm ms':>9s} {'/ aov':>7s} {'ops':>6s}")
    for name, value in rows.items():
        t, ops = (value, "") if name.startswith("aov") else value
        ratio = t.warm_ms / t_aov.warm_ms
        print(f"{name:28s} {t.cold_ms:9.1f} {t.warm_ms:9.1f} {ratio:7.2f} {ops!s:>6s}")
        result["rows"][name] = {"cold_ms": t.cold_ms, "warm_ms": t.warm_ms, "ratio_to_aov": ratio,
                                "operations": ops or None}
    result["glsl"] = glsl_rows(args, rows)
    if args.json:
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
