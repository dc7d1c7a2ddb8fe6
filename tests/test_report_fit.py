"""The report's fitted costs (docs/fitting.md "In the report"): each approximation card shows
the cost as given and fitted, the fitted parameters on hover, and the teaching ranking a
"structural" column; ``report --no-fit`` leaves them out."""

from __future__ import annotations

import html
import json
import re

import pytest

from lightcheck.cli import main
from lightcheck.report import scene_card
from lightcheck.runs import fit
from report_helpers import DELTA_SCENE, cache_at


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    root = tmp_path_factory.mktemp("report_fit")
    scene = root / "scenes" / "lit.toml"
    scene.parent.mkdir()
    scene.write_text(
        DELTA_SCENE.format(title="Lit", x=2.0) + '[local]\npreset = "classic"\n', encoding="utf-8"
    )
    out = {}
    with cache_at(root / "cache"):
        for name, extra in (("fit", []), ("nofit", ["--no-fit"])):
            assert (
                main(
                    [
                        "report",
                        str(scene),
                        "--out",
                        str(root / name),
                        "--resolution",
                        "48x36",
                        "--repeats",
                        "1",
                        "--quiet",
                        *extra,
                    ]
                )
                == 0
            )
            out[name] = (
                (root / name / "index.html").read_text(encoding="utf-8"),
                json.loads((root / name / "report.json").read_text(encoding="utf-8")),
            )
    return out


def test_the_card_shows_the_fitted_cost_beside_the_given_one(reports):
    page, report = reports["fit"]
    fits = {f["name"]: f for f in report["scenes"][0]["fits"]}
    assert "classic" in fits  # always fitted
    classic = fits["classic"]
    assert classic["fitted"]["ssim"] >= classic["as_given"]["ssim"]  # never worse than given
    assert classic["fitted"]["flip"] <= classic["as_given"]["flip"]
    assert "SSIM fitted" in page and "FLIP fitted" in page
    # the classic row: its fitted SSIM, with the parameters that moved on hover
    row = re.search(r'<tr class="total">.*?</tr>', page, re.S).group(0)
    cell = re.search(r'<td class="num fitted" title="([^"]*)">([^<]*)</td>', row)
    assert cell.group(2) == f"{classic['fitted']['ssim']:.4f}"
    title = html.unescape(cell.group(1))
    assert "steps" in title
    if not classic["kept_given"]:
        assert "material.m.kd: (" in title and " -> " in title


def test_the_teaching_ranking_has_a_structural_column(reports):
    page, report = reports["fit"]
    fitted_switches = [f for f in report["scenes"][0]["fits"] if f["name"] not in ("classic", "physical")]
    assert fitted_switches, "no costly switch fitted: the scene does not exercise the column"
    assert re.search(r'<th class="num" title="the mean cost left after fitting[^"]*">structural</th>', page)
    assert re.search(r'<td class="num structural">(≤ )?[+-]\d\.\d{4}</td>', page)


def test_each_fit_says_why_it_stopped_and_a_capped_mean_is_an_upper_bound(reports):
    page, report = reports["fit"]
    fits = report["scenes"][0]["fits"]
    assert all(f["stop"] in fit.STOPS for f in fits), [f["stop"] for f in fits]
    titles = [html.unescape(t) for t in re.findall(r'<td class="num fitted" title="([^"]*)"', page)]
    titles = [t for t in titles if t != "not fitted"]
    assert titles and all("stop: " in t for t in titles), titles
    for a in report["approximations"]:
        if not a.get("structural_scenes"):
            continue
        mine = [f for f in fits if f["name"] == a["name"]]
        assert a["structural_capped"] == sum(fit.capped(f) for f in mine)
    capped = any(a.get("structural_capped") for a in report["approximations"])
    assert ('<td class="num structural">≤ ' in page) == capped


def test_the_hover_says_a_capped_fit_is_an_upper_bound():
    base = {
        "name": "classic",
        "parameters": {"material.m.kd": {"given": [0.5, 0.5, 0.5], "fitted": [0.4, 0.4, 0.4]}},
        "iterations": 200,
        "seconds": 20.0,
        "loss_given": 0.5,
        "loss_fitted": 0.1,
        "kept_given": False,
        "resolution": [64, 36],
    }
    capped = scene_card._fit_title(dict(base, stop="time cap"))
    assert "stop: time cap" in capped and "upper bound" in capped
    converged = scene_card._fit_title(dict(base, stop="converged"))
    assert "stop: converged" in converged and "upper bound" not in converged


def test_no_fit_leaves_the_fitted_column_out(reports):
    page, report = reports["nofit"]
    assert report["scenes"][0]["fits"] == []
    assert "SSIM fitted" not in page and ">structural</th>" not in page


@pytest.mark.parametrize("name", ["spot_pawns.toml", "copper_plastic.toml", "several_lights.toml"])
def test_the_rungs_to_fit_read_from_the_ladder_are_the_fits_own(name):
    """report.measure.rungs_to_fit reads the fit's rung names from the measured ladder (no
    render of its own): they are lightcheck.fit.rung_names' (every rung costing enough)."""
    from pathlib import Path

    import numpy as np

    from lightcheck import scenes
    from lightcheck.report import measure
    from lightcheck.runs import ablate, fit

    path = Path(__file__).resolve().parents[1] / "scenes" / name
    scene = scenes.with_overrides(scenes.load(path), {"camera.resolution": [48, 32]}, name=name)
    ref = np.full((32, 48, 3), 0.2, dtype=np.float32)
    lad = ablate.ladder(scene, ref, repeats=1, hdr_flip=False, mistakes=False, leftover=False).as_dict()
    every = dict(lad, rungs=[dict(r, flip_cost=1.0) for r in lad["rungs"]])  # all costly
    assert measure.rungs_to_fit(every) == fit.rung_names(scene)
    nothing = dict(lad, rungs=[dict(r, flip_cost=0.0, ssim_cost=0.0) for r in lad["rungs"]])
    assert measure.rungs_to_fit(nothing) == ["classic"]
