"""``lightcheck report``: the HTML comparison report of a set of scenes (default: the library)."""

from __future__ import annotations

from ..report import build
from .options import EXIT_FAIL, add_allow_large, parse_resolution, positive


def run(args) -> int:
    resolution = parse_resolution(args.resolution) if args.resolution else None
    positive(args.repeats, "--repeats")
    summary = build(args.scenes or None, args.out, progress=not args.quiet, resolution=resolution,
                    variant=args.variant, repeats=args.repeats, use_cache=not args.no_cache)
    print(f"wrote {summary.index} ({summary.scenes} scenes, {summary.total_ms / 1e3:.1f} s, "
          f"{summary.cache} cache)")
    for title in summary.failed:
        print(f"FAIL  {title}")
    return EXIT_FAIL if summary.failed and args.check else 0


def register(sub) -> None:
    p = sub.add_parser("report", help="the HTML comparison report (default: the whole scene library)")
    p.add_argument("scenes", nargs="*", metavar="SCENE",
                   help="scene files (default: every scenes/*.toml of the library)")
    p.add_argument("--out", default="reports/latest",
                   help="the report folder, replaced as a whole at the end (default reports/latest)")
    p.add_argument("--resolution", help="render every scene at WIDTHxHEIGHT, e.g. 64x48")
    p.add_argument("--repeats", type=int, default=3, help="warm runs per timing (median)")
    p.add_argument("--no-cache", action="store_true", help="render the references even if cached")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_allow_large(p)
    p.add_argument("--check", action="store_true",
                   help="exit 1 if a scene fails its [expect] thresholds (default: 0 once written)")
    p.set_defaults(func=run)
