"""``lightcheck compare``: the local model (or GLSL, ``--renderer glsl``) against the reference."""

from __future__ import annotations

import json

from .. import renderers, session, storage
from ..compare import UNDER_TEST, compare, summary_lines
from ..result import json_safe
from .options import EXIT_FAIL, add_scene_options, load_scene


def run(args) -> int:
    scene = load_scene(args.scene, args)
    renderers.check_setup(args.under_test)
    session.start(args.variant)
    result = compare(scene, reference_spp=args.spp, use_cache=not args.no_cache,
                     name=args.scene, scene_path=args.scene, renderer=args.under_test)
    if args.out:
        storage.write_artefacts(args.out, result, record=False)
    if args.json:
        print(json.dumps(json_safe(result.as_dict())))
    else:
        print("\n".join(summary_lines(result)))
        if args.out:
            print(f"wrote      {args.out}/{' '.join(storage.ARTEFACTS)}")
    return 0 if result.passed else EXIT_FAIL


def register(sub) -> None:
    p = sub.add_parser("compare", help="local model vs reference: metrics, times, thresholds")
    p.add_argument("scene")
    p.add_argument("--renderer", dest="under_test", choices=UNDER_TEST, default="local",
                   help="the renderer under test: the local model, or GLSL on OpenGL (the "
                        "scene's [glsl] shaders, else the built-in ones); --spp stays the reference's")
    add_scene_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", help="write local.exr, reference.exr, diff.png, ssim.png, flip.png here")
    p.add_argument("--no-cache", action="store_true", help="render the reference even if cached")
    p.set_defaults(func=run, renderer="reference")
