"""``lightcheck report``: every figure in report.json, escaped text, atomic replacement, images.

One tiny report (two scenes at 64x48, see report_helpers) is built once and
read by most tests; the interruption test builds (and breaks) its own.
"""

from __future__ import annotations

import hashlib
import json
import math
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from report_helpers import HOSTILE_DESCRIPTION, HOSTILE_TITLE, RESOLUTION, build_once, cache_at, scene_file

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return build_once(tmp_path_factory)


@pytest.fixture(scope="module")
def report(built):
    def no_nan(text):
        raise AssertionError(f"report.json holds {text}, which is not JSON")

    return json.loads((built["out"] / "report.json").read_text(encoding="utf-8"), parse_constant=no_nan)


@pytest.fixture(scope="module")
def page(built):
    return (built["out"] / "index.html").read_text(encoding="utf-8")


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links, self.scripts_with_src, self.ids = [], [], [], set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "img":
            self.images.append(a.get("src"))
        if tag in ("a", "link") and a.get("href"):
            self.links.append(a["href"])
        if tag == "script" and a.get("src"):
            self.scripts_with_src.append(a["src"])


def _refs(page: str) -> _Refs:
    parser = _Refs()
    parser.feed(page)
    return parser


def test_cli_writes_the_report_quietly(built):
    assert built["rc"] == 0, built["stderr"]
    assert "wrote" in built["stdout"] and "2 scenes" in built["stdout"]
    assert f"FAIL  {HOSTILE_TITLE}" in built["stdout"]
    # stderr is not a terminal here: no progress bars
    assert "scene/s" not in built["stderr"] and "step/s" not in built["stderr"]
    assert not list(built["out"].parent.glob(".latest.*")), "temporary folders left behind"


def test_report_json_has_every_scene_and_figure(report, built):
    from lightcheck.figures.metrics import PIPELINE
    from lightcheck.runs.ablate import SWITCHES

    assert report["format"] == "lightcheck-report/2"
    assert report["resolution_override"] == [64, 48]
    titles = [s["title"] for s in report["scenes"]]
    assert titles == ["Pawns under a spot light", HOSTILE_TITLE]
    assert report["summary"]["failed"] == [HOSTILE_TITLE]
    assert set(report["pipeline"]) == set(PIPELINE)
    assert report["flip_settings"]["ppd"] > 0 and report["ssim_settings"]["sigma"] == 1.5

    for s in report["scenes"]:
        c = s["comparison"]
        assert c["resolution"] == [64, 48]
        for key in ("ssim", "flip", "hdr_flip", "psnr", "relmse", "energy_ratio"):
            assert key in c["metrics"]
        for key in ("ssim", "flip", "hdr_flip", "relmse", "energy_ratio"):
            assert math.isfinite(c["metrics"][key]), (s["title"], key)
            assert math.isfinite(c["metrics"]["full_frame"][key]), (s["title"], key)
        covered = c["metrics"]  # the headline: over the covered pixels, and labelled so
        assert covered["over"] == "covered" and c["metrics"]["full_frame"]["coverage"] == 1.0
        assert 0 < covered["coverage"] < 1 and covered["pixels"] == round(covered["coverage"] * 64 * 48)
        assert c["metrics"]["hdr_flip_exposures"]["source"] == "reference, covered pixels"
        for chk in c["checks"]:  # [expect] reads the covered figures
            assert chk["pixels"] == "covered" and chk["value"] == covered[chk["metric"]]
        assert c["local"]["cold_ms"] > 0 and c["local"]["warm_ms"] > 0
        ref = c["reference"]
        assert ref["integrator"] and ref["spp"] >= 1 and ref["reason"] and ref["render_ms"] > 0
        assert s["reference_warm_ms"] > 0

        rungs = {r["name"]: r for r in s["ablation"]["rungs"]}
        assert "physical" in rungs and "classic" in rungs and "+ shadow rays" in rungs
        for r in rungs.values():
            for key in (
                "ssim",
                "flip",
                "hdr_flip",
                "relmse",
                "energy_ratio",
                "warm_ms",
                "cold_ms",
                "ssim_cost",
                "flip_cost",
                "what",
                "drops",
                "full_frame",
            ):
                assert r[key] is not None, (s["title"], r["name"], key)
            phys = rungs["physical"]
            assert r["over"] == "covered" and r["flip_cost"] == pytest.approx(r["flip"] - phys["flip"])
        named = set(rungs) | {x["name"] for x in s["ablation"]["left_out"]}
        assert {sw.name for sw in SWITCHES} <= named  # each switch measured or left out, with why
        assert all(x["reason"] for x in s["ablation"]["left_out"])

        points = s["accuracy"]["points"]
        assert {p["family"] for p in points} == {"local", "monte carlo", "noise floor"}
        mc = [p for p in points if p["family"] == "monte carlo"]
        assert mc[0]["spp"] == 1 and all(p["spp"] & (p["spp"] - 1) == 0 for p in mc)
        # a Monte Carlo reference's floor is its two halves (spp / 2 each, one pair); a
        # delta-light one's is 3 renders at its count as Mitsuba's sampler takes it
        from lightcheck import reference

        floor = points[-1]
        assert floor["family"] == "noise floor"
        if ref.get("noise"):
            assert (floor["spp"], floor["seeds"]) == (ref["spp"] // 2, 1)
            assert (floor["ssim_error"], floor["flip"]) == (ref["noise"]["ssim_error"], ref["noise"]["flip"])
            assert mc[-1]["spp"] <= floor["spp"]
        else:
            assert floor["spp"] == reference.effective_spp(ref["sampler"], ref["spp"])
        assert all(p["seeds"] == 3 and p["ssim_error_min"] <= p["ssim_error_max"] for p in mc)
        assert s["accuracy"]["matching_cost"]["noise_floor"] == points[-1]["ssim_error"]
        assert all(p["warm_ms"] > 0 and p["ssim_error"] is not None for p in points)
        assert "local" in s["accuracy"]["matching_cost"]
        for name, rel in s["images"].items():
            assert (built["out"] / rel).is_file(), (name, rel)
        assert s["timing_ms"]["total_ms"] > 0

    spot = rungs_of(report, "Pawns under a spot light")
    assert "hard spot cone" in spot
    hostile = rungs_of(report, HOSTILE_TITLE)
    assert "hard spot cone" not in hostile  # no spot light there: left out, with the reason
    approx = {a["name"]: a for a in report["approximations"]}
    assert {sw.name for sw in SWITCHES} <= set(approx)
    assert approx["hard spot cone"]["scenes_measured"] == 1
    assert approx["hard spot cone"]["max_flip_scene"] == "Pawns under a spot light"
    assert approx["no shadows"]["scenes_measured"] == 2
    assert approx["classic specular"]["mean_flip_cost"] is not None
    ranked = [a for a in approx.values() if a["scenes_measured"]]
    assert sorted(a["rank"] for a in ranked) == list(range(1, len(ranked) + 1))
    assert sorted(a["rank_hdr"] for a in ranked) == list(range(1, len(ranked) + 1))
    assert all(a["hdr_rank_figure"] == "hdr_flip" for a in approx.values())
    clamp = approx["clamp to [0, 1]"]
    if clamp["scenes_measured"]:  # clamping is not free on the HDR-aware figures
        assert clamp["mean_hdr_flip_cost"] > 0.005 and clamp["mean_energy_cost"] > 0.01

    timing = report["timing"]
    assert timing["this_run"]["total_ms"] > 0
    assert timing["this_run"]["cache"] == "cold" and timing["cold_run_ms"] > 0
    assert timing["this_run"]["references_rendered"] == 2


def rungs_of(report, title):
    scene = next(s for s in report["scenes"] if s["title"] == title)
    return {r["name"] for r in scene["ablation"]["rungs"]}


def test_scene_text_is_escaped(page):
    assert "<script>alert" not in page
    assert "<img src=x onerror" not in page and "<b>bold</b>" not in page
    assert "&lt;script&gt;alert(&#34;title&#34;)&lt;/script&gt; &amp; friends" in page
    assert "&lt;b&gt;bold&lt;/b&gt;" in page
    # the only scripts are the report's own, inline
    assert page.count("<script") == 1


def test_failing_scenes_come_first(page):
    summary = page[page.index('id="summary"') : page.index('id="pipeline"')]
    assert summary.index("Sphere &lt;script&gt;") < summary.index("Pawns under a spot light")
    cards = page[page.index('id="scenes"') :]
    assert cards.index("Sphere &lt;script&gt;") < cards.index("Pawns under a spot light")
    assert "FAIL" in summary


def test_every_referenced_image_exists_and_nothing_is_fetched(built, page):
    refs = _refs(page)
    assert len(refs.images) >= 2 * 7 + 1  # 5 maps + 2 charts (+ the flip's second image) per scene
    for src in refs.images:
        assert src and "://" not in src and not src.startswith("/"), src
        path = built["out"] / src
        assert path.is_file(), src
        assert path.read_bytes()[:8] == PNG_MAGIC, src
    assert not refs.scripts_with_src
    for href in refs.links:
        assert href.startswith("#"), href
        assert href[1:] in refs.ids, f"dangling link {href}"
    assert "http://" not in page and "https://" not in page


def test_the_page_states_the_pipeline_and_the_approximations(page, report):
    assert "Colour pipeline" in page and "FLIP and SSIM settings" in page
    assert page.count("Colour pipeline") == 1  # stated once, not per scene
    for a in report["approximations"]:
        assert a["name"] in page
    assert "approximations.png" in page


def _page_formulas(page: str) -> dict:
    """The approximations section's cards: name -> (the classic (or rung) line, the physical line)."""
    import html
    import re

    section = page[page.index('<section id="approximations">') : page.index('<section id="scenes">')]
    out = {}
    for article in section.split('<article class="approx"')[1:]:
        name = re.search(r"<h3>(?:<span class=\"rank\".*?</span>)?\s*(.*?)</h3>", article, re.S)
        formula = re.search(
            r'<div class="formula"><span class="label">(?:classic|rung):\s+</span>(.*?)\n'
            r'<span class="label">physical: </span>(.*?)</div>',
            article,
            re.S,
        )
        out[html.unescape(name.group(1).strip())] = tuple(html.unescape(f) for f in formula.groups())
    return out


def test_every_switch_on_the_page_prints_its_own_formula(page, report):
    """One source for every taught formula (issue 19): each card's two lines are the
    switch's ``formula`` (the derived entries': ``teaching.DERIVED``), in the page and in
    report.json."""
    from lightcheck.report.teaching import DERIVED
    from lightcheck.runs.ablate import SWITCHES

    shown = _page_formulas(page)
    want = {s.name: s.formula for s in SWITCHES} | {d["name"]: d["formula"] for d in DERIVED}
    assert shown == want
    assert {
        a["name"]: (a["classic_formula"], a["physical_formula"]) for a in report["approximations"]
    } == want
    # what the model computes (the copy the page read before said "(Kd + Ks) Ia" and "E = C")
    assert shown["ambient Ka*Ia"][1].startswith("Ia (Kd + Ks A(s, N.V))")
    assert shown["no attenuation"][0] == "E = C / d_ref^2"
    assert "N.V" in shown["no one-sided test"][0]


def test_every_output_naming_a_scene_says_its_format_and_preset(page, report):
    for entry in report["scenes"]:
        assert entry["comparison"]["scene_format"] == 2
        assert entry["comparison"]["preset"] == "classic"
        assert entry["local_config"].startswith("format 2, classic preset")
        assert f"<dd>{entry['local_config']}</dd>" in page  # the card's "local model" line


def _digest(folder: Path) -> dict:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize("when", ["ablation", "html"])
def test_an_interrupted_run_leaves_the_previous_report_whole(built, tmp_path, monkeypatch, when):
    import shutil

    from lightcheck.report import build, cards_cache, html
    from lightcheck.runs import ablate

    out = tmp_path / "reports" / "latest"
    shutil.copytree(built["out"], out)
    before = _digest(out)

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cards_cache, "take", lambda *args: None)  # measured, not from the cache
    monkeypatch.setattr(cards_cache, "take_measurement", lambda *args: None)
    if when == "ablation":
        monkeypatch.setattr(ablate, "scene_ladder", interrupt)  # after the first compare wrote
    else:
        monkeypatch.setattr(html, "render", interrupt)  # after every image is written
    with cache_at(built["cache"]), pytest.raises(KeyboardInterrupt):
        build(
            [scene_file(tmp_path / "s")],
            out,
            progress=False,
            resolution=tuple(int(v) for v in RESOLUTION.split("x")),
        )
    assert _digest(out) == before
    assert sorted(p.name for p in out.parent.iterdir()) == ["latest"]  # no temporary folder left


def test_a_second_run_replaces_the_report_and_keeps_the_timing_history(built, tmp_path):
    import shutil

    from lightcheck.report import build

    out = tmp_path / "latest"
    shutil.copytree(built["out"], out)
    (out / "stale.txt").write_text("from the previous run")
    with cache_at(built["cache"]):
        build([scene_file(tmp_path / "s")], out, progress=False, resolution=(64, 48))
    assert (out / "stale.txt").read_text() == "from the previous run"  # not the report's: kept (issue 25)
    report = json.loads((out / "report.json").read_text())
    assert [s["title"] for s in report["scenes"]] == [HOSTILE_TITLE]
    runs = report["timing"]["runs"]
    assert [r["cache"] for r in runs] == ["cold", "warm"]
    assert report["timing"]["cold_run_ms"] == runs[0]["total_ms"]
    assert report["timing"]["warm_run_ms"] == runs[1]["total_ms"]
    assert report["scenes"][0]["accuracy"]["monte_carlo"]["cached"] is True
    assert report["scenes"][0]["comparison"]["reference"]["cached"] is True


def test_failure_summary_for_the_pytest_plugin(tmp_path):
    from lightcheck.figures import metrics
    from lightcheck.report import failure_summary
    from lightcheck.store.result import Comparison, Threshold

    rng = np.random.default_rng(1)
    ref = rng.random((24, 32, 3), dtype=np.float32)
    m = metrics.compare(ref * 0.7, ref)
    bad = Comparison(
        "bad",
        title=HOSTILE_TITLE,
        description=HOSTILE_DESCRIPTION,
        local=ref * 0.7,
        reference=ref,
        metrics=m,
        thresholds=[Threshold("ssim", m.ssim, 0.999, True)],
        nodeid="tests/t.py::test[<x>]",
    )
    good = Comparison(
        "fine",
        local=ref,
        reference=ref,
        metrics=metrics.compare(ref, ref),
        thresholds=[Threshold("ssim", 1.0, 0.9, True)],
    )
    index = failure_summary([bad, good], tmp_path / "failures")
    page = index.read_text(encoding="utf-8")
    assert index == tmp_path / "failures" / "index.html"
    assert "<script>alert" not in page and "&lt;script&gt;" in page
    assert "test[&lt;x&gt;]" in page
    assert "fine" not in page  # passing cases are left out
    for src in _refs(page).images:
        assert (index.parent / src).is_file(), src
    assert failure_summary([good], tmp_path / "none").read_text().count("No failures") == 1


def test_failure_summary_shows_a_case_that_never_rendered(tmp_path):
    """A refused scene file has no images: its card still says why it failed."""
    from lightcheck.report import failure_summary
    from lightcheck.store.result import Comparison, Problem

    case = Comparison(
        "bad.toml",
        title="bad <scene>",
        problems=[
            Problem(
                Problem.SCENE_REFUSED, "scene file refused: bad.toml: camera.eye: required key is missing"
            )
        ],
    )
    assert not case.passed and case.status == "fail"
    page = failure_summary([case], tmp_path / "summary").read_text()
    assert "bad &lt;scene&gt;" in page and "required key is missing" in page
    assert "<img" not in page.split("<article", 1)[1]


def test_report_json_scenes_are_as_before_the_result_model(report):
    """Issue 10 changed how report.json is made, not what it says: every key and value the
    old code wrote (times, dates, paths and cache states aside) is still there, the same."""
    import report_baseline

    old = report_baseline.stable(json.loads(report_baseline.FIXTURE.read_text(encoding="utf-8")))
    diffs = report_baseline.differences(old, report_baseline.scenes_part(report))
    assert not diffs, "\n".join(diffs[:30])


def test_the_worst_approximation_is_read_by_rung_kind_not_name():
    from lightcheck.report.scene_card import worst_switch

    rungs = [
        {"name": "physical", "kind": "baseline", "flip_cost": 0.0},
        {"name": "no attenuation", "kind": "switch", "flip_cost": 0.02},
        {"name": "classic", "kind": "switch", "flip_cost": 0.05},  # a switch, whatever its name
        {"name": "+ local shadows", "kind": "extension", "flip_cost": 0.3},
        {"name": "everything", "kind": "total", "flip_cost": 0.4},
    ]
    assert worst_switch(rungs)["flip_cost"] == 0.05
    assert worst_switch(rungs[:1]) is None
