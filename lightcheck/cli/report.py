"""``lightcheck report``: the HTML comparison report of a set of scenes (default: the library)."""

from __future__ import annotations

from lightcheck import scenes

from ..report.shards import Shard
from .options import (
    EXIT_FAIL,
    InputError,
    add_allow_large,
    add_under_test_option,
    check_repeats,
    parse_resolution,
)


def run(args) -> int:
    from ..report import build, merge  # matplotlib and Jinja: only for this command

    resolution = parse_resolution(args.resolution) if args.resolution else None
    check_repeats(args.repeats)
    if args.merge:
        if args.scenes or args.shard:
            raise InputError("--merge takes shard folders only (no SCENE, no --shard)")
        summary = merge(args.merge, args.out)
    else:
        summary = build(
            scenes.scene_files(args.scenes) or None,
            args.out,
            progress=not args.quiet,
            resolution=resolution,
            variant=args.variant,
            repeats=args.repeats,
            use_cache=not args.no_cache,
            renderer=args.under_test,
            shard=Shard.parse(args.shard) if args.shard else None,
            fits=not args.no_fit,
            workers=None,  # the fits and cards in a pool beside the renders (builder.build)
        )
    print(
        f"wrote {summary.index} ({summary.scenes} scenes, {summary.total_ms / 1e3:.1f} s, "
        f"{summary.cache} cache)"
    )
    for title in summary.failed:
        which = summary.failed_renderers.get(title)
        print(f"FAIL  {title}" + (f" ({', '.join(which)})" if which else ""))
    return EXIT_FAIL if summary.failed and args.check else 0


def register(sub):
    p = sub.add_parser("report", help="the HTML comparison report (default: the whole scene library)")
    p.add_argument(
        "scenes",
        nargs="*",
        metavar="SCENE",
        help="scene files, assets (.gltf, .glb, .obj) or folders (every scene *.toml and asset under "
        "them; default: every scenes/*.toml of the library)",
    )
    p.add_argument(
        "--out",
        default="reports/latest",
        help="the report folder, replaced as a whole at the end (default reports/latest)",
    )
    p.add_argument("--resolution", help="render every scene at WIDTHxHEIGHT, e.g. 64x48")
    p.add_argument("--repeats", type=int, default=3, help="warm runs per timing (median)")
    p.add_argument(
        "--no-cache",
        action="store_true",
        help="measure every scene and render every reference again, reading and "
        "writing no cache (default: reuse what is cached)",
    )
    add_under_test_option(
        p,
        "the renderers under test (default: the local model, and GLSL where a "
        "scene has a [glsl] table); glsl: a GLSL column on every card; local: "
        "the local model only (docs/glsl.md)",
    )
    p.add_argument(
        "--no-fit",
        action="store_true",
        help="do not fit the costly rungs' parameters to the reference (no fitted column; docs/fitting.md)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument(
        "--shard",
        metavar="I/N",
        help="measure only shard I of N (a stable split by file name; docs/sharding.md)",
    )
    p.add_argument(
        "--merge",
        nargs="+",
        metavar="DIR",
        help="write one report from shard folders 1..N, without rendering",
    )
    add_allow_large(p)
    p.add_argument(
        "--check",
        action="store_true",
        help="exit 1 if a scene fails its [expect] thresholds with any renderer under "
        "test (default: 0 once written)",
    )
    p.set_defaults(func=run)
    return p
