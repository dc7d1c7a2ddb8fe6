"""``lightcheck render``: one scene with one renderer, to an image and/or its statistics."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..runs import renderers, session
from ..store import storage
from .options import (
    EXIT_FAIL,
    InputError,
    add_renderer_option,
    add_scene_argument,
    add_scene_options,
    check_out_file,
    check_repeats,
    load_scene,
)


def run(args) -> int:
    check_repeats(args.repeats)
    if args.out is not None and Path(args.out).suffix.lower() not in (".exr", ".png"):
        raise InputError(f"--out {args.out}: must end in .exr or .png")
    if args.out is not None:
        check_out_file(args.out)
    scene = load_scene(args.scene, args)
    renderers.check_setup(args.renderer)
    session.start(args.variant)
    result = renderers.render(scene, args.renderer, spp=args.spp, stats=args.stats, repeats=args.repeats)
    bad = int(np.count_nonzero(~np.isfinite(result.image).all(axis=-1)))
    if bad:  # compare refuses such an image; render says so (docs/limits.md)
        h, w = result.image.shape[:2]
        where = f"{args.scene}: {args.renderer} rendered"
        if not args.allow_nonfinite:
            print(
                f"lightcheck: {where} {bad} of {w * h} pixels that are not finite (NaN or inf); "
                "nothing written (--allow-nonfinite writes it anyway)",
                file=sys.stderr,
            )
            return EXIT_FAIL
        print(
            f"lightcheck: warning: {where} {bad} of {w * h} pixels that are not finite (NaN or inf)",
            file=sys.stderr,
        )
    if args.out:
        storage.write_image(args.out, result.image)
    if args.stats:
        print(json.dumps(result.stats, indent=None))
    elif args.out:
        print(f"wrote {args.out}")
    else:
        h, w = result.image.shape[:2]
        print(
            f"lightcheck: rendered {w}x{h} with {args.renderer}; nothing written "
            "(--out FILE.exr or .png writes the image, --stats prints its figures)",
            file=sys.stderr,
        )
    return 0


def register(sub):
    p = sub.add_parser("render", help="render a scene with the local model or the reference")
    add_scene_argument(p)
    add_renderer_option(p)
    add_scene_options(p)
    p.add_argument("--out", help="output image, .exr (linear) or .png (sRGB, clipped)")
    p.add_argument(
        "--allow-nonfinite",
        action="store_true",
        help="write (and exit 0 for) an image with NaN or inf pixels; without it such "
        "an image is one line on stderr, nothing written, exit 1",
    )
    p.add_argument(
        "--stats",
        action="store_true",
        help="print one JSON object: cold/warm ms, kernel operations, resolution, spp",
    )
    p.add_argument("--repeats", type=int, default=5, help="warm runs for --stats (median)")
    p.set_defaults(func=run)
    return p
