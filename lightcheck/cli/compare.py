"""``lightcheck compare``: every renderer a scene puts under test against the reference.

The local model, and GLSL where the scene has a ``[glsl]`` table
(:func:`lightcheck.renderers.gated`); ``--renderer NAME`` checks that one only.
The exit code is 1 if any of them fails its checks.
"""

from __future__ import annotations

import json
from pathlib import Path

from .. import renderers, session, storage
from ..compare import compare_gated, summary_lines
from ..result import json_safe
from .options import EXIT_FAIL, add_scene_argument, add_scene_options, load_scene, progress

#: What ``--out`` holds: the artefacts, and both renders as display PNGs (sRGB, clipped).
OUT_FILES = storage.ARTEFACTS + ("local.png", "reference.png")


def run(args) -> int:
    scene = load_scene(args.scene, args)
    names = renderers.gated(scene, args.under_test)
    for name in names:
        renderers.check_setup(name)
    session.start(args.variant)
    with progress(args, "compare", total=3 * len(names)) as bar:
        started = []

        def stage(name):  # a stage starts: the one before it is done
            if started:
                bar.update(1)
            started.append(name)
            bar.set_postfix_str(name)

        results = compare_gated(scene, args.under_test, reference_spp=args.spp,
                                use_cache=not args.no_cache, name=args.scene,
                                scene_path=args.scene, progress=stage)
        bar.update(1)
    if args.out:
        for result in results:  # the first renderer's files in --out, the others' in --out/NAME
            first = result is results[0]
            out = Path(args.out) if first else Path(args.out) / result.local_info.renderer
            storage.write_artefacts(out, result, record=False)
            storage.write_image(out / "local.png", result.local)
            storage.write_image(out / "reference.png", result.reference)
    if args.json:
        for result in results:  # one object per renderer under test, one per line
            print(json.dumps(json_safe(result.as_dict())))
    else:
        for i, result in enumerate(results):
            if i:
                print()
            print("\n".join(summary_lines(result)))
        if args.out:
            extra = "".join(f" (and {args.out}/{r.local_info.renderer}/ for {r.local_info.renderer})"
                            for r in results[1:])
            print(f"wrote      {args.out}/{' '.join(OUT_FILES)}{extra}")
    return 0 if all(r.passed for r in results) else EXIT_FAIL


def register(sub):
    p = sub.add_parser("compare", help="local model vs reference: metrics, times, thresholds")
    add_scene_argument(p)
    p.add_argument("--renderer", dest="under_test", choices=renderers.under_test_names(),
                   default=None,
                   help="check this renderer only (default: the local model, and GLSL on "
                        "OpenGL where the scene has a [glsl] table; glsl: the scene's [glsl] "
                        "shaders, else the built-in ones); --spp stays the reference's")
    add_scene_options(p)
    p.add_argument("--json", action="store_true",
                   help="print one JSON object per renderer checked, one per line (and no progress)")
    p.add_argument("--out", help="write " + ", ".join(OUT_FILES) + " into this folder")
    p.add_argument("--no-cache", action="store_true", help="render the reference even if cached")
    p.set_defaults(func=run, renderer="reference")
    return p
