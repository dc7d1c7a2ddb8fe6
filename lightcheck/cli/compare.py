"""``lightcheck compare``: the local model (or GLSL, ``--renderer glsl``) against the reference.

Several scenes are compared in turn, every file loaded first (a bad one refuses the run before
anything renders); the exit code is 1 if any fails. ``--json``: one object per scene per line.
``--out DIR``: the artefacts and ``case.json`` (the ``--json`` object) in ``DIR``, or in
``DIR/<scene name>/`` each when there are several scenes.
"""

from __future__ import annotations

import json
from pathlib import Path

from .. import renderers, session, storage
from ..compare import UNDER_TEST, compare, summary_lines
from ..result import json_safe
from .options import EXIT_FAIL, InputError, add_scene_options, load_scene, progress

#: What ``--out`` holds: the artefacts, and both renders as display PNGs (sRGB, clipped).
OUT_FILES = storage.ARTEFACTS + ("local.png", "reference.png", storage.RECORD)


def _out_dirs(paths: list[str], out: str | None) -> list[Path | None]:
    """``--out DIR`` for one scene; ``DIR/<scene name>/`` each for several (names must differ)."""
    if not out:
        return [None] * len(paths)
    if len(paths) == 1:
        return [Path(out)]
    names = [storage.safe_name(Path(p).stem) for p in paths]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"--out {out}: two scenes would share the folder {twice[0]}/; "
                         "compare them in separate runs")
    return [Path(out) / n for n in names]


def _one(path: str, scene, args, out: Path | None) -> bool:
    with progress(args, f"compare {Path(path).name}", total=3) as bar:
        started = []

        def stage(name):  # a stage starts: the one before it is done
            if started:
                bar.update(1)
            started.append(name)
            bar.set_postfix_str(name)

        result = compare(scene, reference_spp=args.spp, use_cache=not args.no_cache,
                         name=path, scene_path=path, renderer=args.under_test,
                         progress=stage)
        bar.update(1)
    record = json.dumps(json_safe(result.as_dict()))
    if out is not None:
        storage.write_artefacts(out, result, record=False)
        storage.write_image(out / "local.png", result.local)
        storage.write_image(out / "reference.png", result.reference)
        storage.write_text(out / storage.RECORD, record + "\n")  # what --json prints
    if args.json:
        print(record, flush=True)
    else:
        if len(args.scenes) > 1:
            print(f"== {path}")
        print("\n".join(summary_lines(result)))
        if out is not None:
            print(f"wrote      {out}/{' '.join(OUT_FILES)}")
    return result.passed


def run(args) -> int:
    paths = list(args.scenes)
    loaded = [load_scene(path, args) for path in paths]  # every file before anything renders
    outs = _out_dirs(paths, args.out)
    renderers.check_setup(args.under_test)
    session.start(args.variant)
    passed = [_one(path, scene, args, out) for path, scene, out in zip(paths, loaded, outs)]
    return 0 if all(passed) else EXIT_FAIL


def register(sub):
    p = sub.add_parser("compare", help="local model vs reference: metrics, times, thresholds")
    p.add_argument("scenes", nargs="+", metavar="SCENE",
                   help="scene files (TOML, docs/scene-format.md); each is compared in turn")
    p.add_argument("--renderer", dest="under_test", choices=UNDER_TEST, default="local",
                   help="the renderer under test: the local model, or GLSL on OpenGL (the "
                        "scene's [glsl] shaders, else the built-in ones); --spp stays the reference's")
    add_scene_options(p)
    p.add_argument("--json", action="store_true",
                   help="print one JSON object per scene, one per line (and no progress)")
    p.add_argument("--out", help="write " + ", ".join(OUT_FILES) + " (the --json object) into "
                                 "this folder; with several scenes into a folder per scene")
    p.add_argument("--no-cache", action="store_true", help="render the reference even if cached")
    p.set_defaults(func=run, renderer="reference")
    return p
