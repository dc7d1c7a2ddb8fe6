"""The page around the viewer, without a browser: the files it loads, its words, its chart titles."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import pytest

from report_helpers import build_once


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    b = build_once(tmp_path_factory)
    assert b["rc"] == 0, b["stderr"]
    return b


@pytest.fixture(scope="module")
def page(built):
    return (built["out"] / "index.html").read_text(encoding="utf-8")


class _Viewers(HTMLParser):
    def __init__(self):
        super().__init__()
        self.viewers, self.thumbs = [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "figure" and "viewer" in a.get("class", "").split():
            self.viewers.append(a)
        if tag == "button" and "thumb" in a.get("class", "").split():
            self.thumbs.append(a)


def test_every_viewer_and_thumbnail_points_at_linear_pixels_beside_the_page(built, page):
    from lightcheck.report import hdr

    parsed = _Viewers()
    parsed.feed(page)
    report = json.loads((built["out"] / "report.json").read_text(encoding="utf-8"))
    assert len(parsed.viewers) == len(report["scenes"]) == 2
    rungs = sum(
        len(s["ablation"]["rungs"]) + len(s["ablation"]["mistakes"]["rungs"]) for s in report["scenes"]
    )  # both ladders
    assert len(parsed.thumbs) == rungs + len(report["scenes"])  # every rung, and each scene's own
    keys = [v["data-hdr-a"] for v in parsed.viewers] + [v["data-hdr-b"] for v in parsed.viewers]
    keys += [t["data-hdr"] for t in parsed.thumbs]
    for key in keys:
        assert not key.startswith("/") and "://" not in key, key
        text = (built["out"] / key).read_text(encoding="ascii")
        m = re.fullmatch(r'lcHdr\(("[^"]*"), (\d+), (\d+), "([A-Za-z0-9+/=]+)"\);\n', text)
        assert m and json.loads(m.group(1)) == key, key  # the key the page waits for
        assert (int(m.group(2)), int(m.group(3))) == (64, 48)
    # the reference beside the page is the one report.json's figures were computed from
    import base64

    for v, s in zip(parsed.viewers, report["scenes"]):
        text = (built["out"] / v["data-hdr-b"]).read_text(encoding="ascii")
        image = hdr.decode_png(base64.b64decode(text.split('"')[-2]))
        assert image.shape == (48, 64, 3) and image.max() > 0


def test_the_header_fits_the_scenes_given(page):
    lede = page[page.index('class="lede"') : page.index("</p>", page.index('class="lede"'))]
    assert "Each of the 2 scene files given" in lede
    assert "of the library" not in lede


def test_each_figure_has_its_plain_words_next_to_its_settings(page):
    from lightcheck.figures.metrics import PIPELINE

    section = page[page.index('id="pipeline"') : page.index('id="approximations"')]
    articles = re.findall(r'<article class="meaning">(.*?)</article>', section, re.S)
    assert any("Covered pixels" in a for a in articles)  # where the figures are taken
    meanings = [a for a in articles if "Covered pixels" not in a]
    assert len(meanings) == 6
    for key, words in zip(("ssim", "flip", "hdr_flip", "psnr", "relmse", "energy_ratio"), meanings):
        settings = re.search(r'<p class="settings">(.*?)</p>', words, re.S).group(1)
        assert PIPELINE[key].split(";")[0].replace("<", "&lt;").replace(">", "&gt;")[:20] in settings, key
        assert len(re.sub(r"<[^>]+>", "", words)) > 300, key  # a paragraph, not a label
    assert "0.95" in meanings[0] and "0.1" in meanings[1]
    assert "sigma=1.5" in meanings[0]  # the exact settings, beside the words


def test_chart_titles_are_never_cut(tmp_path, monkeypatch):
    from lightcheck.report import charts

    figures = []
    fit = charts.fit_title

    def spy(fig, text, fontsize):
        fit(fig, text, fontsize)
        figures.append(fig)

    monkeypatch.setattr(charts, "fit_title", spy)
    rows = [
        {"name": n, "ssim_cost": c, "flip_cost": c}
        for n, c in (("physical", 0.0), ("gouraud shading", 0.01), ("classic", 0.05))
    ]
    long = "Phong and Blinn-Phong highlights on six spheres of rising shininess"
    charts.ablation_chart(
        rows, tmp_path / "a.png", f"{long}: cost of each approximation vs the physical preset"
    )
    entries = [
        {
            "name": "gouraud shading",
            "scenes_measured": 1,
            "mean_flip_cost": 0.01,
            "max_flip_cost": 0.02,
            "mean_ssim_cost": 0.01,
            "max_ssim_cost": 0.02,
        }
    ]
    charts.library_chart(entries, tmp_path / "b.png")
    assert len(figures) == 2 and (tmp_path / "a.png").is_file()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for fig in figures:
        renderer = FigureCanvasAgg(fig).get_renderer()  # plt.close took the figure's own canvas
        box = fig._suptitle.get_window_extent(renderer)
        assert box.x0 >= 0 and box.x1 <= fig.bbox.width, (box, fig.bbox)
        assert box.y1 <= fig.bbox.height
    assert "\n" in figures[0]._suptitle.get_text()  # it had to wrap
