"""The teaching section: each approximation, the formula it drops, and its measured cost.

The text comes from :data:`lightcheck.ablate.SWITCHES` (``what``, ``drops``);
:data:`FORMULAS` adds the two formulas side by side. Every number comes from
the ablation ladders of the report, none is written by hand.
"""

from __future__ import annotations

import statistics

from ..ablate import SWITCHES

#: Per switch: (the classic model computes, the physical model computes).
FORMULAS = {
    "gouraud shading": ("I(p) = b0 I(v0) + b1 I(v1) + b2 I(v2)   (lit at the vertices)",
                        "I(p) = I(N(p), L(p), V(p))   (lit at every pixel)"),
    "flat shading": ("N(p) = normalize((v1 - v0) x (v2 - v0)), lit at the centroid",
                     "N(p) = normalize(b0 N0 + b1 N1 + b2 N2)"),
    "classic specular": ("Ks max(R.V, 0)^s   (Blinn: Ks max(N.H, 0)^s)",
                         "Ks (s+2)/2 max(R.V, 0)^s (N.L)   (Blinn: Ks (s+8)/8 max(N.H, 0)^s (N.L))"),
    "no attenuation": ("E = C", "E = C / d^2"),
    "hard spot cone": ("spot = 1 if angle < cutoff else 0",
                       "spot = 1 inside the beam, linear in angle to 0 at the cutoff"),
    "no renormalization": ("N(p) = b0 N0 + b1 N1 + b2 N2   (|N| < 1 inside the triangle)",
                           "N(p) = normalize(b0 N0 + b1 N1 + b2 N2)"),
    "model matrix for normals": ("N' = M N", "N' = normalize((M^T)^-1 N)"),
    "per-vertex L and V": ("L(p) = normalize(sum bi Li),  V(p) = normalize(sum bi Vi)",
                           "L(p) = normalize(light - p),  V(p) = normalize(eye - p)"),
    "clamp to [0, 1]": ("I' = min(I, 1)", "I' = I   (HDR, displayed by the same sRGB pipeline)"),
    "ambient Ka*Ia": ("Ka Ia", "(Kd + Ks) Ia   (what an unoccluded surface reflects of a uniform sky)"),
}

#: Effects the local model has no switch for, measured from the ladder's rungs.
DERIVED = (
    {"name": "no shadows",
     "what": "the local model does not test whether a light is visible",
     "drops": "the visibility term V(p, light) in front of every light's contribution",
     "formula": ("I = sum_j C_j f(...)", "I = sum_j V_j C_j f(...),  V_j in {0, 1}"),
     "how": ("measured as the error the '+ shadow rays' rung removes from the physical rung: "
             "cost = metric(physical) - metric(physical + local shadow rays)")},
    {"name": "what remains: area lights and indirect light",
     "what": "point lights for area lights and no bounced light, after every switch is physical",
     "drops": "the integral over the light's surface (penumbrae) and light bounced between surfaces",
     "formula": ("light from a point, one bounce",
                 "L(p) = integral over the hemisphere of f L_in cos(theta)"),
     "how": ("measured as the error left in the best physical rung (with shadow rays where the "
             "scene has shadows): cost = metric(that rung) - metric(an exact match)")},
)


def _summary(name: str, samples: list[tuple[str, str, float, float]]) -> dict:
    """samples: (scene id, scene title, ssim cost, flip cost)."""
    if not samples:
        return {"scenes_measured": 0, "mean_ssim_cost": None, "max_ssim_cost": None,
                "max_ssim_scene": None, "mean_flip_cost": None, "max_flip_cost": None,
                "max_flip_scene": None, "max_flip_scene_id": None, "per_scene": []}
    worst_ssim = max(samples, key=lambda s: s[2])
    worst_flip = max(samples, key=lambda s: s[3])
    return {
        "scenes_measured": len(samples),
        "mean_ssim_cost": statistics.fmean(s[2] for s in samples),
        "max_ssim_cost": worst_ssim[2], "max_ssim_scene": worst_ssim[1],
        "max_ssim_scene_id": worst_ssim[0],
        "mean_flip_cost": statistics.fmean(s[3] for s in samples),
        "max_flip_cost": worst_flip[3], "max_flip_scene": worst_flip[1],
        "max_flip_scene_id": worst_flip[0],
        "per_scene": [{"scene": t, "id": i, "ssim_cost": a, "flip_cost": b} for i, t, a, b in samples],
    }


def approximations(scene_entries: list[dict]) -> list[dict]:
    """One entry per approximation, with its cost across the scenes of the report.

    ``scene_entries``: dicts with ``id``, ``title`` and ``ablation`` (the
    ladder's ``as_dict()``). Costs are against each scene's physical rung,
    positive = worse: dSSIM = SSIM(physical) - SSIM(rung), dFLIP = FLIP(rung) - FLIP(physical).
    """
    out = []
    for switch in SWITCHES:
        samples, left_out = [], []
        for e in scene_entries:
            lad = e["ablation"]
            rung = next((r for r in lad["rungs"] if r["name"] == switch.name), None)
            if rung is not None:
                samples.append((e["id"], e["title"], rung["ssim_cost"], rung["flip_cost"]))
            else:
                why = next((x["reason"] for x in lad["left_out"] if x["name"] == switch.name),
                           "not measured")
                left_out.append({"scene": e["title"], "id": e["id"], "reason": why})
        classic, physical = FORMULAS.get(switch.name, (switch.what, switch.drops))
        out.append({"name": switch.name, "what": switch.what, "drops": switch.drops,
                    "classic_formula": classic, "physical_formula": physical,
                    "derived": False, "how": "", "left_out": left_out,
                    **_summary(switch.name, samples)})
    shadows, remains = [], []
    for e in scene_entries:
        rungs = {r["name"]: r for r in e["ablation"]["rungs"]}
        phys = rungs["physical"]
        best = rungs.get("+ shadow rays", phys)
        if "+ shadow rays" in rungs:
            shadows.append((e["id"], e["title"], best["ssim"] - phys["ssim"], phys["flip"] - best["flip"]))
        remains.append((e["id"], e["title"], 1.0 - best["ssim"], best["flip"]))
    for spec, samples in zip(DERIVED, (shadows, remains)):
        out.append({"name": spec["name"], "what": spec["what"], "drops": spec["drops"],
                    "classic_formula": spec["formula"][0], "physical_formula": spec["formula"][1],
                    "derived": True, "how": spec["how"], "left_out": [],
                    **_summary(spec["name"], samples)})
    ranked = sorted((e for e in out if e["scenes_measured"]), key=lambda e: -e["mean_flip_cost"])
    for i, e in enumerate(ranked, 1):
        e["rank"] = i
    for e in out:
        e.setdefault("rank", None)
    return out
