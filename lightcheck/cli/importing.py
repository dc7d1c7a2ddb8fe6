"""``lightcheck import``: an asset (.gltf, .glb, .obj + .mtl) as a scene file to edit and keep (docs/import.md)."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import tomli_w

from lightcheck.scenes import geometry, importers, tempfiles

from .options import InputError


def scene_text(imp: importers.Imported, meshes: str) -> str:
    """The scene's TOML, its meshes in the folder ``meshes`` (relative to the scene file)."""
    data = dict(imp.data)
    data["objects"] = [{**o, "file": f"{meshes}/{o['file']}"} for o in data["objects"]]
    data["materials"] = {
        k: {**m, **{t: f"{meshes}/{m[t]}" for t in geometry.TEXTURE_KEYS if t in m}}
        for k, m in data["materials"].items()
    }
    order = ["format", "title", "description", "camera", "materials", "objects", "lights"]
    data = {k: data[k] for k in order if k in data}
    head = [f"# Imported from {imp.source.name} by lightcheck import ({imp.importer}); docs/import.md"]
    if imp.unsupported:
        head.append("# not supported (ignored): " + ", ".join(imp.unsupported))
    head += [f"# {note}" for note in imp.notes]
    body = tomli_w.dumps(data)  # objects (inline tables) stay among the top-level keys
    return "\n".join(head) + "\n\n" + _one_line_arrays(body)


def _one_line_arrays(text: str) -> str:
    """tomli_w writes one number per line; a vector reads better on one line."""
    return re.sub(
        r"\[\n((?:    [-+0-9.eE]+,\n)+)\]",
        lambda m: "[" + ", ".join(x.strip().rstrip(",") for x in m.group(1).splitlines()) + "]",
        text,
    )


def run(args) -> int:
    out = Path(args.out)
    if out.suffix.lower() != ".toml":
        raise InputError(f"--out {args.out}: must end in .toml")
    if out.is_dir():
        raise InputError(f"--out {args.out}: is a folder; give a scene file name")
    try:
        tempfiles.probe_writable(out)
    except OSError as exc:
        raise InputError(f"--out {args.out}: cannot write there ({exc.strerror or exc})") from None
    imp = importers.import_asset(args.asset, strict=args.strict or importers.strict())
    folder_name = f"{out.stem}_meshes"
    text = scene_text(imp, folder_name)
    importers.write_meshes(imp, out.parent / folder_name)
    with tempfiles.writing(out) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    print(imp.summary_line(), file=sys.stderr)
    print(
        f"wrote {out} ({len(imp.data['objects'])} objects, {len(imp.data['materials'])} "
        f"materials, {len(imp.data['lights'])} lights; meshes in {out.parent / folder_name})"
    )
    return 0


def register(sub):
    p = sub.add_parser("import", help="an asset (.gltf, .glb, .obj) as a scene file to edit")
    p.add_argument("asset", metavar="ASSET", help="a .gltf, .glb or .obj (+ .mtl) file")
    p.add_argument(
        "--out",
        required=True,
        metavar="SCENE.toml",
        help="the scene file to write; its meshes go in SCENE_meshes/ beside it",
    )
    p.add_argument(
        "--strict",
        action="store_true",
        default=argparse.SUPPRESS,
        help="refuse (exit 2) an asset with anything lightcheck would ignore",
    )
    p.set_defaults(func=run)
    return p
