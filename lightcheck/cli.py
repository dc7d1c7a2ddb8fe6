"""The ``lightcheck`` command line.

Exit codes: 0 success, 1 a threshold failed, 2 bad input (one line on
stderr: file, key, reason), 3 the machine cannot run the renderer (one line
saying how to fix it).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from lightcheck import scenes
from lightcheck.scenes.runtime import RuntimeSetupError

EXIT_FAIL, EXIT_INPUT, EXIT_SETUP = 1, 2, 3


class InputError(Exception):
    """Bad user input; the message is the one line to print."""


# -- scene options shared by the commands ---------------------------------------

def _add_scene_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", choices=scenes.schema.PRESET_NAMES,
                   help="render the local model with this preset (replaces the file's [local])")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. local.shading=gouraud (repeatable)")
    p.add_argument("--spp", type=int, help="samples per pixel (camera.spp / reference spp)")
    p.add_argument("--resolution", help="WIDTHxHEIGHT, e.g. 256x144")


def _parse_resolution(text: str) -> list[int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--resolution {text}: expected WIDTHxHEIGHT, e.g. 256x144") from None
    if w < 1 or h < 1:
        raise InputError(f"--resolution {text}: width and height must be >= 1")
    return [w, h]


def load_scene(path: str, args) -> scenes.Scene:
    """Load a scene file and apply --preset, --set and --resolution (validated again)."""
    scene = scenes.load(path)
    overrides: dict[str, object] = {}
    if getattr(args, "preset", None):
        scene = scene.model_copy(update={"local": scenes.schema.Local(preset=args.preset)})
    for assignment in getattr(args, "overrides", []):
        key, value = scenes.parse_override(assignment)
        overrides[key] = value
    if getattr(args, "resolution", None):
        overrides["camera.resolution"] = _parse_resolution(args.resolution)
    if getattr(args, "spp", None) is not None and getattr(args, "renderer", "local") == "local":
        if args.spp < 1:
            raise InputError(f"--spp {args.spp}: must be >= 1")
        overrides["camera.spp"] = args.spp
    if overrides:
        scene = scenes.with_overrides(scene, overrides, name=f"{Path(path).name} (--set)")
    return scene


# -- commands --------------------------------------------------------------------

def cmd_check(args) -> int:
    bad = 0
    for path in args.scenes:
        try:
            scene = scenes.load(path)
        except scenes.SceneError as exc:
            print(exc, file=sys.stderr)
            bad += 1
            continue
        for name, material in scene.materials.items():
            if material.albedo_exceeds_one:  # allowed, rendered as given, but not energy-conserving
                total = max(d + s for d, s in zip(material.kd, material.ks))
                print(f"{Path(path).name}: materials.{name}: warning: kd + ks = {total:g} > 1, "
                      "the surface can reflect more light than it receives")
    if not bad:
        print(f"{len(args.scenes)} scene file(s) OK")
    return EXIT_INPUT if bad else 0


def cmd_render(args) -> int:
    from . import session

    if args.out is not None and Path(args.out).suffix.lower() not in (".exr", ".png"):
        raise InputError(f"--out {args.out}: must end in .exr or .png")
    scene = load_scene(args.scene, args)
    session.start(args.variant)
    from . import render as render_module

    result = render_module.render(scene, args.renderer, spp=args.spp, stats=args.stats,
                                  repeats=args.repeats)
    if args.out:
        from .images import write_image

        write_image(args.out, result.image)
    if args.stats:
        print(json.dumps(result.stats, indent=None))
    elif args.out:
        print(f"wrote {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lightcheck",
        description="What the classic local lighting model costs, measured against Mitsuba 3.")
    parser.add_argument("--variant", default=None,
                        help="Mitsuba variant (default llvm_ad_rgb; cuda_ad_rgb on a GPU)")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("check", help="validate scene files (one line per bad file)")
    p.add_argument("scenes", nargs="+")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("render", help="render a scene with the local model or the reference")
    p.add_argument("scene")
    p.add_argument("--renderer", choices=["local", "reference"], default="local")
    _add_scene_options(p)
    p.add_argument("--out", help="output image, .exr (linear) or .png (sRGB, clipped)")
    p.add_argument("--stats", action="store_true",
                   help="print one JSON object: cold/warm ms, kernel operations, resolution, spp")
    p.add_argument("--repeats", type=int, default=5, help="warm runs for --stats (median)")
    p.set_defaults(func=cmd_render)

    for extra in _extra_commands():
        extra(sub, _add_scene_options)
    return parser


def _extra_commands():
    """Commands that live in their own modules (compare, ablate, report)."""
    from . import commands

    return commands.REGISTER


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (scenes.SceneError, InputError, ValueError) as exc:
        print(f"lightcheck: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except RuntimeSetupError as exc:
        print(f"lightcheck: {exc}", file=sys.stderr)
        return EXIT_SETUP
    except KeyboardInterrupt:
        print("lightcheck: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
