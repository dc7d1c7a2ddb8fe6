"""Measure the scene suite's metrics to calibrate the [expect] thresholds of the scene files.

    .venv/bin/python scripts/calibrate_thresholds.py                 # measured values + fault matrix
    .venv/bin/python scripts/calibrate_thresholds.py --seeds 2       # + reference noise across seeds
    .venv/bin/python scripts/calibrate_thresholds.py --write         # rewrite the [expect] tables

For every suite scene at the test resolution (lightcheck/store/goldens.py) it
prints SSIM and mean FLIP of the local model against the committed reference
golden, over the covered pixels (lightcheck.scenes.stage.covered_mask: the
figures ``[expect]`` means; the full-frame ones are printed beside them); with ``--seeds N`` also against N references rendered with other
seeds (how much the figures move when a reference is re-rendered, e.g. after
a Mitsuba update); and, for each fault of testkit/faults.py, the figures with
the fault injected (testkit/faults.py).

Threshold rule (``--write``), the same for every scene:

    ssim >= measured - margin_ssim,   margin_ssim = max(0.005, 0.1 * (1 - measured), 3 * seed spread)
    flip <= measured + margin_flip,   margin_flip = max(0.005, 0.1 * measured,       3 * seed spread)

rounded outwards to 3 decimals. With ``--full-resolution`` the library's scenes
(the ones ``lightcheck report`` shows) are also measured at their own
resolution against their converged reference (``lightcheck.compare``, the
report's figures), and ``measured`` is the worse of the two: the same
``[expect]`` then holds in the regression suite and on the report's cards. The
measured value is deterministic (fixed
golden, deterministic local model); the margin absorbs another machine's
rounding and a re-rendered reference, and is still well inside every
injected fault's effect on the scene that must catch it (the fault matrix
shows it). ``--write`` replaces the ``[expect]`` table at the end of each
scene file (and the comment block above it).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from lightcheck import localmodel, reference, scenes
from lightcheck.runs import regression, session
from lightcheck.runs.compare import compare
from lightcheck.scenes.stage import covered_mask
from lightcheck.store import goldens, storage

ROOT = Path(__file__).resolve().parent.parent
GOLDEN_DIR = ROOT / "tests" / "golden"


def margins(
    measured_ssim: float, measured_flip: float, spread_ssim: float = 0.0, spread_flip: float = 0.0
) -> tuple[float, float]:
    ms = max(0.005, 0.1 * (1.0 - measured_ssim), 3 * spread_ssim)
    mf = max(0.005, 0.1 * measured_flip, 3 * spread_flip)
    return ms, mf


def thresholds(measured_ssim: float, measured_flip: float, spread_ssim=0.0, spread_flip=0.0):
    ms, mf = margins(measured_ssim, measured_flip, spread_ssim, spread_flip)
    ssim = math.floor((measured_ssim - ms) * 1000) / 1000
    flip = math.ceil((measured_flip + mf) * 1000) / 1000
    return ssim, flip, ms, mf


MARKER = "# [expect] calibrated by scripts/calibrate_thresholds.py"


def reseeded(scene, seed: int):
    """The reference rendered again with other seeds, at the spend of the golden.

    A converged plan's golden spent what its convergence took (``reference.render_cached``,
    read back from the cache), so the re-render is that many samples in two halves
    with seeds no convergence pass uses; a given spp is rendered as given."""
    plan = reference.plan(scene)
    if not plan.converge:
        return reference.Renderer(scene).render(seed=seed)
    total = int(reference.render_cached(scene)[1]["spp"])
    half = max(1, total // 2)
    renderer = reference.Renderer(scene, spp=half)
    return (
        renderer.render(seed=1000 + 2 * seed, spp=half) + renderer.render(seed=1001 + 2 * seed, spp=half)
    ) / 2


def expect_text(sid: str, width: int, height: int, m: dict) -> str:
    if m.get("seeds"):
        spread = (
            f";\n# references rendered with {m['seeds']} other seeds move them by at most "
            f"{m['spread_ssim']:.4f} / {m['spread_flip']:.4f}"
        )
    elif not m.get("monte_carlo"):
        spread = ";\n# the reference is deterministic (delta lights, the local model's sample positions)"
    else:
        spread = ""
    own, test = "", m.get("test_resolution", m)
    if "own_resolution" in m:
        o = m["own_resolution"]
        own = (
            f";\n# at the scene's own resolution against its converged reference (the report): "
            f"SSIM {o['ssim']:.4f}, FLIP {o['flip']:.4f};\n# the thresholds take the worse of the two"
        )
    return (
        f"{MARKER} at the test resolution\n"
        f"# {width}x{height} against tests/golden/reference/{sid}.exr, over the covered pixels "
        f"({100 * m['coverage']:.1f}% of the frame):\n# measured SSIM "
        f"{test['ssim']:.4f}, mean FLIP {test['flip']:.4f}{spread}{own};\n"
        f"# margins {m['margin_ssim']:.4f} / {m['margin_flip']:.4f} "
        f"(max(0.005, 10% of the distance to perfect, 3x the seed spread)).\n"
        f"[expect]\n"
        f"ssim = {m['ssim_threshold']:.3f}\n"
        f"flip = {m['flip_threshold']:.3f}\n"
    )


def write_expect(path: Path, block: str) -> None:
    """Replace the calibrated block (it is always the file's last) or append it."""
    text = path.read_text()
    if MARKER in text:
        text = text[: text.index(MARKER)]
    elif re.search(r"^\[expect\]", text, re.M):
        raise SystemExit(f"{path}: has an [expect] table not written by this script; edit it by hand")
    path.write_text(text.rstrip("\n") + "\n\n" + block)


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=0, help="re-render references with N other seeds")
    parser.add_argument("--no-faults", action="store_true")
    parser.add_argument("--write", action="store_true", help="rewrite the scene files' [expect]")
    parser.add_argument("--json", help="write the measurements here")
    parser.add_argument(
        "--full-resolution",
        action="store_true",
        help="library scenes: the worse of the test and the scene's own resolution",
    )
    args = parser.parse_args()

    session.start()
    table, masks = {}, {}
    for path in goldens.suite_scenes():
        sid = goldens.suite_id(path)
        scene = goldens.suite_scene(path)
        ref = storage.read_image(goldens.suite_goldens(GOLDEN_DIR, path).reference)
        local = localmodel.Renderer(scene).render()
        mask = covered_mask(scene)
        full = regression.measure(local, ref, mask)
        m = full.covered  # what [expect] means
        # A reference of delta lights only is exact up to antialiasing and uses the local
        # model's own sample positions (seed 0): re-rendering it gives the same image, so
        # only Monte Carlo references (multijitter) have a seed spread.
        monte_carlo = reference.plan(scene).sampler == "multijitter"
        row = {
            "ssim": m.ssim,
            "flip": m.flip,
            "seeds": args.seeds if monte_carlo else 0,
            "monte_carlo": monte_carlo,
            "coverage": m.coverage,
            "full_frame": {"ssim": full.ssim, "flip": full.flip},
        }
        if args.full_resolution and path.parent == scenes.LIBRARY_DIR:
            own = compare(scenes.load(path), hdr_flip=False).metrics.covered
            row["own_resolution"] = {"ssim": own.ssim, "flip": own.flip}
            row["test_resolution"] = {"ssim": m.ssim, "flip": m.flip}
            row["ssim"], row["flip"] = min(m.ssim, own.ssim), max(m.flip, own.flip)
        masks[sid] = mask
        ss, fs = [], []
        for seed in range(1, (args.seeds if monte_carlo else 0) + 1):
            other = reseeded(scene, seed)
            mo = regression.measure(local, other, mask).covered
            ss.append(abs(mo.ssim - m.ssim))
            fs.append(abs(mo.flip - m.flip))
        row["spread_ssim"] = max(ss, default=0.0)
        row["spread_flip"] = max(fs, default=0.0)
        row["ssim_threshold"], row["flip_threshold"], row["margin_ssim"], row["margin_flip"] = thresholds(
            row["ssim"], row["flip"], row["spread_ssim"], row["spread_flip"]
        )
        print(
            f"{sid:32s} covered {100 * m.coverage:4.1f}%: SSIM {m.ssim:.4f} FLIP {m.flip:.4f} "
            f"(full frame {full.ssim:.4f} {full.flip:.4f})"
            + (
                f" own resolution {row['own_resolution']['ssim']:.4f} {row['own_resolution']['flip']:.4f}"
                if "own_resolution" in row
                else ""
            )
            + f"  spread {row['spread_ssim']:.4f} "
            f"{row['spread_flip']:.4f}  -> ssim >= {row['ssim_threshold']:.3f}, "
            f"flip <= {row['flip_threshold']:.3f}",
            flush=True,
        )
        table[sid] = row

    if not args.no_faults:
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # testkit/ (not installed)
        from testkit import faults

        print("\nfault matrix: scenes whose thresholds fail (SSIM / FLIP with the fault)")
        for name, (what, _) in faults.FAULTS.items():
            caught = []
            for path in goldens.suite_scenes():
                sid = goldens.suite_id(path)
                g = goldens.suite_goldens(GOLDEN_DIR, path)
                with faults.injected(name):
                    local = localmodel.Renderer(goldens.suite_scene(path)).render()
                m = regression.measure(local, storage.read_image(g.reference), masks[sid]).covered
                row = table[sid]
                golden = goldens.check(local, g.local)
                row.setdefault("faults", {})[name] = {
                    "ssim": m.ssim,
                    "flip": m.flip,
                    "golden_passed": golden.passed,
                }
                if m.ssim < row["ssim_threshold"] or m.flip > row["flip_threshold"]:
                    caught.append(f"{sid} ({m.ssim:.3f}/{m.flip:.3f})")
            print(f"  {name:20s} {what}\n      caught by: {', '.join(caught) or 'NONE'}", flush=True)

    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=1))
    if args.write:
        for path in goldens.suite_scenes():
            sid = goldens.suite_id(path)
            w, h = goldens.suite_scene(path).camera.resolution
            write_expect(path, expect_text(sid, w, h, table[sid]))
            print(f"wrote [expect] of {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
