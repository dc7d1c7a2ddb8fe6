"""Print the BRDF-space fit: the best Phong and Blinn-Phong (Ks, s) per GGX alpha, against the
closed-form mapping s = 2/alpha^2 - 2 (lightcheck.brdf_fit, docs/fitting.md).

Run: ``python benchmarks/brdf_fit.py [--chart docs/fitting-brdf.png] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def chart(fits, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.4), dpi=90)
    for model, colour in (("phong", "tab:blue"), ("blinn-phong", "tab:orange")):
        rows = [f for f in fits if f.model == model]
        a = [f.alpha for f in rows]
        left.plot(a, [f.s for f in rows], "o-", color=colour, label=f"{model}: fitted s")
        left.plot(
            a, [max(f.s_mapping, 1e-2) for f in rows], "--", color=colour, label=f"{model}: closed form"
        )
        right.plot(a, [f.residual for f in rows], "o-", color=colour, label=f"{model}: fit")
        right.plot(
            a, [f.residual_mapping for f in rows], "--", color=colour, label=f"{model}: mapping (Ks = 1)"
        )
    left.set(xlabel="GGX alpha", ylabel="shininess s", yscale="log", title="best s per alpha")
    right.set(xlabel="GGX alpha", ylabel="relative L2 residual", title="what the lobe misses")
    for ax in (left, right):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chart", help="save a matplotlib chart (PNG) here")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args(argv)
    from lightcheck.runs import session

    session.start()
    from lightcheck.runs import brdf_fit

    start = time.perf_counter()
    fits = brdf_fit.table()
    seconds = time.perf_counter() - start
    if args.json:
        print(json.dumps([f.as_dict() for f in fits]))
    else:
        print("\n".join(brdf_fit.table_lines(fits)))
        print(f"{len(fits)} fits in {seconds:.1f} s")
    if args.chart:
        chart(fits, args.chart)
    return 0


if __name__ == "__main__":
    sys.exit(main())
