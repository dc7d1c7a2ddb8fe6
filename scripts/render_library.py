"""Render every library scene with the local model into a folder (PNG + EXR)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lightcheck import localmodel, scenes
from lightcheck.runs import session
from lightcheck.store.storage import write_image


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="reports/latest/renders")
    args = parser.parse_args()
    session.start()
    out = Path(args.out)
    for path in scenes.library():
        image = localmodel.render(scenes.load(path))
        write_image(out / f"{path.stem}.png", image)
        write_image(out / f"{path.stem}.exr", image)
        print(f"{path.name}: {out / path.stem}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
