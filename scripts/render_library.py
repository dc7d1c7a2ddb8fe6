"""Render every library scene with the local model into a folder (PNG + EXR)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from lightcheck import scenes  # noqa: E402
from lightcheck import session  # noqa: E402
from lightcheck.images import write_image  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="reports/latest/renders")
    args = parser.parse_args()
    session.start()
    from lightcheck import localmodel

    out = Path(args.out)
    for path in scenes.library():
        image = localmodel.render(scenes.load(path))
        write_image(out / f"{path.stem}.png", image)
        write_image(out / f"{path.stem}.exr", image)
        print(f"{path.name}: {out / path.stem}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
