"""The report in a real browser: Playwright drives the system Chromium over the page from disk.

Chromium is the Debian package ``chromium`` (``scripts/bootstrap.sh`` installs
it), Playwright for Python the driver (a test dependency; no browser
download). Without Chromium these tests fail: a report nobody has opened in a
browser is not tested.

What is checked, on the small shared report of ``report_helpers`` (two
scenes at 64x48): every image loads and nothing errs; the viewer flips; its
exposure changes the canvas pixels as ``sRGB(clip(linear * 2^stops))`` does
and brings a clipped highlight back; zoom shows image pixels as blocks of
equal screen pixels; the readout shows the linear values of the renders;
a rung thumbnail opens in the viewer.
"""

from __future__ import annotations

import io
import json
import shutil

import numpy as np
import pytest

from report_helpers import RESOLUTION, build_once, cache_at

ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
]
WIDTH, HEIGHT = (int(v) for v in RESOLUTION.split("x"))
VIEWER = "#viewer-hostile"  # the card of report_helpers' own scene (hostile.toml)


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.fail(
            "Chromium is not installed: the browser tests need it "
            "(as root: apt-get install -y chromium; scripts/bootstrap.sh installs it)",
            pytrace=False,
        )
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    b = build_once(tmp_path_factory)
    assert b["rc"] == 0, b["stderr"]
    return b


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=ARGS)
        yield b
        b.close()


class Page:
    """A page of the report, with every console error and page error it produced."""

    def __init__(self, browser, url):
        # 1024 wide: the 64x48 image fits its pane at about 7x, so 8x is a zoom (a zoom no larger
        # than fit is disabled, tests/test_report_layout.py)
        self.page = browser.new_page(viewport={"width": 1024, "height": 1000}, device_scale_factor=1)
        self.problems = []
        self.page.on(
            "console",
            lambda m: (
                self.problems.append(f"console.{m.type}: {m.text}")
                if m.type in ("error", "warning")
                else None
            ),
        )
        self.page.on("pageerror", lambda e: self.problems.append(f"page error: {e}"))
        self.page.on("requestfailed", lambda r: self.problems.append(f"request failed: {r.url}"))
        self.page.goto(url)
        self.page.wait_for_function("document.getElementById('lc-status').dataset.loaded === 'true'")

    def viewer(self, selector=VIEWER):
        fig = self.page.locator(selector)
        fig.scroll_into_view_if_needed()
        self.page.wait_for_selector(f"{selector}[data-ready=true]", timeout=20_000)
        return fig

    def pixels(self, selector: str) -> np.ndarray:
        """A canvas's pixels as ``H x W x 3`` uint8, read back with getImageData."""
        # read a copy (a canvas made for reading back), not the page's canvas itself
        data = self.page.evaluate(
            """sel => { const c = document.querySelector(sel);
            const copy = document.createElement('canvas'); copy.width = c.width; copy.height = c.height;
            const ctx = copy.getContext('2d', {willReadFrequently: true}); ctx.drawImage(c, 0, 0);
            const d = ctx.getImageData(0, 0, c.width, c.height);
            return [d.width, d.height, Array.from(d.data)]; }""",
            selector,
        )
        w, h, flat = data
        return np.asarray(flat, dtype=np.uint8).reshape(h, w, 4)[..., :3]

    def clean(self):
        status = self.page.locator("#lc-status")
        errors = json.loads(status.get_attribute("data-errors"))
        assert errors == [], f"errors on the page: {errors}"
        assert self.problems == [], f"console: {self.problems}"


@pytest.fixture
def page(browser, built):
    p = Page(browser, (built["out"] / "index.html").resolve().as_uri())
    yield p
    p.page.close()


def png(path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"))


def srgb8(linear) -> np.ndarray:
    from lightcheck.figures.colormaps import srgb8 as encode

    return encode(np.asarray(linear, dtype=np.float32)).astype(int)


@pytest.fixture(scope="module")
def renders(built):
    """The hostile scene's local render and its cached reference (the EXR), at the report's size."""
    from lightcheck import scenes
    from lightcheck.runs.compare import compare
    from lightcheck.store.storage import read_exr

    path = built["scene"]
    scene = scenes.with_overrides(scenes.load(path), {"camera.resolution": [WIDTH, HEIGHT]}, name=path.name)
    report = json.loads((built["out"] / "report.json").read_text(encoding="utf-8"))
    entry = next(s for s in report["scenes"] if s["id"] == "hostile")
    exr = built["cache"] / "reference" / f"{entry['comparison']['reference']['key']}.exr"
    with cache_at(built["cache"]):
        c = compare(scene, repeats=1)
    reference = read_exr(exr)
    assert np.array_equal(reference, c.reference)
    return {"local": c.local, "reference": reference, "entry": entry}


def test_every_image_loads_and_nothing_errs(page, built):
    status = page.page.locator("#lc-status")
    assert json.loads(status.get_attribute("data-broken")) == []
    assert int(status.get_attribute("data-images")) >= 2 * 7
    for fig in page.page.locator("figure.viewer").all():  # every viewer decodes its pixels
        page.viewer(f"#{fig.get_attribute('id')}")
    page.clean()
    shot = built["root"] / "screenshot.png"
    page.page.screenshot(path=str(shot), full_page=True)
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
    print(f"screenshot: {shot}")


def opacity(page, selector) -> str:
    return page.page.eval_on_selector(selector, "e => getComputedStyle(e).opacity")


def test_the_viewer_flips_on_hover_and_click(page):
    fig = page.viewer()
    flip, b = f"{VIEWER} .flip", f"{VIEWER} .flip canvas.b"
    page.page.mouse.move(0, 0)
    assert opacity(page, b) == "0"  # the local image
    fig.locator(".flip").hover()
    assert opacity(page, b) == "1"  # hover shows the reference
    fig.locator(".flip").click()
    assert opacity(page, b) == "1" and fig.locator(".flip").get_attribute("aria-pressed") == "true"
    fig.locator(".flip").click()
    assert opacity(page, b) == "0"
    page.page.mouse.move(0, 0)
    fig.locator(".hover-on").uncheck()  # hover flipping off: the pointer no longer flips
    fig.locator(".flip").hover()
    assert opacity(page, b) == "0" and "showing-b" not in fig.get_attribute("class")
    assert fig.locator(".lbl-a").is_visible() and not fig.locator(".lbl-b").is_visible()
    fig.locator(".flip").click()  # clicks still do
    assert opacity(page, b) == "1" and fig.locator(".lbl-b").is_visible()
    assert page.page.locator(flip).get_attribute("aria-pressed") == "true"
    page.clean()


def test_exposure_tone_maps_the_linear_pixels(page, built, renders):
    fig = page.viewer()
    ref, local = renders["reference"], renders["local"]
    canvas_b, canvas_a = f"{VIEWER} .flip canvas.b", f"{VIEWER} .flip canvas.a"
    at_zero = page.pixels(canvas_b)
    # at 0 stops the canvas is the sRGB PNG (float16 rounding: at most one code value)
    assert np.abs(at_zero.astype(int) - png(built["out"] / "scenes/hostile/reference.png")).max() <= 1
    assert np.abs(page.pixels(canvas_a).astype(int) - srgb8(local)).max() <= 1

    clipped = ref.max(axis=-1) > 1.5  # highlights above display white: clipped at 0 stops
    assert clipped.sum() >= 3, "the test scene should have a highlight above 1"
    assert (at_zero[clipped].max(axis=-1) == 255).all()
    fig.locator("input.exp").fill("-3")
    assert fig.locator(".exp-value").inner_text() == "-3.00"
    darker = page.pixels(canvas_b).astype(int)
    assert np.abs(darker - srgb8(ref / 8.0)).max() <= 1
    assert (darker[clipped].max(axis=-1) < 255).mean() > 0.5  # the highlight's shape comes back
    side = page.pixels(f"{VIEWER} .side canvas.b")
    assert np.array_equal(side, darker)  # one exposure for both panes

    fig.locator("input.exp").fill("2")
    brighter = page.pixels(canvas_a).astype(int)
    assert np.abs(brighter - srgb8(local * 4.0)).max() <= 1
    lit = (local.max(axis=-1) > 0.01) & (local.max(axis=-1) < 0.2)
    assert lit.any() and (brighter[lit].sum(-1) > srgb8(local)[lit].sum(-1)).all()

    fig.locator(".exp-reset").click()
    assert fig.locator(".exp-value").inner_text() == "+0.00"
    assert np.array_equal(page.pixels(canvas_b), at_zero)
    page.clean()


def test_zoom_shows_single_pixels(page):
    from PIL import Image

    zoom = 8
    fig = page.viewer()
    assert float(fig.get_attribute("data-fit-scale")) < zoom  # 8x is larger than fit here
    fig.locator(f"[data-zoom='{zoom}']").click()
    canvas, stage = fig.locator(".flip canvas.a"), fig.locator(".stage").first
    box = canvas.bounding_box()
    assert (round(box["width"]), round(box["height"])) == (zoom * WIDTH, zoom * HEIGHT)
    stage.evaluate("s => { s.scrollLeft = 0; s.scrollTop = 0; }")
    page.page.mouse.move(0, 0)
    box, view, label = canvas.bounding_box(), stage.bounding_box(), fig.locator(".flip-label").bounding_box()
    shot = np.asarray(Image.open(io.BytesIO(page.page.screenshot())).convert("RGB")).astype(int)
    pixels = page.pixels(f"{VIEWER} .flip canvas.a").astype(int)
    checked = 0
    for i in range(HEIGHT):
        for j in range(WIDTH):
            # the screen pixels inside image pixel (i, j), one pixel in from its edges
            top, left = box["y"] + zoom * i, box["x"] + zoom * j
            if top + zoom > view["y"] + view["height"] - 4 or left + zoom > view["x"] + view["width"] - 4:
                continue  # scrolled out of the stage (or under its rounded corner)
            if top < label["y"] + label["height"] and left < label["x"] + label["width"]:
                continue  # under the "local model" label
            r0, c0 = int(np.ceil(top)) + 1, int(np.ceil(left)) + 1
            block = shot[r0 : r0 + zoom - 3, c0 : c0 + zoom - 3]
            # nearest neighbour: one colour per image pixel, that of the canvas (no blur)
            assert (block == block[0, 0]).all(), f"image pixel ({j}, {i}) is not one colour on screen"
            assert np.abs(block[0, 0] - pixels[i, j]).max() <= 1, (i, j)
            checked += 1
    assert checked > 0.5 * WIDTH * HEIGHT, checked
    assert len({tuple(p) for p in pixels.reshape(-1, 3)}) > 20  # not a flat image
    fig.locator("[data-zoom='fit']").click()
    assert canvas.bounding_box()["width"] > 4 * WIDTH  # fit: the width of the pane again
    page.clean()


def test_the_readout_gives_the_linear_values(page, renders):
    fig = page.viewer()
    fig.locator("[data-zoom='8']").click()
    ref, local = renders["reference"], renders["local"]
    lum = ref.mean(axis=-1)
    brightest = tuple(int(v) for v in np.unravel_index(np.argmax(lum), lum.shape))
    for y, x in [brightest, (HEIGHT // 2 + 3, WIDTH // 2 - 5)]:
        stage = fig.locator(".stage").first
        stage.evaluate(
            "(s, xy) => { s.scrollLeft = Math.max(0, xy[0] * 8 - 100); "
            "s.scrollTop = Math.max(0, xy[1] * 8 - 100); }",
            [int(x), int(y)],
        )
        box = fig.locator(".flip canvas.a").bounding_box()
        page.page.mouse.move(box["x"] + 8 * x + 4, box["y"] + 8 * y + 4)
        readout = fig.locator(".readout")
        assert (int(readout.get_attribute("data-x")), int(readout.get_attribute("data-y"))) == (x, y)
        shown_a = np.array(json.loads(readout.get_attribute("data-a")))
        shown_b = np.array(json.loads(readout.get_attribute("data-b")))
        # float16 beside the page: relative error at most 2^-11
        np.testing.assert_allclose(shown_a, local[y, x], rtol=1e-3, atol=1e-6)
        np.testing.assert_allclose(shown_b, ref[y, x], rtol=1e-3, atol=1e-6)
        text = readout.inner_text()
        assert f"pixel ({x}, {y})" in text
        written = [float(v) for v in text.split("reference:")[1].split()]  # 4 significant digits
        np.testing.assert_allclose(written, ref[y, x], rtol=2e-3, atol=1e-6)
    assert ref[brightest].max() > 1  # a value no PNG holds
    page.clean()


def test_a_rung_thumbnail_opens_in_the_viewer(page, built, renders):
    fig = page.viewer()
    ablation = renders["entry"]["ablation"]
    rungs = [r["name"] for r in ablation["rungs"]]  # the approximations ladder
    rungs += [r["name"] for r in ablation["mistakes"]["rungs"]]  # then the mistakes ladder
    assert "naive" in rungs
    thumbs = page.page.locator(f".thumb[data-viewer='{VIEWER[1:]}']")
    assert thumbs.count() == len(rungs) + 1  # the scene's own model, then every rung of both
    names = [t.get_attribute("data-name") for t in thumbs.all()]
    assert names == ["local model", *rungs]
    for t in thumbs.all():  # each thumbnail is a picture that loaded
        src = t.locator("img").get_attribute("src")
        assert (built["out"] / src).is_file() and t.locator("img").evaluate("i => i.naturalWidth") == WIDTH
    rung = "gouraud shading"
    thumb = thumbs.nth(names.index(rung))
    thumb.click()
    page.page.wait_for_function(f"document.querySelector('{VIEWER}').dataset.nameA === '{rung}'")
    assert "on" in thumb.get_attribute("class").split()
    assert fig.locator(".lbl-a").inner_text().strip() == rung
    shown = page.pixels(f"{VIEWER} .flip canvas.a").astype(int)
    assert np.abs(shown - png(built["out"] / thumb.locator("img").get_attribute("src"))).max() <= 1
    assert np.abs(shown - srgb8(renders["local"])).max() > 10  # not the scene's own model
    fig.locator("input.exp").fill("1")  # the exposure applies to the rung too
    assert page.pixels(f"{VIEWER} .flip canvas.a").sum() > shown.sum()
    thumbs.nth(0).click()  # back to the scene's model
    page.page.wait_for_function(f"document.querySelector('{VIEWER}').dataset.nameA === 'local model'")
    page.clean()
