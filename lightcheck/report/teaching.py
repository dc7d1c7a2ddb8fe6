"""The teaching section: each approximation, the formula it drops, and its measured cost.

The text and the two formulas side by side come from the switches themselves
(:data:`lightcheck.ablate.SWITCHES`: ``what``, ``drops``, ``formula``, what the
rung computes next to what the physical rung does), and for the two effects
without a switch from :data:`DERIVED`. Every number comes from the ablation
ladders of the report, none is written by hand.
"""

from __future__ import annotations

import statistics

from ..runs import fit
from ..runs.ablate import SWITCHES


def _classic_value(switch) -> bool:
    """Does the switch set each key to the classic preset's value?"""
    from lightcheck.localmodel import PRESETS

    return all(getattr(PRESETS["classic"], k) == v for k, v in switch.changes.items())


#: Effects the local model has no switch for, measured from the ladder's rungs.
DERIVED = (
    {
        "name": "no shadows",
        "what": "the local model does not test whether a light is visible",
        "drops": "the visibility term V(p, light) in front of every light's contribution",
        "formula": ("I = sum_j C_j f(...)", "I = sum_j V_j C_j f(...),  V_j in {0, 1}"),
        "how": (
            "measured as the error the '+ shadow rays' rung removes from the physical rung: "
            "cost = metric(physical) - metric(physical + local shadow rays)"
        ),
    },
    {
        "name": "what remains: area lights and indirect light",
        "what": "point lights for area lights and no bounced light, after every switch is physical",
        "drops": "the integral over the light's surface (penumbrae) and light bounced between surfaces",
        "formula": (
            "light from a point, one bounce",
            "L(p) = integral over the hemisphere of f L_in cos(theta)",
        ),
        "how": (
            "measured as the error left in the best physical rung (with shadow rays where the "
            "scene has shadows): cost = metric(that rung) - metric(an exact match)"
        ),
    },
)


#: The figures an approximation's cost is measured in, all over the covered pixels:
#: (key, label, what it can see, what it cannot see).
COST_FIGURES = (
    (
        "flip",
        "\u0394FLIP",
        "what a viewer notices on a display: colour and edge differences "
        "after clipping to [0, 1] and sRGB encoding",
        "anything above display white: clamping, over-bright highlights, energy gained above 1",
    ),
    (
        "ssim",
        "\u0394SSIM",
        "changes of local structure (contrast, gradients) on the display image",
        "overall brightness shifts and anything above display white, as FLIP",
    ),
    (
        "hdr_flip",
        "\u0394HDR-FLIP",
        "FLIP at every exposure from the reference's highlights to its "
        "covered median: differences above white (clamping) and in the darks show at some exposure",
        "differences no exposure of the covered range makes visible; it is a perceptual figure, "
        "not a measure of energy",
    ),
    (
        "energy",
        "|\u0394energy|",
        "light added or removed in total (mean luminance, linear, "
        "unclipped): the missing energy of clamping, the gain of unnormalized specular",
        "where the light is: a blur or a misplaced highlight with the right total costs nothing",
    ),
)

#: The display figure and the HDR-aware figure the approximations are ranked by.
DISPLAY_RANK, HDR_RANK = "flip", "hdr_flip"

#: A perfect match, the baseline of "what remains".
EXACT = {"ssim": 1.0, "flip": 0.0, "hdr_flip": 0.0, "energy_ratio": 1.0}


def headline(rung: dict) -> dict:
    """A rung's headline figures: its top level (over the covered pixels where known, its
    ``over`` says so; ``Metrics.as_dict``)."""
    return rung


def costs(rung: dict, base: dict) -> dict:
    """What ``rung`` costs against ``base`` in each of :data:`COST_FIGURES`, positive = worse.

    dSSIM = SSIM(base) - SSIM(rung), dFLIP = FLIP(rung) - FLIP(base), dHDR-FLIP
    likewise; |denergy| = |E(rung) / E(base) - 1|, the share of light the
    approximation adds or removes (unsigned: against the physical rung, whose
    own energy error, e.g. light no shadow removes, must not offset it); all
    over the covered pixels. None where a figure was not computed (HDR-FLIP
    left out).
    """
    r, b = headline(rung), headline(base)

    def diff(key, sign=1.0):
        if r.get(key) is None or b.get(key) is None:
            return None
        return sign * (r[key] - b[key])

    energy = (
        None
        if not r.get("energy_ratio") or not b.get("energy_ratio")
        else abs(r["energy_ratio"] / b["energy_ratio"] - 1.0)
    )
    return {"ssim": diff("ssim", -1.0), "flip": diff("flip"), "hdr_flip": diff("hdr_flip"), "energy": energy}


#: The figures the structural part of a cost is read in (the fit reports covered SSIM and FLIP).
STRUCTURAL_FIGURES = ("ssim", "flip")


def structural(fitted: dict, base: dict) -> dict:
    """The part of a rung's cost no parameter recovers: the cost of its *fitted* figures
    (``fit.RungFit.as_dict()["fitted"]``) against ``base`` (the physical rung as given), as
    :func:`costs` (positive = worse); tuning is the cost as given minus this."""
    b = headline(base)
    return {"ssim": b["ssim"] - fitted["ssim"], "flip": fitted["flip"] - b["flip"]}


def _summary(samples: list[tuple[str, str, dict]]) -> dict:
    """samples: (scene id, scene title, costs). Mean and worst of each figure's cost."""
    out = {"scenes_measured": len(samples)}
    for key, *_ in COST_FIGURES:
        values = [(i, t, c[key]) for i, t, c in samples if c.get(key) is not None]
        worst = max(values, key=lambda v: v[2], default=None)
        out[f"mean_{key}_cost"] = statistics.fmean(v[2] for v in values) if values else None
        out[f"max_{key}_cost"] = worst[2] if worst else None
        out[f"max_{key}_scene"] = worst[1] if worst else None
        out[f"max_{key}_scene_id"] = worst[0] if worst else None
    out["per_scene"] = [
        {"scene": t, "id": i, **{f"{k}_cost": v for k, v in c.items()}} for i, t, c in samples
    ]
    return out


def _rank(entries: list[dict], key: str) -> None:
    """``rank_<key>``: 1 = the largest mean cost in ``key``; None where never measured."""
    measured = [e for e in entries if e.get(f"mean_{key}_cost") is not None]
    for i, e in enumerate(sorted(measured, key=lambda e: -e[f"mean_{key}_cost"]), 1):
        e[f"rank_{key}"] = i
    for e in entries:
        e.setdefault(f"rank_{key}", None)


def approximations(scene_entries: list[dict]) -> list[dict]:
    """One entry per approximation, with its cost across the scenes of the report.

    ``scene_entries``: dicts with ``id``, ``title`` and ``ablation`` (the
    ladder's ``as_dict()``). Costs (:func:`costs`) are against each scene's
    physical rung, over the covered pixels, in every figure of
    :data:`COST_FIGURES`. Each entry has two ranks: ``rank`` by the display
    figure (mean dFLIP, ``rank_flip``) and ``rank_hdr`` by the HDR-aware one
    (mean dHDR-FLIP, ``rank_hdr_flip``; where HDR-FLIP was not computed, by
    the energy error instead, and ``hdr_rank_figure`` says which). Where the scenes' entries
    have ``fits`` (the report's fitted rungs), ``mean_structural_ssim_cost`` and
    ``mean_structural_flip_cost`` (:func:`structural`) over the ``structural_scenes`` fitted,
    of which ``structural_capped`` stopped at a cap (``fit.capped``: an upper bound there).
    """
    out = []
    for switch in SWITCHES:
        samples, left_out, fitted = [], [], []
        capped = 0  # fits a cap stopped before convergence: their structural cost is an upper bound
        for e in scene_entries:
            lad = e["ablation"]
            rungs = {r["name"]: r for r in lad["rungs"]}
            rung = rungs.get(switch.name)
            if rung is not None:
                samples.append((e["id"], e["title"], costs(rung, rungs["physical"])))
                rung_fit = next((f for f in e.get("fits") or () if f["name"] == switch.name), None)
                if rung_fit is not None:
                    fitted.append(structural(rung_fit["fitted"], rungs["physical"]))
                    capped += fit.capped(rung_fit)
            else:
                why = next((x["reason"] for x in lad["left_out"] if x["name"] == switch.name), "not measured")
                left_out.append({"scene": e["title"], "id": e["id"], "reason": why})
        classic, physical = switch.formula
        out.append(
            {
                "name": switch.name,
                "what": switch.what,
                "drops": switch.drops,
                "classic_formula": classic,
                "physical_formula": physical,
                # the rung's formula is classic's where the switch sets the classic preset's
                # value; the glTF spot profile and the one-term microfacet rungs are not
                "rung_label": "classic" if _classic_value(switch) else "rung",
                "derived": False,
                "how": "",
                "left_out": left_out,
                **_summary(samples),
                "structural_scenes": len(fitted),
                "structural_capped": capped,
                **{
                    f"mean_structural_{k}_cost": statistics.fmean(c[k] for c in fitted) if fitted else None
                    for k in STRUCTURAL_FIGURES
                },
            }
        )
    shadows, remains = [], []
    for e in scene_entries:
        rungs = {r["name"]: r for r in e["ablation"]["rungs"]}
        phys = rungs["physical"]
        best = rungs.get("+ shadow rays", phys)
        if "+ shadow rays" in rungs:
            shadows.append((e["id"], e["title"], costs(phys, best)))
        remains.append((e["id"], e["title"], costs(best, EXACT)))
    for spec, samples in zip(DERIVED, (shadows, remains)):
        out.append(
            {
                "name": spec["name"],
                "what": spec["what"],
                "drops": spec["drops"],
                "classic_formula": spec["formula"][0],
                "physical_formula": spec["formula"][1],
                "derived": True,
                "how": spec["how"],
                "left_out": [],
                **_summary(samples),
            }
        )
    for key, *_ in COST_FIGURES:
        _rank(out, key)
    hdr = HDR_RANK if any(e[f"rank_{HDR_RANK}"] for e in out) else "energy"
    for e in out:
        e["rank"] = e[f"rank_{DISPLAY_RANK}"]
        e["rank_hdr"] = e[f"rank_{hdr}"]
        e["hdr_rank_figure"] = hdr
    return out
