"""``lightcheck cache info|clear``: where the cache is, what it holds, and emptying it.

``info`` prints the root (and whether ``$LIGHTCHECK_CACHE`` or the platform chose it) and the
size and file count of each of lightcheck's folders in it; ``--json`` gives one object.
``clear`` removes only lightcheck's own folders there (:data:`FOLDERS`), never anything else a
mistaken ``$LIGHTCHECK_CACHE`` might point at, then the root if it is left empty.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from lightcheck.scenes import cachedir

from ..report import cards_cache

#: lightcheck's folders under the cache root, and what each holds (docs/caches.md).
FOLDERS = {
    "reference": "Mitsuba reference renders (EXR + JSON per scene, spp, variant, version)",
    "sweeps": "accuracy sweeps (relMSE against spp per scene)",
    "fits": "fitted parameters and costs per scene and rung (lightcheck fit, JSON)",
    cards_cache.FOLDER: "whole measured report cards (figures, times, images)",
    cards_cache.MEASURED: "report measurements, to draw a card again after a presentation edit",
}


def _size(folder: Path) -> tuple[int, int]:
    """(bytes, files) under ``folder``."""
    total = count = 0
    for root, _, files in os.walk(folder):
        for name in files:
            try:
                total += os.lstat(os.path.join(root, name)).st_size
            except OSError:
                continue
            count += 1
    return total, count


def _human(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n:.1f} GB"


def info() -> dict:
    root = cachedir.cache_root()
    folders = {}
    for name, what in FOLDERS.items():
        size, files = _size(root / name) if (root / name).is_dir() else (0, 0)
        folders[name] = {"bytes": size, "files": files, "holds": what}
    chosen = f"${cachedir.ENV}" if os.environ.get(cachedir.ENV) else "the platform's user cache"
    return {
        "root": str(root.absolute()),
        "chosen_by": chosen,
        "exists": root.is_dir(),
        "bytes": sum(f["bytes"] for f in folders.values()),
        "files": sum(f["files"] for f in folders.values()),
        "folders": folders,
    }


def run(args) -> int:
    if args.action == "clear":
        root, removed = cachedir.cache_root(), info()
        for name in FOLDERS:
            if (root / name).is_dir():
                shutil.rmtree(root / name)
        try:
            root.rmdir()  # only if nothing else is there
        except OSError:
            pass
        print(f"cleared {root} ({_human(removed['bytes'])}, {removed['files']} files)")
        return 0
    data = info()
    if args.json:
        print(json.dumps(data))
        return 0
    print(f"cache      {data['root']} ({data['chosen_by']})")
    for name, f in data["folders"].items():
        print(f"  {name + '/':11}{_human(f['bytes']):>9}  {f['files']:6d} files  {f['holds']}")
    print(
        f"  {'total':11}{_human(data['bytes']):>9}  {data['files']:6d} files; "
        "safe to delete at any time (`lightcheck cache clear`): all of it is rendered again"
    )
    return 0


def register(sub):
    p = sub.add_parser("cache", help="where the cache is and what it holds (info), or empty it (clear)")
    p.add_argument("action", choices=("info", "clear"))
    p.add_argument("--json", action="store_true", help="info: one JSON object")
    p.set_defaults(func=run)
    return p
