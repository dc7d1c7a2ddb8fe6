"""``lightcheck ablate``: the approximation ladder of one scene."""

from __future__ import annotations

import json

from lightcheck import reference

from .. import session
from ..ablate import ladder, table_lines
from ..result import json_safe
from .options import add_scene_options, load_scene


def run(args) -> int:
    scene = load_scene(args.scene, args)
    session.start(args.variant)
    ref, meta = reference.render_cached(scene, args.spp)
    result = ladder(scene, ref, repeats=args.repeats)
    if args.json:
        print(json.dumps(json_safe(dict(result.as_dict(), reference=meta))))
    else:
        print(f"{scene.title}: reference {meta['integrator']} at {meta['spp']} spp")
        print("\n".join(table_lines(result)))
    return 0


def register(sub) -> None:
    p = sub.add_parser("ablate", help="the approximation ladder: each classic approximation alone")
    p.add_argument("scene")
    add_scene_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--repeats", type=int, default=3, help="warm runs per rung (median)")
    p.set_defaults(func=run, renderer="reference")
