"""``lightcheck compare``: every renderer a scene puts under test against the reference.

The local model, and GLSL where the scene has a ``[glsl]`` table
(:func:`lightcheck.renderers.gated`); ``--renderer NAME`` checks that one only.
Several scenes are compared in turn, every file loaded first (a bad one refuses the run before
anything renders); the exit code is 1 if any renderer of any scene fails its checks.
``--json``: one object per scene and renderer, one per line. ``--out DIR``: the artefacts and
``case.json`` (the ``--json`` object) in ``DIR`` (the first renderer's; the others' in
``DIR/NAME/``), or in ``DIR/<scene name>/`` each when there are several scenes.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..runs import renderers, session
from ..runs.compare import compare_gated, summary_lines
from ..store import storage
from ..store.result import json_safe
from .options import EXIT_FAIL, InputError, add_scene_options, add_under_test_option, load_scene, progress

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
        raise InputError(
            f"--out {out}: two scenes would share the folder {twice[0]}/; compare them in separate runs"
        )
    return [Path(out) / n for n in names]


def _one(path: str, scene, args, out: Path | None) -> bool:
    names = renderers.gated(scene, args.under_test)
    with progress(args, f"compare {Path(path).name}", total=3 * len(names)) as bar:
        started = []

        def stage(name):  # a stage starts: the one before it is done
            if started:
                bar.update(1)
            started.append(name)
            bar.set_postfix_str(name)

        results = compare_gated(
            scene,
            args.under_test,
            reference_spp=args.spp,
            use_cache=not args.no_cache,
            name=path,
            scene_path=path,
            progress=stage,
        )
        bar.update(1)
    diagnoses = [_diagnosis(scene, r) if args.diagnose and not r.passed else None for r in results]
    records = [json.dumps(json_safe(_with_diagnosis(r.as_dict(), d))) for r, d in zip(results, diagnoses)]
    if out is not None:
        with storage.output_set(out) as tmp:  # all of them, or none (a full disk)
            for result, record in zip(results, records):  # the first renderer's in out, others' in out/NAME
                folder = tmp if result is results[0] else tmp / result.local_info.renderer
                storage.write_artefacts(folder, result, record=False)
                storage.write_image(folder / "local.png", result.local)
                storage.write_image(folder / "reference.png", result.reference)
                storage.write_text(folder / storage.RECORD, record + "\n")  # what --json prints
    if args.json:
        for record in records:  # one object per renderer under test, one per line
            print(record, flush=True)
    else:
        if len(args.scenes) > 1:
            print(f"== {path}")
        for i, result in enumerate(results):
            if i:
                print()
            print("\n".join(summary_lines(result)))
            if diagnoses[i] is not None:
                print("diagnosis (the local model's materials fitted to the image under test):")
                print("\n".join(f"  {line}" for line in diagnoses[i].lines))
        if out is not None:
            extra = "".join(
                f" (and {out}/{r.local_info.renderer}/ for {r.local_info.renderer})" for r in results[1:]
            )
            print(f"wrote      {out}/{' '.join(OUT_FILES)}{extra}")
    return all(r.passed for r in results)


def _diagnosis(scene, result):
    """Which material parameters the failing image looks like it used (:func:`fit.diagnose`)."""
    from ..runs.fit import diagnose

    return diagnose(scene, result.local)


def _with_diagnosis(record: dict, diagnosis) -> dict:
    if diagnosis is not None:
        record["diagnosis"] = {"lines": list(diagnosis.lines), "parameters": diagnosis.fit.parameters}
    return record


def run(args) -> int:
    paths = list(args.scenes)
    loaded = [load_scene(path, args) for path in paths]  # every file before anything renders
    outs = _out_dirs(paths, args.out)
    for name in sorted({n for scene in loaded for n in renderers.gated(scene, args.under_test)}):
        renderers.check_setup(name)
    session.start(args.variant)
    passed = [_one(path, scene, args, out) for path, scene, out in zip(paths, loaded, outs)]
    return 0 if all(passed) else EXIT_FAIL


def register(sub):
    p = sub.add_parser("compare", help="local model vs reference: metrics, times, thresholds")
    p.add_argument(
        "scenes",
        nargs="+",
        metavar="SCENE",
        help="scene files (TOML, docs/scene-format.md); each is compared in turn",
    )
    add_under_test_option(
        p,
        "check this renderer only (default: the local model, and GLSL on "
        "OpenGL where the scene has a [glsl] table; glsl: the scene's [glsl] "
        "shaders, else the built-in ones); --spp stays the reference's",
    )
    add_scene_options(p)
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object per scene and renderer checked, one per line (and no progress)",
    )
    p.add_argument(
        "--out",
        help="write " + ", ".join(OUT_FILES) + " (the --json object) into "
        "this folder; with several scenes into a folder per scene",
    )
    p.add_argument("--no-cache", action="store_true", help="render the reference even if cached")
    p.add_argument(
        "--diagnose",
        action="store_true",
        help="when a threshold fails, fit the local model's materials to the image "
        "under test and say which parameters it looks like it used",
    )
    p.set_defaults(func=run, renderer="reference")
    return p
