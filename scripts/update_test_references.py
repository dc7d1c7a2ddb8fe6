"""Regenerate the test goldens of the scene suite (tests/golden/, layout in lightcheck/store/goldens.py).

    .venv/bin/python scripts/update_test_references.py              # stale or missing ones
    .venv/bin/python scripts/update_test_references.py --all        # every golden, from scratch
    .venv/bin/python scripts/update_test_references.py --local      # only the local-model goldens
    .venv/bin/python scripts/update_test_references.py --reference cornell_box

References are rendered at the test resolution with the reference's planned
integrator and spp (seed 0, converged), without the on-disk cache. The local
goldens are the local model's output as it is now: regenerate them only for
a change to the local model you meant, and say so in the commit. Prints
what changed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from lightcheck import localmodel
from lightcheck.runs import regression, session
from lightcheck.store import goldens, storage

ROOT = Path(__file__).resolve().parent.parent
GOLDEN_DIR = ROOT / "tests" / "golden"


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("scenes", nargs="*", help="scene ids (stems; calibration/<stem>); default all")
    parser.add_argument("--local", action="store_true", help="only the local-model goldens")
    parser.add_argument("--reference", action="store_true", help="only the reference goldens")
    parser.add_argument(
        "--all", action="store_true", help="rewrite every selected golden, not only stale or missing ones"
    )
    parser.add_argument("--variant", default="llvm_ad_rgb")
    args = parser.parse_args()
    do_local = args.local or not args.reference
    do_ref = args.reference or not args.local

    session.start(args.variant)
    paths = goldens.suite_scenes()
    if args.scenes:
        known = {goldens.suite_id(p): p for p in paths}
        unknown = [s for s in args.scenes if s not in known]
        if unknown:
            print(f"unknown scene id(s): {', '.join(unknown)}; known: {', '.join(known)}", file=sys.stderr)
            return 2
        paths = [known[s] for s in args.scenes]

    for path in paths:
        sid = goldens.suite_id(path)
        scene = goldens.suite_scene(path)
        g = goldens.suite_goldens(GOLDEN_DIR, path)
        if do_ref:
            fingerprint = goldens.reference_fingerprint(scene)
            reason = (
                goldens.stale_reason(goldens.read_reference_meta(g.reference_meta), fingerprint)
                if g.reference.is_file()
                else "missing"
            )
            if args.all or reason:
                old = storage.read_image(g.reference) if g.reference.is_file() else None
                start = time.perf_counter()
                image, _, _, _ = regression.render_reference(scene, with_variance=False, use_cache=False)
                goldens.write_reference(g, scene, image, half=True)
                print(
                    f"{sid}: reference ({fingerprint['integrator']}, {fingerprint['spp']} spp, "
                    f"{time.perf_counter() - start:.1f} s; {reason or 'forced'}): "
                    f"{goldens.describe_change(old, storage.read_image(g.reference))}",
                    flush=True,
                )
        if do_local:
            image = localmodel.Renderer(scene).render()
            old = storage.read_image(g.local) if g.local.is_file() else None
            if args.all or old is None or not goldens.check(image, g.local).passed:
                storage.write_exr(g.local, image)
                print(f"{sid}: local golden: {goldens.describe_change(old, image)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
