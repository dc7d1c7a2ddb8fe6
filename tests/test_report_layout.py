"""The report's layout at 1024, 1280 and 1600 px: no two texts of a card overlap, in the page
or in its charts (issue 24).

The report is small and has what overlapped before: the GLSL example (docs/examples/glsl,
a ``[glsl]`` table: the figures table's GLSL column, and a ladder of mistakes) and the
library's spot light scene (a failing card, an ablation chart beside a long ladder), both
at 96x72, where the viewer's "fit" is larger than some zooms. References and measured
cards go to the suite's cache (conftest), so a second run only draws the page.

Checks (tests/layout_helpers.py): in Chromium, every text node's line boxes and every
picture of a card, the summary, the figure meanings and the approximations' entries, pair
by pair; in matplotlib, the renderer's extents of each chart's tick labels, axis labels,
titles and legends. Each check is shown to fail on a page or chart that overlaps (the
old grid layout put back on this page; crowded ticks), so a pass means something.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil

import pytest

from conftest import ROOT, VARIANT
from layout_helpers import chart_overlaps, page_overlaps, tick_labels
from report_helpers import library_copy
from test_browser import ARGS, chromium

WIDTHS = (1024, 1280, 1600)
EXAMPLES = ROOT / "docs" / "examples" / "glsl"
SIZE = (96, 72)

pytestmark = pytest.mark.slow  # a report build and Chromium at three widths (~20 s)


def build_report(folder, *extra) -> dict:
    """``lightcheck report`` (through the CLI, in this process) of the GLSL example and the
    library's spot light scene at 96x72 into ``folder/report``; its report.json."""
    from lightcheck.cli import main

    scenes = folder / "scenes"
    scenes.mkdir(parents=True, exist_ok=True)
    for name in ("ellipsoid.toml", "blinn_phong.vert", "blinn_phong.frag"):
        shutil.copy(EXAMPLES / name, scenes / name)
    library_copy(scenes)
    out = folder / "report"
    stderr = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
        rc = main(
            [
                "--variant",
                VARIANT,
                "report",
                str(scenes),
                "--resolution",
                "x".join(map(str, SIZE)),
                "--out",
                str(out),
                "--quiet",
                *extra,
            ]
        )
    assert rc == 0, stderr.getvalue()[-3000:]
    return {"out": out, "report": json.loads((out / "report.json").read_text(encoding="utf-8"))}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return build_report(tmp_path_factory.mktemp("layout"))


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=ARGS)
        yield b
        b.close()


def open_page(browser, built, width):
    page = browser.new_page(viewport={"width": width, "height": 900}, device_scale_factor=1)
    page.goto((built["out"] / "index.html").resolve().as_uri())
    page.wait_for_function("document.getElementById('lc-status').dataset.loaded === 'true'")
    return page


@pytest.mark.parametrize("width", WIDTHS)
def test_no_two_texts_of_a_card_overlap(browser, built, width):
    page = open_page(browser, built, width)
    try:
        # what used to overlap is on the page
        assert page.locator("#ellipsoid th.glsl").count() == 1  # the figures table's GLSL column
        assert page.locator("#ellipsoid .card-numbers p.hint").count() == 1  # "Covered pixels ..."
        assert page.locator(".ablation-body img.chart").count() >= 3  # both cards, and the mistakes
        assert page.locator("section.accuracy img.chart").count() == 2
        assert page.locator(".ablation-body img.chart").first.evaluate("i => i.naturalWidth") > 0
        assert page_overlaps(page) == []
    finally:
        page.close()


def test_the_page_check_sees_an_overlap(browser, built):
    """The old layout (two grid columns of fixed shares) put back on this page overlaps: the
    figures table with its GLSL column runs under the facts beside it, the ladder under its
    chart. (On the page as it was, the GLSL column ran under the "Covered pixels" note.)"""
    page = open_page(browser, built, 1024)
    try:
        page.add_style_tag(
            content=".card-numbers { display: grid; grid-template-columns: minmax(0, 1.05fr) minmax(0, 1fr); }"
            ".ablation-body { display: grid; grid-template-columns: minmax(0, 1.25fr) minmax(0, 1fr); }"
        )
        found = page_overlaps(page)
        assert any("td.num.glsl" in line for line in found), found  # the GLSL column under the facts
        assert any("img.chart overlaps" in line or "overlaps img.chart" in line for line in found), found
        # and text on text with nothing else about it
        page.set_content(
            "<article class='card' id='t'><p style='position:absolute;top:10px'>one line of text</p>"
            "<p style='position:absolute;top:14px;left:30px'>another</p><p>far below</p></article>"
        )
        found = page_overlaps(page)
        assert len(found) == 1 and "'one line of text' overlaps p 'another'" in found[0], found
    finally:
        page.close()


@pytest.mark.parametrize("width", WIDTHS)
def test_no_zoom_is_smaller_than_fit(browser, built, width):
    """At 96x72 "fit" shows the image at 4-6x: it says so, and a zoom no larger is disabled."""
    page = open_page(browser, built, width)
    try:
        fig = page.locator("#viewer-ellipsoid")
        fig.scroll_into_view_if_needed()
        page.wait_for_selector("#viewer-ellipsoid[data-ready=true]", timeout=20_000)
        canvas = fig.locator(".flip canvas.a")
        fit_width = canvas.bounding_box()["width"]
        scale = fit_width / SIZE[0]
        assert scale > 4  # 1x, 2x and 4x are all smaller than fit here
        assert fig.locator("[data-zoom='fit']").inner_text() == f"fit ({scale:.1f}\u00d7)"
        enabled = []
        for button in fig.locator("[data-zoom]:not([data-zoom='fit'])").all():
            zoom = int(button.get_attribute("data-zoom"))
            assert button.is_disabled() == (zoom <= scale), (zoom, scale)
            if button.is_enabled():
                enabled.append(zoom)
        assert enabled and min(enabled) > scale
        fig.locator(f"[data-zoom='{min(enabled)}']").click()
        assert canvas.bounding_box()["width"] == pytest.approx(min(enabled) * SIZE[0])
        assert canvas.bounding_box()["width"] > fit_width
    finally:
        page.close()


def drawn_figures(monkeypatch, report, folder) -> dict:
    """Every chart of ``report`` drawn again from its report.json, as matplotlib Figures."""
    from lightcheck import accuracy
    from lightcheck.report import charts

    figures = {}
    real = charts.save

    def keep(fig, path, dpi):
        real(fig, path, dpi)
        figures[path.name] = fig

    monkeypatch.setattr(charts, "save", keep)
    for e in report["scenes"]:
        points = [accuracy.Point(**p) for p in e["accuracy"]["points"]]
        name, acc = e["id"], e["accuracy"]
        charts.accuracy_chart(points, folder / f"{name}-accuracy.png", e["title"], acc["matching_cost"])
        charts.ablation_chart(e["ablation"]["rungs"], folder / f"{name}-ablation.png", e["title"])
        charts.ablation_chart(e["ablation"]["mistakes"]["rungs"], folder / f"{name}-mistakes.png", e["title"])
    charts.library_chart(report["approximations"], folder / "library.png")
    return figures


def test_no_two_texts_of_a_chart_overlap(built, monkeypatch, tmp_path):
    figures = drawn_figures(monkeypatch, built["report"], tmp_path)
    assert len(figures) == 3 * len(built["report"]["scenes"]) + 1, sorted(figures)
    for name, fig in figures.items():
        assert chart_overlaps(fig) == [], name
        for ax in fig.axes:
            for axis in (ax.xaxis, ax.yaxis):
                texts = [t.get_text() for t in tick_labels(axis)]
                assert not any("$" in t or "mathdefault" in t for t in texts), (name, texts)
        if "accuracy" in name:  # both log axes of both panels are labelled
            assert all(len(tick_labels(a)) >= 2 for ax in fig.axes for a in (ax.xaxis, ax.yaxis)), name


def test_one_draw_is_savefigs_pixels_where_labels_were_thinned_or_not(tmp_path):
    """``charts.save``'s one draw after ``fit_ticks`` gives ``savefig``'s pixels on a plain
    chart (4 bins) and where ``fit_ticks`` thinned the labels (40 bins, one try). The draw
    lays the figure out again before it paints: constrained layout is not a fixed point, and
    painting the layout ``fit_ticks`` computed (a fifth less time per chart) moved labels by
    a few pixels in both (docs/benchmarks.md, "The fifth pass (seventh round)")."""
    import numpy as np
    from matplotlib import ticker
    from PIL import Image

    from lightcheck.report import charts

    def chart(bins):
        fig, axes = charts._figure(3.0, 2.0)
        for ax in axes:
            ax.plot(np.arange(100.0), np.arange(100.0) * 1e6)
            ax.yaxis.set_major_locator(ticker.MaxNLocator(nbins=bins))
            ax.xaxis.set_major_locator(ticker.MaxNLocator(nbins=bins))
        charts.fit_ticks(fig, 100, tries=1)
        return fig

    for bins in (40, 4):
        charts.save(chart(bins), tmp_path / "once.png", 100)
        chart(bins).savefig(tmp_path / "savefig.png", dpi=100)
        one, two = (np.asarray(Image.open(tmp_path / f"{n}.png")) for n in ("once", "savefig"))
        assert one.shape == two.shape and np.array_equal(one, two), bins


def test_a_narrow_time_span_gets_plain_labels_that_fit(monkeypatch, tmp_path):
    """The case of the issue: Monte Carlo from 3 to 9 ms, less than a decade, was labelled
    3x10^0 4x10^0 6x10^0 on top of each other."""
    from lightcheck.accuracy import Point
    from lightcheck.report import charts

    figures = []
    real = charts.save
    monkeypatch.setattr(charts, "save", lambda fig, path, dpi: (figures.append(fig), real(fig, path, dpi)))
    points = [
        Point("direct", "monte carlo", spp, ms, err, err / 2, 3)
        for spp, ms, err in ((1, 3.1, 0.3), (2, 3.9, 0.2), (4, 5.2, 0.1), (8, 6.8, 0.06), (16, 8.9, 0.03))
    ]
    points += [
        Point("local phong", "local", 1, 4.4, 0.05, 0.04),
        Point("noise floor", "noise floor", 64, 1, 0.004, 0.002),
    ]
    charts.accuracy_chart(points, tmp_path / "a.png", "a narrow span")
    (fig,) = figures
    assert chart_overlaps(fig) == []
    for ax in fig.axes:
        shown = [t.get_text() for t in tick_labels(ax.xaxis)]
        assert len(shown) >= 3 and all(t.replace(".", "").isdigit() for t in shown), shown


def test_the_chart_check_sees_an_overlap():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3, 2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.set_xticks(range(40))
    ax.set_xticklabels([f"label {i}" for i in range(40)])
    assert any("label" in line for line in chart_overlaps(fig))


def test_tick_text_is_plain():
    from lightcheck.report.charts import LogTicks, tick_text

    assert [tick_text(v) for v in (0.002, 0.05, 3.0, 40.0, 1e-5, 2e-6, 1e6)] == [
        "0.002",
        "0.05",
        "3",
        "40",
        "10\u207b\u2075",
        "2\u00d710\u207b\u2076",
        "10\u2076",
    ]
    ticks = LogTicks()
    assert ticks.tick_values(0.5, 500) == pytest.approx([1, 10, 100])
    assert ticks.tick_values(0.015, 0.3) == pytest.approx([0.02, 0.05, 0.1, 0.2])
    narrow = ticks.tick_values(3, 9)  # under a decade: round numbers, evenly spaced
    assert len(narrow) >= 3 and all(3 <= t <= 9 for t in narrow)
