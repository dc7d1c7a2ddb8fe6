"""``lightcheck ablate``: the approximation ladder of one scene."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

from ..runs import session
from ..runs.ablate import scene_ladder
from ..runs.ablate import table_lines as ladder_table
from ..runs.compare import scene_reference
from ..store import storage
from ..store.result import json_safe
from .options import add_scene_command, check_repeats, load_scene, progress


def table_lines(lad) -> list[str]:
    """The ladder's table (:func:`lightcheck.ablate.table_lines`: per rung its figures and its
    cost against the base rung, dSSIM = base - rung, dFLIP = rung - base, positive is worse),
    then what each rung switches on and what it drops, in words."""
    lines = ladder_table(lad)
    for title, part in (("approximations", lad), ("mistakes", lad.mistakes)):
        if part is None:
            continue
        lines.append(f"-- the {title}' rungs: what each switches on, and what it drops")
        for r in part.rungs:
            lines.append(r.name)
            for label, text in (("what", r.what), ("drops", r.drops)):
                if text:
                    lines += textwrap.wrap(
                        f"{label}: {text}", width=96, initial_indent="    ", subsequent_indent="      "
                    )
    return lines


def rung_file(index: int, name: str) -> str:
    """``03-classic-specular``: the stem of a rung's images under ``--out``."""
    return f"{index:02d}-{storage.safe_name(name.replace(' ', '-').replace('+', 'plus'))}"


def write_rungs(out: Path, lad, ref) -> list[Path]:
    """Each rung's render under ``out`` (``NN-<rung>.exr`` linear, ``.png`` sRGB; the mistakes'
    ladder as ``mistakes-NN-<rung>``), and the reference; returns the files."""
    written = [
        storage.write_image(out / "reference.exr", ref),
        storage.write_image(out / "reference.png", ref),
    ]
    for prefix, part in (("", lad), ("mistakes-", lad.mistakes)):
        for i, rung in enumerate(part.rungs if part is not None else []):
            stem = prefix + rung_file(i, rung.name)
            written += [
                storage.write_image(out / f"{stem}.exr", rung.image),
                storage.write_image(out / f"{stem}.png", rung.image),
            ]
    return written


def run(args) -> int:
    check_repeats(args.repeats)
    scene = load_scene(args.scene, args)
    session.start(args.variant)
    with progress(args, "ablate", unit="step") as bar:  # the reference, then one step per rung
        bar.set_postfix_str("reference")
        ref, meta = scene_reference(scene, args.spp, use_cache=not args.no_cache)
        bar.update(1)
        bar.set_postfix_str("rungs")
        result = scene_ladder(
            scene,
            ref,
            meta,
            repeats=args.repeats,
            use_cache=not args.no_cache,
            progress=lambda: bar.update(1),
        )
    written = []
    if args.out:
        with storage.output_set(args.out) as out:  # all of them, or none (a full disk)
            written = write_rungs(out, result, ref)
    if args.json:
        print(json.dumps(json_safe(dict(result.as_dict(), reference=meta))))
    else:
        print(f"{scene.title}: reference {meta['integrator']} at {meta['spp']} spp")
        print("\n".join(table_lines(result)))
        if written:
            print(f"wrote {len(written)} images to {args.out}/ (NN-<rung>.exr/.png, reference)")
    return 0


def register(sub):
    p = add_scene_command(sub, "ablate", "the approximation ladder: each classic approximation alone")
    p.add_argument(
        "--out", help="write each rung's render (NN-<rung>.exr, .png) and the reference into this folder"
    )
    p.add_argument("--repeats", type=int, default=3, help="warm runs per rung (median)")
    p.add_argument(
        "--no-cache",
        action="store_true",
        help="render the reference and the leftover's figures even if cached",
    )
    p.set_defaults(func=run, renderer="reference")
    return p
