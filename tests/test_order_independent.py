"""One reference per scene, one ladder, one headline (issue 19, items 4-6).

- a figure does not depend on which command filled the reference cache first;
- ``lightcheck ablate --json`` and the report's ablation give the same figures;
- a single figure shown is the covered one, and says so (CLI, API, page);
- the plugin says when it took the reference from the cache.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
from pathlib import Path

import pytest

from lightcheck.cli import main

#: ambient light: a Monte Carlo reference that converges by measurement
SCENE = """
title = "order sphere"
format = 2
[camera]
eye = [0.0, 0.6, 4.0]
target = [0.0, 0.0, 0.0]
fov = 35.0
resolution = [32, 24]
spp = 2
[materials.m]
kd = [0.6, 0.4, 0.3]
ks = [0.3, 0.3, 0.3]
shininess = 20.0
[[objects]]
shape = "sphere"
detail = 16
material = "m"
translate = [0.0, 0.3, 0.0]
scale = [0.7, 0.7, 0.7]
[[objects]]
shape = "plane"
material = "m"
translate = [0.0, -0.4, 0.0]
scale = [2.0, 1.0, 2.0]
[[lights]]
type = "point"
position = [2.0, 2.0, 3.0]
color = [6.0, 6.0, 6.0]
[ambient]
color = [0.2, 0.2, 0.2]
"""


@contextlib.contextmanager
def cache_at(path: Path):
    old = os.environ.get("LIGHTCHECK_CACHE")
    os.environ["LIGHTCHECK_CACHE"] = str(path)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("LIGHTCHECK_CACHE", None)
        else:
            os.environ["LIGHTCHECK_CACHE"] = old


def run(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["--variant", "llvm_ad_rgb", *map(str, argv)])
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def scene_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("order") / "order.toml"
    path.write_text(SCENE, encoding="utf-8")
    return path


def _untimed(text: str) -> list[str]:
    """compare's lines without its times (cold, warm, render ms vary from run to run)."""
    return [line for line in text.splitlines() if not re.search(r"\bms\b| s\)", line)]


def test_compare_then_ablate_then_compare_prints_the_same(scene_path, tmp_path):
    with cache_at(tmp_path / "cache"):
        rc1, first, _ = run("compare", scene_path)
        rc2, _, _ = run("ablate", scene_path, "--repeats", "1", "--json")
        rc3, again, _ = run("compare", scene_path)
        rc4, as_json, _ = run("compare", scene_path, "--json")
    assert rc2 == 0 and rc1 == rc3 == rc4
    assert "covered" in first and _untimed(first) == _untimed(again), (first, again)
    reference = json.loads(as_json)["reference"]
    assert reference["noise"]["local_error"] is not None  # converged to the scene's own error
    assert reference["cached"]
    # from an empty cache the other way round: ablate first, then compare, the same figures
    with cache_at(tmp_path / "other"):
        run("ablate", scene_path, "--repeats", "1", "--json")
        _, other, _ = run("compare", scene_path)
    assert _untimed(other) == _untimed(first)


def _figures(rung: dict) -> dict:
    """A rung's figures (no times)."""
    return {k: v for k, v in rung.items() if not k.endswith("_ms")}


@pytest.fixture(scope="module")
def ablated_and_reported(scene_path, tmp_path_factory):
    root = tmp_path_factory.mktemp("ladders")
    with cache_at(root / "cli-cache"):
        rc, text, _ = run("ablate", scene_path, "--repeats", "1", "--json")
        assert rc == 0
        _, table, _ = run("ablate", scene_path, "--repeats", "1")
    with cache_at(root / "report-cache"):  # its own empty cache: both measure from scratch
        rc, _, err = run("report", scene_path, "--out", root / "report", "--repeats", "1")
        assert rc == 0, err
    data = json.loads((root / "report" / "report.json").read_text(encoding="utf-8"))
    page = (root / "report" / "index.html").read_text(encoding="utf-8")
    return json.loads(text), table, data["scenes"][0], page


def test_ablate_json_and_the_report_ablation_give_the_same_figures(ablated_and_reported):
    cli, _, entry, _ = ablated_and_reported
    report = entry["ablation"]
    assert [r["name"] for r in cli["rungs"]] == [r["name"] for r in report["rungs"]]
    assert [_figures(r) for r in cli["rungs"]] == [_figures(r) for r in report["rungs"]]
    assert cli["leftover"] == report["leftover"] and cli["leftover"]  # the halves' noise floor
    assert [_figures(r) for r in cli["mistakes"]["rungs"]] == [
        _figures(r) for r in report["mistakes"]["rungs"]
    ]
    assert cli["reference"]["spp"] == entry["comparison"]["reference"]["spp"]


def test_the_ablate_table_shows_the_covered_figures_and_says_so(ablated_and_reported):
    cli, table, _, _ = ablated_and_reported
    lines = table.splitlines()
    assert "-- approximations, on top of physical (figures over the covered pixels)" in lines
    for rung in cli["rungs"]:
        row = next(line for line in lines if line.startswith(f"{rung['name']:40s} "))
        ssim, flip = (float(v) for v in row[40:].split()[:2])
        assert rung["over"] == "covered"
        assert ssim == pytest.approx(rung["ssim"], abs=6e-5)
        assert flip == pytest.approx(rung["flip"], abs=6e-5)
    assert any(abs(r["full_frame"]["ssim"] - r["ssim"]) > 1e-3 for r in cli["rungs"])  # they differ


def test_the_page_thumbnails_show_the_covered_figures_labelled(ablated_and_reported):
    cli, _, entry, page = ablated_and_reported
    thumbs = re.findall(
        r'<span class="thumb-name">([^<]*)</span>\s*<span class="thumb-figs">'
        r"([^<]*)</span>",
        page,
    )
    assert thumbs
    for name, figs in thumbs:
        assert figs.startswith("covered SSIM "), (name, figs)
    by_name = {r["name"]: r for r in cli["rungs"]}
    for name, figs in thumbs:
        if name in by_name and by_name[name]["kind"] == "baseline":
            value = float(figs.split()[2])
            assert value == pytest.approx(by_name[name]["ssim"], abs=6e-4)


def test_the_api_names_covered_and_full_frame(scene_path, tmp_path):
    import lightcheck

    with cache_at(tmp_path / "cache"):
        result = lightcheck.compare(scene_path, repeats=1)
    m = result.metrics
    assert m.headline is m.covered and m.full_frame is m.full
    # the scalars are the headline, as the JSON's top level is; the full frame is named so
    assert m.over == "covered" and result.as_dict()["metrics"]["over"] == "covered"
    assert m.ssim == m.covered.ssim != m.full_frame.ssim
    assert (m.flip, m.energy_ratio) == (m.covered.flip, m.covered.energy_ratio)
    assert result.as_dict()["metrics"]["ssim"] == pytest.approx(m.ssim)
    ssim_check = next(t for t in result.thresholds if t.metric == "ssim") if result.thresholds else None
    if ssim_check is not None:
        assert ssim_check.value == m.headline.ssim


def test_the_plugin_says_a_cached_reference_was_cached(scene_path, tmp_path):
    from lightcheck.runs import regression

    options = regression.SceneOptions(goldens_dir=tmp_path / "goldens")
    with cache_at(tmp_path / "cache"):
        first = regression.scene_case(scene_path, options)
        second = regression.scene_case(scene_path, options)
    assert any("rendered the reference" in n for n in first.notes), first.notes
    note = next(n for n in second.notes if "reference golden" in n)
    assert "took the reference from the reference cache" in note and "rendered" not in note
