"""``lightcheck ablate``: the approximation ladder of one scene."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

from lightcheck import reference

from .. import session, storage
from ..ablate import ladder
from ..result import json_safe
from .options import add_scene_argument, add_scene_options, load_scene, progress


def table_lines(lad) -> list[str]:
    """The ladder as a text table: per rung its figures, its cost against the physical rung
    (dSSIM = physical - rung, dFLIP = rung - physical: positive is worse), and below each row
    what the rung switches on and what it drops."""
    base = lad.physical.metrics
    lines = [f"{'rung':26s} {'SSIM':>7s} {'FLIP':>7s} {'relMSE':>9s} {'energy':>7s} "
             f"{'dSSIM':>7s} {'dFLIP':>7s} {'warm ms':>8s}"]
    for r in lad.rungs:
        m = r.metrics
        lines.append(f"{r.name:26s} {m.ssim:7.4f} {m.flip:7.4f} {m.relmse:9.3g} "
                     f"{m.energy_ratio:7.3f} {base.ssim - m.ssim:+7.4f} {m.flip - base.flip:+7.4f} "
                     f"{r.warm_ms:8.2f}")
        for label, text in (("what", r.what), ("drops", r.drops)):
            if text:
                lines += textwrap.wrap(f"{label}: {text}", width=96, initial_indent="    ",
                                       subsequent_indent="      ")
    for name, why in lad.left_out:
        lines.append(f"(left out: {name}: {why})")
    return lines


def rung_file(index: int, name: str) -> str:
    """``03-classic-specular``: the stem of a rung's images under ``--out``."""
    return f"{index:02d}-{storage.safe_name(name.replace(' ', '-').replace('+', 'plus'))}"


def write_rungs(out: Path, lad, ref) -> list[Path]:
    """Each rung's render under ``out`` (``NN-<rung>.exr`` linear, ``.png`` sRGB), and the
    reference; returns the files."""
    written = [storage.write_image(out / "reference.exr", ref),
               storage.write_image(out / "reference.png", ref)]
    for i, rung in enumerate(lad.rungs):
        stem = rung_file(i, rung.name)
        written += [storage.write_image(out / f"{stem}.exr", rung.image),
                    storage.write_image(out / f"{stem}.png", rung.image)]
    return written


def run(args) -> int:
    scene = load_scene(args.scene, args)
    session.start(args.variant)
    with progress(args, "ablate", unit="step") as bar:  # the reference, then one step per rung
        bar.set_postfix_str("reference")
        ref, meta = reference.render_cached(scene, args.spp)
        bar.update(1)
        bar.set_postfix_str("rungs")
        result = ladder(scene, ref, repeats=args.repeats, progress=lambda: bar.update(1))
    written = write_rungs(Path(args.out), result, ref) if args.out else []
    if args.json:
        print(json.dumps(json_safe(dict(result.as_dict(), reference=meta))))
    else:
        print(f"{scene.title}: reference {meta['integrator']} at {meta['spp']} spp")
        print("\n".join(table_lines(result)))
        if written:
            print(f"wrote {len(written)} images to {args.out}/ (NN-<rung>.exr/.png, reference)")
    return 0


def register(sub):
    p = sub.add_parser("ablate", help="the approximation ladder: each classic approximation alone")
    add_scene_argument(p)
    add_scene_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object (and no progress)")
    p.add_argument("--out", help="write each rung's render (NN-<rung>.exr, .png) and the "
                                 "reference into this folder")
    p.add_argument("--repeats", type=int, default=3, help="warm runs per rung (median)")
    p.set_defaults(func=run, renderer="reference")
    return p
