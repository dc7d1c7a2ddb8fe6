"""``lightcheck fit``: per rung of the approximation ladder, the cost as given and fitted.

The classic model's free parameters (Kd, Ks, s, Ka, the lights' colours) are fitted to the
reference by gradient descent through the Dr.Jit local model (:mod:`lightcheck.fit`,
docs/fitting.md): *tuning* = as given - fitted is what re-tuning recovers, *structural* =
fitted is what no parameter fixes.
"""

from __future__ import annotations

import json
from pathlib import Path

from lightcheck import reference

from ..runs import fit as fit_module
from ..runs import session
from ..store import storage
from ..store.result import json_safe
from .ablate import rung_file
from .options import InputError, add_scene_command, load_scene, progress


def _value(v) -> str:
    if isinstance(v, (int, float)):
        return f"{v:.4g}"
    return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"


def table_lines(scene, fits) -> list[str]:
    """Per rung: covered SSIM, FLIP, HDR-FLIP, energy as given and fitted, the split of
    1 - SSIM into tuning and structural, then the parameters that moved."""
    lines = [
        f"{'rung':<24} {'':>7} {'SSIM':>7} {'FLIP':>7} {'HDR-FLIP':>8} {'energy':>7}"
        f" {'tuning':>8} {'struct.':>8}"
    ]
    for f in fits:
        d = f.as_dict()
        for label in ("as_given", "fitted"):
            g = d[label]
            split = (
                f" {d['tuning']['ssim_error']:>8.4f} {d['structural']['ssim_error']:>8.4f}"
                if label == "fitted"
                else ""
            )
            hdr = "-" if g["hdr_flip"] != g["hdr_flip"] else f"{g['hdr_flip']:.4f}"
            lines.append(
                f"{f.name if label == 'as_given' else '':<24} {label.replace('_', ' '):>7}"
                f" {g['ssim']:>7.4f} {g['flip']:>7.4f} {hdr:>8} {g['energy']:>7.3f}{split}"
            )
        why = d["stopped"] or d["stop"]
        lines.append(
            f"    {d['iterations']} steps, {d['seconds']:.1f} s, loss {d['loss_given']:.3g}"
            f" -> {d['loss_fitted']:.3g} ({why}"
            + ("; the fit was not better: as given kept" if d["kept_given"] else "")
            + ")"
        )
        for key, p in d["parameters"].items():
            if p["given"] != p["fitted"]:
                lines.append(f"    {key:<34} {_value(p['given'])} -> {_value(p['fitted'])}")
    lines.append(
        "tuning = (1 - SSIM) as given - fitted: what re-tuning recovers; "
        "structural = 1 - SSIM fitted: what no parameter fixes (covered pixels)"
    )
    return lines


def run(args) -> int:
    scene = load_scene(args.scene, args)
    if args.iterations < 1:
        raise InputError(f"--iterations {args.iterations}: must be >= 1")
    if not args.budget > 0:
        raise InputError(f"--budget {args.budget}: must be more than 0 seconds")
    names = [n.strip() for n in args.rungs.split(",") if n.strip()] if args.rungs else None
    free = [k.strip() for k in args.params.split(",") if k.strip()] if args.params else None
    bounds = fit_module.Bounds(s_max=args.max_shininess)
    bounds.check()
    session.start(args.variant)
    with progress(args, "fit", unit="rung") as bar:
        ref, meta = reference.render_cached(scene, args.spp)
        fits = fit_module.fit_rungs(
            scene,
            ref,
            names,
            args.iterations,
            args.budget,
            progress=lambda: bar.update(1),
            bounds=bounds,
            free=free,
            loss=args.loss,
        )
    written = []
    if args.out:
        out = Path(args.out)
        written.append(storage.write_image(out / "reference.exr", ref))
        for i, f in enumerate(fits):
            stem = rung_file(i, f.name)
            written += [
                storage.write_image(out / f"{stem}-fitted.exr", f.fit.image),
                storage.write_image(out / f"{stem}-fitted.png", f.fit.image),
            ]
    if args.json:
        print(
            json.dumps(
                json_safe({"scene": scene.title, "reference": meta, "rungs": [f.as_dict() for f in fits]})
            )
        )
    else:
        print(
            f"{scene.title}: reference {meta['integrator']} at {meta['spp']} spp; "
            f"at most {args.iterations} steps or {args.budget:g} s per rung"
        )
        print("\n".join(table_lines(scene, fits)))
        if written:
            print(f"wrote {len(written)} images to {args.out}/ (NN-<rung>-fitted.exr/.png, reference)")
    return 0


def register(sub):
    p = add_scene_command(sub, "fit", "per rung, the cost as given and with fitted parameters")
    p.add_argument("--rungs", help="comma-separated rung names (default: every rung)")
    p.add_argument(
        "--params", help=f"comma-separated kinds to fit ({', '.join(fit_module.KINDS)}; default: all)"
    )
    p.add_argument("--out", help="write each rung's fitted render and the reference here")
    p.add_argument(
        "--iterations",
        type=int,
        default=fit_module.DEFAULT_ITERATIONS,
        help=f"Adam steps per rung at most (default {fit_module.DEFAULT_ITERATIONS})",
    )
    p.add_argument(
        "--budget",
        type=float,
        default=fit_module.DEFAULT_BUDGET_S,
        help=f"seconds per rung at most (default {fit_module.DEFAULT_BUDGET_S:g})",
    )
    p.add_argument(
        "--loss",
        choices=fit_module.LOSSES,
        default=fit_module.DEFAULT_LOSS,
        help="display: L2 on gamma-encoded values (default); linear: L2 on linear RGB",
    )
    p.add_argument(
        "--max-shininess",
        type=float,
        default=fit_module.Bounds.s_max,
        help="upper bound on a fitted shininess (default %(default)g)",
    )
    p.set_defaults(func=run, renderer="reference")
    return p
