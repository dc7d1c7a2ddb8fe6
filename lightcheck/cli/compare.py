"""``lightcheck compare``: the local model (or GLSL, ``--renderer glsl``) against the reference."""

from __future__ import annotations

import json
from pathlib import Path

from .. import renderers, session, storage
from ..compare import UNDER_TEST, compare, summary_lines
from ..result import json_safe
from .options import EXIT_FAIL, add_scene_argument, add_scene_options, load_scene, progress

#: What ``--out`` holds: the artefacts, and both renders as display PNGs (sRGB, clipped).
OUT_FILES = storage.ARTEFACTS + ("local.png", "reference.png")


def run(args) -> int:
    scene = load_scene(args.scene, args)
    renderers.check_setup(args.under_test)
    session.start(args.variant)
    with progress(args, "compare", total=3) as bar:
        started = []

        def stage(name):  # a stage starts: the one before it is done
            if started:
                bar.update(1)
            started.append(name)
            bar.set_postfix_str(name)

        result = compare(scene, reference_spp=args.spp, use_cache=not args.no_cache,
                         name=args.scene, scene_path=args.scene, renderer=args.under_test,
                         progress=stage)
        bar.update(1)
    if args.out:
        out = Path(args.out)
        storage.write_artefacts(out, result, record=False)
        storage.write_image(out / "local.png", result.local)
        storage.write_image(out / "reference.png", result.reference)
    diagnosis = None
    if args.diagnose and not result.passed:  # which parameters the image looks like it used
        from ..fit import diagnose
        diagnosis = diagnose(scene, result.local)
    if args.json:
        d = result.as_dict()
        if diagnosis is not None:
            d["diagnosis"] = {"lines": list(diagnosis.lines), "parameters": diagnosis.fit.parameters}
        print(json.dumps(json_safe(d)))
    else:
        print("\n".join(summary_lines(result)))
        if diagnosis is not None:
            print("diagnosis (the local model's materials fitted to the image under test):")
            print("\n".join(f"  {line}" for line in diagnosis.lines))
        if args.out:
            print(f"wrote      {args.out}/{' '.join(OUT_FILES)}")
    return 0 if result.passed else EXIT_FAIL


def register(sub):
    p = sub.add_parser("compare", help="local model vs reference: metrics, times, thresholds")
    add_scene_argument(p)
    p.add_argument("--renderer", dest="under_test", choices=UNDER_TEST, default="local",
                   help="the renderer under test: the local model, or GLSL on OpenGL (the "
                        "scene's [glsl] shaders, else the built-in ones); --spp stays the reference's")
    add_scene_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object (and no progress)")
    p.add_argument("--out", help="write " + ", ".join(OUT_FILES) + " into this folder")
    p.add_argument("--no-cache", action="store_true", help="render the reference even if cached")
    p.add_argument("--diagnose", action="store_true",
                   help="when a threshold fails, fit the local model's materials to the image "
                        "under test and say which parameters it looks like it used")
    p.set_defaults(func=run, renderer="reference")
    return p
