"""Sub-commands beyond render/check, each registering itself with the parser."""

from __future__ import annotations

import json


def _compare(args) -> int:
    from . import session
    from .cli import EXIT_FAIL, load_scene
    from .compare import compare, summary_lines

    scene = load_scene(args.scene, args)
    session.start(args.variant)
    result = compare(scene, reference_spp=args.spp, use_cache=not args.no_cache)
    if args.out:
        result.write(args.out)
    if args.json:
        print(json.dumps(result.as_dict()))
    else:
        print("\n".join(summary_lines(result)))
        if args.out:
            print(f"wrote      {args.out}/local.exr reference.exr diff.png ssim.png flip.png")
    return 0 if result.passed else EXIT_FAIL


def register_compare(sub, add_scene_options) -> None:
    p = sub.add_parser("compare", help="local model vs reference: metrics, times, thresholds")
    p.add_argument("scene")
    add_scene_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", help="write local.exr, reference.exr, diff.png, ssim.png, flip.png here")
    p.add_argument("--no-cache", action="store_true", help="render the reference even if cached")
    p.set_defaults(func=_compare, renderer="reference")


def _ablate(args) -> int:
    from . import session
    from .ablate import ladder, table_lines
    from .cli import load_scene

    scene = load_scene(args.scene, args)
    session.start(args.variant)
    from lightcheck import reference

    ref, meta = reference.render_cached(scene, args.spp)
    result = ladder(scene, ref, repeats=args.repeats)
    if args.json:
        print(json.dumps(dict(result.as_dict(), reference=meta)))
    else:
        print(f"{scene.title}: reference {meta['integrator']} at {meta['spp']} spp")
        print("\n".join(table_lines(result)))
    return 0


def register_ablate(sub, add_scene_options) -> None:
    p = sub.add_parser("ablate", help="the approximation ladder: each classic approximation alone")
    p.add_argument("scene")
    add_scene_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--repeats", type=int, default=3, help="warm runs per rung (median)")
    p.set_defaults(func=_ablate, renderer="reference")


REGISTER: list = [register_compare, register_ablate]


def _report(args) -> int:
    from pathlib import Path

    from .cli import InputError, _parse_resolution
    from .report import build

    resolution = _parse_resolution(args.resolution) if args.resolution else None
    if args.repeats < 1:
        raise InputError(f"--repeats {args.repeats}: must be >= 1")
    index = build(args.scenes or None, args.out, progress=not args.quiet, resolution=resolution,
                  variant=args.variant, repeats=args.repeats, use_cache=not args.no_cache)
    summary = json.loads((Path(args.out) / "report.json").read_text(encoding="utf-8"))
    failed = summary["summary"]["failed"]
    total_s = summary["timing"]["this_run"]["total_ms"] / 1e3
    print(f"wrote {index} ({summary['summary']['scenes']} scenes, {total_s:.1f} s, "
          f"{summary['timing']['this_run']['cache']} cache)")
    for title in failed:
        print(f"FAIL  {title}")
    if failed and args.check:
        from .cli import EXIT_FAIL

        return EXIT_FAIL
    return 0


def register_report(sub, add_scene_options) -> None:
    p = sub.add_parser("report", help="the HTML comparison report (default: the whole scene library)")
    p.add_argument("scenes", nargs="*", metavar="SCENE",
                   help="scene files (default: every scenes/*.toml of the library)")
    p.add_argument("--out", default="reports/latest",
                   help="the report folder, replaced as a whole at the end (default reports/latest)")
    p.add_argument("--resolution", help="render every scene at WIDTHxHEIGHT, e.g. 64x48")
    p.add_argument("--repeats", type=int, default=3, help="warm runs per timing (median)")
    p.add_argument("--no-cache", action="store_true", help="render the references even if cached")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    from .cli import add_allow_large
    add_allow_large(p)
    p.add_argument("--check", action="store_true",
                   help="exit 1 if a scene fails its [expect] thresholds (default: 0 once written)")
    p.set_defaults(func=_report)


REGISTER.append(register_report)
