"""``lightcheck export SCENE --mitsuba scene.xml``: the reference scene as Mitsuba XML (docs/export.md)."""

from __future__ import annotations

from pathlib import Path

from ..runs import session
from .options import (
    InputError,
    add_allow_large,
    add_scene_argument,
    add_set_option,
    check_out_file,
    load_scene,
)


def run(args) -> int:
    out = Path(args.mitsuba)
    if out.suffix.lower() != ".xml":
        raise InputError(f"--mitsuba {args.mitsuba}: must end in .xml")
    check_out_file(args.mitsuba)
    scene = load_scene(args.scene, args)
    variant = session.start(args.variant)
    from lightcheck.reference import export

    files = export.write_xml(scene, out, spp=args.spp)
    print(
        f"wrote {files[0]} and {len(files) - 1} file(s) (meshes, textures) beside it; render it with: "
        f"python -c \"import mitsuba as mi; mi.set_variant('{variant}'); "
        f"import lightcheck.reference.plugins; "
        f"mi.Bitmap(mi.render(mi.load_file('{files[0]}'))).write('ref.exr')\""
    )
    return 0


def register(sub):
    p = sub.add_parser("export", help="write the reference scene as Mitsuba XML (docs/export.md)")
    add_scene_argument(p)
    p.add_argument(
        "--mitsuba",
        required=True,
        metavar="FILE.xml",
        help="the XML file; its meshes are written beside it as PLY",
    )
    p.add_argument("--spp", type=int, help="the reference's samples per pixel (default: planned)")
    add_set_option(p, "override a scene key first, as for render")
    p.add_argument("--resolution", help="WIDTHxHEIGHT, e.g. 256x144")
    add_allow_large(p)
    p.set_defaults(func=run, renderer="reference")
    return p
