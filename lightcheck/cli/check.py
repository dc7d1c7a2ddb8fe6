"""``lightcheck check``: validate scene files, one line per bad file (stderr), warnings on stderr."""

from __future__ import annotations

import sys
from pathlib import Path

from lightcheck import scenes

from .options import EXIT_INPUT, add_allow_large


def run(args) -> int:
    bad = 0
    for path in args.scenes:
        try:
            scene = scenes.load(path)
        except scenes.SceneError as exc:
            print(exc, file=sys.stderr)
            bad += 1
            continue
        for name, material in scene.materials.items():
            if material.albedo_exceeds_one:  # allowed, rendered as given, but not energy-conserving
                total = max(d + s for d, s in zip(material.kd, material.ks))
                print(f"{Path(path).name}: materials.{name}: warning: kd + ks = {total:g} > 1, "
                      "the surface can reflect more light than it receives", file=sys.stderr)
    if not bad:
        print(f"{len(args.scenes)} scene file(s) OK")
    return EXIT_INPUT if bad else 0


def register(sub):
    p = sub.add_parser("check", help="validate scene files (one line per bad file)")
    p.add_argument("scenes", nargs="+", metavar="SCENE", help="scene files to validate")
    add_allow_large(p)
    p.set_defaults(func=run)
    return p
