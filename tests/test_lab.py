"""``lightcheck lab``: the server, its guard, its render loop, and the page in the system Chromium.

The server is started and stopped inside the tests (port 0, a thread), on the
library's specular_spheres.toml at 64x48 with a 3-pass Monte Carlo reference
(its ambient light makes the reference Monte Carlo). Playwright drives the
Debian Chromium (as tests/test_browser.py does; no browser download).
"""

from __future__ import annotations

import asyncio
import http.client
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from lightcheck import localmodel, scenes
from lightcheck.cli import main
from lightcheck.lab import Lab, controls, engine
from lightcheck.localmodel import config as local_config
from test_browser import ARGS, chromium

SCENE = scenes.LIBRARY_DIR / "specular_spheres.toml"
SIZE = (64, 48)
SHININESS = "materials.phong8.shininess"


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    out = tmp_path_factory.mktemp("lab") / "saved.toml"
    server = Lab(scenes.load(SCENE), resolution=SIZE, save_to=out, passes=3).start()
    yield server
    server.stop()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=ARGS)
        yield b
        b.close()


class Tab:
    """One browser tab on the lab, with every console error and page error it produced."""

    def __init__(self, browser, url):
        self.page = browser.new_page(viewport={"width": 1400, "height": 1000})
        self.problems: list[str] = []
        self.page.on(
            "console",
            lambda m: (
                self.problems.append(f"console.{m.type}: {m.text}")
                if m.type in ("error", "warning")
                else None
            ),
        )
        self.page.on("pageerror", lambda e: self.problems.append(f"page error: {e}"))
        self.page.goto(url)
        self.settled()

    def settled(self, timeout=120_000):
        """Wait until the newest state's final figures (HDR-FLIP, after the whole reference) are shown."""
        self.page.wait_for_function(
            """() => { const g = document.body.dataset.gen;
                       const td = document.querySelector('[data-figure=hdr_flip]');
                       return g !== undefined && td.dataset.gen === g; }""",
            timeout=timeout,
        )

    def gen(self) -> int:
        return int(self.page.locator("body").get_attribute("data-gen"))

    def src(self, image: str) -> str:
        return self.page.locator(f'[data-image="{image}"]').get_attribute("src")

    def figure(self, name: str) -> float:
        return float(self.page.locator(f'[data-figure="{name}"]').get_attribute("data-value"))

    def changed(self, before: int) -> None:
        self.page.wait_for_function(f"() => Number(document.body.dataset.gen) > {before}")
        self.settled()


def quiet(lab, pages: int = 0, timeout: float = 60) -> None:
    """Wait until at most ``pages`` tabs are open on ``lab`` and no render is on its thread (a tab
    closed by an earlier test is gone once the server has seen its socket close)."""
    deadline = time.monotonic() + timeout
    while (len(lab.pages) > pages or lab.worker.running) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(lab.pages) <= pages and lab.worker.running == 0


@pytest.fixture
def tab(browser, lab):
    t = Tab(browser, lab.url)
    yield t
    t.page.close()
    assert t.problems == [], t.problems


# -- the controls: read from the schema and the config space ----------------------------------
def test_every_material_light_and_local_key_has_a_control():
    scene = scenes.load(scenes.LIBRARY_DIR / "spot_pawns.toml")
    keys = set(controls.values(scene))
    for name, material in scene.materials.items():  # but a texture's file name (no control)
        fields = set(type(material).model_fields) - {"base_color_texture"}
        assert {f"materials.{name}.{f}" for f in fields} <= keys
    for i, light in enumerate(scene.lights):
        assert {f"lights.{i}.{f}" for f in type(light).model_fields if f != "type"} <= keys
    assert {f"local.{f}" for f in local_config.OVERRIDABLE} | {
        "local.preset",
        "ambient.color",
        "camera.eye",
    } <= keys
    resolved = localmodel.resolve(scene.local)
    assert all(controls.values(scene)[f"local.{f}"] == getattr(resolved, f) for f in local_config.OVERRIDABLE)


# -- the page ------------------------------------------------------------------------------
def test_page_shows_every_control_and_figure(tab, lab):
    for key in controls.values(lab.scene):
        assert tab.page.locator(f'[data-key="{key}"]').count() == 1, key
    for name in ("local", "reference", "errormap"):
        assert tab.src(name).startswith("data:image/png;base64,")
    for name in ("ssim", "flip", "hdr_flip", "energy"):
        assert tab.page.locator(f'[data-figure="{name}"]').get_attribute("data-value")
    assert "ssim" in tab.page.locator("#thresholds").inner_text()
    assert tab.page.locator("#reference-state").get_attribute("data-reference") == "done"


def test_shininess_slider_changes_the_image_and_ssim(tab):
    before, ssim, gen = tab.src("local"), tab.figure("ssim"), tab.gen()
    tab.page.locator(f'[data-key="{SHININESS}"]').fill("90")
    tab.changed(gen)
    assert tab.src("local") != before
    assert tab.figure("ssim") != ssim


def test_flat_shading_changes_the_image_not_the_reference(tab, lab):
    before, ref, gen = tab.src("local"), tab.src("reference"), tab.gen()
    quiet(lab, pages=1)
    passes = lab.worker.started["render"]
    tab.page.locator('[data-key="local.shading"]').select_option("flat")
    tab.changed(gen)
    assert tab.src("local") != before
    assert tab.src("reference") == ref
    assert lab.worker.started["render"] == passes  # a [local] switch renders no reference pass


def test_save_scene_writes_a_file_check_accepts(tab, lab):
    gen = tab.gen()
    tab.page.locator(f'[data-key="{SHININESS}"]').fill("77")
    tab.changed(gen)
    tab.page.locator('[data-action="save"]').click()
    tab.page.wait_for_selector("#saved[data-path]")
    assert main(["check", str(lab.save_to)]) == 0
    assert scenes.load(lab.save_to).materials["phong8"].shininess == 77.0


def test_the_ladder_of_the_current_state(tab):
    tab.page.locator('[data-action="ladder"]').click()
    table = tab.page.locator("#ladder-table[data-gen]")
    table.wait_for(timeout=180_000)
    text = table.inner_text()
    assert "physical" in text and "classic" in text and "dSSIM" in text


def test_a_refused_change_is_one_message_and_the_page_lives_on(tab):
    gen = tab.gen()
    box = tab.page.locator(f'[data-for="{SHININESS}"]')
    box.fill("-5")
    box.dispatch_event("change")
    tab.page.wait_for_selector("#message:not([hidden])")
    assert "shininess" in tab.page.locator("#message").inner_text()
    assert tab.gen() == gen
    tab.page.locator(f'[data-key="{SHININESS}"]').fill("20")
    tab.changed(gen)


def test_two_tabs_keep_their_own_state(browser, lab):
    a, b = Tab(browser, lab.url), Tab(browser, lab.url)
    try:
        b_src = b.src("local")
        b_value = b.page.locator(f'[data-key="{SHININESS}"]').input_value()
        gen = a.gen()
        a.page.locator(f'[data-key="{SHININESS}"]').fill("64")
        a.page.locator('[data-key="local.shading"]').select_option("flat")
        a.changed(gen + 1)
        assert b.src("local") == b_src
        assert b.page.locator(f'[data-key="{SHININESS}"]').input_value() == b_value
        assert a.page.locator(f'[data-key="{SHININESS}"]').input_value() == "64"
        assert b.gen() == 0
        assert a.problems == b.problems == []
    finally:
        a.page.close()
        b.page.close()


# -- an asset as the lab's input ---------------------------------------------------------------
PYRAMID_OBJ = (
    "mtllib pyramid.mtl\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv 0 1.2 0\nusemtl shiny\n"
    "f 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\nf 1 3 2\nf 1 4 3\n"
)
PYRAMID_MTL = "newmtl shiny\nKd 0.6 0.2 0.1\nKs 0.4 0.4 0.4\nNs 30\n"


def pyramid(folder):
    """An OBJ + MTL asset (one glossy material) in ``folder``."""
    (folder / "pyramid.mtl").write_text(PYRAMID_MTL)
    path = folder / "pyramid.obj"
    path.write_text(PYRAMID_OBJ)
    return path


def test_an_asset_is_the_lab_s_scene(browser, tmp_path):
    """``lightcheck lab model.obj`` (or .gltf, .glb) as ``compare`` takes it (scenes.importers):
    its material has its controls, a change re-renders, and "save scene" writes a file that
    ``lightcheck check`` accepts, the meshes (in lightcheck's cache) copied beside it."""
    asset = pyramid(tmp_path)
    kept = tmp_path / "kept"
    kept.mkdir()
    scene = scenes.load(asset)
    (name,) = scene.materials
    key = f"materials.{name}.shininess"
    server = Lab(scene, resolution=SIZE, save_to=kept / "pyramid.lab.toml", passes=2).start()
    tab = Tab(browser, server.url)
    try:
        before, gen = tab.src("local"), tab.gen()
        assert tab.src("reference").startswith("data:image/png;base64,")
        tab.page.locator(f'[data-key="{key}"]').fill("1")
        tab.changed(gen)
        box = tab.page.locator(f'[data-key="materials.{name}.kd"] input[data-index="1"]')
        box.fill("0.9")  # Kd's green: the coarse pyramid's Gouraud vertices miss the highlight
        box.dispatch_event("change")
        tab.changed(gen + 1)
        assert tab.src("local") != before
        tab.page.locator('[data-action="save"]').click()
        tab.page.wait_for_selector("#saved[data-path]")
        assert tab.problems == []
    finally:
        tab.page.close()
        server.stop()
    assert main(["check", str(kept / "pyramid.lab.toml")]) == 0
    saved = scenes.load(kept / "pyramid.lab.toml")
    assert saved.materials[name].shininess == 1.0 and saved.materials[name].kd[1] == 0.9
    assert (kept / "pyramid.lab_files").is_dir() and saved.objects[0].file.startswith(str(kept))


# -- the guard -----------------------------------------------------------------------------
def _get(lab, path, headers=None):
    conn = http.client.HTTPConnection("127.0.0.1", lab.port, timeout=30)
    conn.request("GET", path, headers={"Host": f"127.0.0.1:{lab.port}", **(headers or {})})
    response = conn.getresponse()
    body = response.read()
    conn.close()
    return response.status, body


@pytest.mark.parametrize(
    "path",
    [
        "/../../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/static/lab.js",
        "/lab.js",
        "//etc/passwd",
        "/..%2f..%2fpyproject.toml",
        "/ws/../../pyproject.toml",
        "/favicon.ico",
    ],
)
def test_no_path_reaches_the_file_system(lab, path):
    status, body = _get(lab, f"{path}?token={lab.token}")
    assert status == 404 and b"root:" not in body


def test_bad_host_origin_or_token_is_refused(lab):
    ok = f"/?token={lab.token}"
    assert _get(lab, ok)[0] == 200
    assert _get(lab, ok, {"Host": "attacker.example"})[0] == 403  # DNS rebinding
    assert _get(lab, ok, {"Host": f"attacker.example:{lab.port}"})[0] == 403
    assert _get(lab, ok, {"Origin": "http://attacker.example"})[0] == 403
    assert _get(lab, ok, {"Origin": f"http://localhost:{lab.port}"})[0] == 200
    assert _get(lab, "/")[0] == 403
    assert _get(lab, "/?token=" + "x" * len(lab.token))[0] == 403


def _run(coro):
    """``asyncio.run`` on a thread of its own (Playwright's sync API keeps a loop on this one)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def _ws(lab, origin=None, token=None):
    import websockets

    return websockets.connect(
        f"ws://127.0.0.1:{lab.port}/ws?token={token or lab.token}",
        origin=origin or f"http://127.0.0.1:{lab.port}",
        open_timeout=30,
    )


def test_websocket_with_bad_origin_or_token_is_refused(lab):
    from websockets.exceptions import InvalidStatus

    async def attempt(**kw):
        with pytest.raises(InvalidStatus) as info:
            async with _ws(lab, **kw):
                pass
        return info.value.response.status_code

    assert _run(attempt(origin="http://attacker.example")) == 403
    assert _run(attempt(token="wrong")) == 403


# -- the render loop -----------------------------------------------------------------------
async def _until(ws, predicate, timeout=120):
    while True:
        m = json.loads(await asyncio.wait_for(ws.recv(), timeout))
        if predicate(m):
            return m


def test_superseded_changes_are_dropped_and_a_closed_tab_leaves_nothing_running(lab):
    quiet(lab)

    async def drag():
        async with _ws(lab) as ws:
            await _until(ws, lambda m: m["type"] == "hello")
            before = lab.worker.started["local"]
            for i in range(20):  # a fast drag: 20 values in a burst
                await ws.send(json.dumps({"op": "set", "changes": {SHININESS: 10.0 + i}}))
            await _until(ws, lambda m: m["type"] == "figures" and m["gen"] == 20)
            return lab.worker.started["local"] - before

    rendered = _run(drag())
    assert 1 <= rendered < 20  # the newest state rendered, not every superseded one

    async def leave():
        async with _ws(lab) as ws:
            await _until(ws, lambda m: m["type"] == "image" and m["image"] == "local")
            await ws.send(json.dumps({"op": "set", "changes": {SHININESS: 3.0}}))  # new reference

    _run(leave())
    quiet(lab)
    started = sum(lab.worker.started.values())
    time.sleep(1.0)
    assert sum(lab.worker.started.values()) == started  # nothing was started after it left


async def _settled(ws, gen=0) -> str | None:
    """Read ``ws`` until the final figures of generation ``gen``; the last reference image's src
    (None: none was sent in this generation)."""
    src = None
    while True:
        m = json.loads(await asyncio.wait_for(ws.recv(), 120))
        if m["type"] == "image" and m["image"] == "reference" and m["gen"] == gen:
            src = m["src"]
        if m["type"] == "figures" and m.get("final") and m["gen"] == gen:
            return src


def test_tabs_on_one_state_share_one_reference():
    """Two tabs on the same scene and physics render its reference once (the worker keeps it by
    physics key); a tab that comes back to a state finds its reference; a [local] switch
    renders none."""
    server = Lab(scenes.load(SCENE), resolution=SIZE, passes=3).start()
    started = server.worker.started

    async def tabs():
        async with _ws(server) as a, _ws(server) as b:  # both at once
            first = await asyncio.gather(_settled(a), _settled(b))
            once = (started["reference_setup"], started["render"])
            await a.send(json.dumps({"op": "set", "changes": {SHININESS: 20.0}}))
            await _settled(a, 1)
            await a.send(json.dumps({"op": "set", "changes": {SHININESS: 8.0}}))  # back again
            back = await _settled(a, 2)
            await b.send(json.dumps({"op": "set", "changes": {"local.shading": "flat"}}))
            switched = await _settled(b, 1)
            async with _ws(server) as c:  # a third tab, later
                third = await _settled(c)
            return first, once, back, switched, third

    try:
        first, once, back, switched, third = _run(tabs())
    finally:
        server.stop()
    assert once == (1, 3)  # one set-up, 3 passes, for both tabs
    assert first[0] is not None and first[0] == first[1] == back == third  # the very same image
    assert switched is None  # a [local] switch: the reference already shown stands
    assert (started["reference_setup"], started["render"]) == (2, 6)  # shininess 20's, once
    assert started["local"] == 6


def test_a_change_during_a_reference_pass_is_rendered_before_the_pass_ends():
    """A change that arrives while a reference pass is in flight gets its local image while the
    pass is still in flight (the pass is held in the reference process by the worker's hold, so
    it cannot end first; a lab whose local image waited for the pass never shows it), and the
    held pass is kept: it belongs to its physics key."""
    hold = engine.Worker.event()
    server = Lab(scenes.load(SCENE), resolution=SIZE, passes=3, worker=engine.Worker(hold=hold)).start()
    started = server.worker.started
    order = []

    async def change_during_a_pass():
        async with _ws(server) as ws:
            await _settled(ws)
            hold.clear()  # from now on a pass does not return
            before = started["render"]
            await ws.send(json.dumps({"op": "set", "changes": {SHININESS: 20.0}}))  # a new reference
            await _until(ws, lambda m: m["type"] == "image" and m["image"] == "local" and m["gen"] == 1)
            while started["render"] == before:  # its first pass is in flight (held)
                await asyncio.sleep(0.01)
            await ws.send(json.dumps({"op": "set", "changes": {SHININESS: 30.0}}))
            try:  # not a timing: the pass cannot end while held, so this is forever if it waits
                m = await _until(ws, lambda m: m["type"] == "image" and m["gen"] == 2, timeout=60)
            except TimeoutError:
                pytest.fail("the local image of a change waited for the reference pass in flight")
            order.append(("local image of the change", m["image"], server.worker.running))
            hold.set()  # the pass ends
            await _settled(ws, 2)
            await ws.send(json.dumps({"op": "set", "changes": {SHININESS: 20.0}}))  # back to the held pass
            m = await _until(ws, lambda m: m["type"] == "reference" and m["gen"] == 3)
            order.append(("reference of the held pass's state", m["passes"]))
            await _settled(ws, 3)

    try:
        _run(change_during_a_pass())
    finally:
        hold.set()
        server.stop()
    assert order[0] == ("local image of the change", "local", 1)  # the held pass still running
    assert order[1][1] >= 1  # the held pass was kept for its key
    assert started["render"] == 3 + 3 + 3  # gen 0's, shininess 30's, shininess 20's (the held one
    # first): each pass once


def test_a_background_process_that_dies_is_one_message_and_the_lab_goes_on():
    """The reference process killed (out of memory, by hand): the next reference says so in one
    message, and a new process renders the one after."""
    server = Lab(scenes.load(SCENE), resolution=SIZE, passes=1).start()

    async def kill_then_change():
        async with _ws(server) as ws:
            await _settled(ws)
            (pid,) = server.worker._pools["reference"]._processes  # the one process of that pool
            os.kill(pid, signal.SIGKILL)
            await ws.send(json.dumps({"op": "set", "changes": {SHININESS: 20.0}}))
            error = await _until(ws, lambda m: m["type"] == "error")
            await ws.send(json.dumps({"op": "set", "changes": {SHININESS: 30.0}}))
            await _settled(ws, 2)
            return error["message"]

    try:
        message = _run(kill_then_change())
    finally:
        server.stop()
    assert message == "the reference process stopped; a new one is started"


def test_glsl_image_beside_the_others(tmp_path):
    server = Lab(scenes.load(SCENE), resolution=SIZE, glsl=True, passes=1).start()

    async def frames():
        async with _ws(server) as ws:
            hello = await _until(ws, lambda m: m["type"] == "hello")
            image = await _until(ws, lambda m: m["type"] == "image" and m["image"] == "glsl")
            return hello, image

    try:
        hello, image = _run(frames())
    finally:
        server.stop()
    assert hello["glsl"] is True and image["src"].startswith("data:image/png;base64,")


# -- the command ---------------------------------------------------------------------------
@pytest.mark.parametrize("source", ["scene", "asset"])
def test_command_prints_its_address_first_and_ctrl_c_exits_130(tmp_path, source):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lightcheck",
            "lab",
            str(SCENE if source == "scene" else pyramid(tmp_path)),
            "--port",
            "0",
            "--no-browser",
            "--size",
            "64x48",
        ],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        match = re.fullmatch(r"lightcheck lab: http://127\.0\.0\.1:(\d+)/\?token=([\w-]+)\n", line)
        assert match, line
        conn = http.client.HTTPConnection("127.0.0.1", int(match[1]), timeout=30)
        conn.request("GET", f"/?token={match[2]}")
        assert conn.getresponse().status == 200
        conn.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "lightcheck: interrupted" in err
    if source == "asset":  # the importer's one line, as for compare
        assert "pyramid.obj: imported with" in err


def test_command_refuses_a_bad_scene_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENE.read_text().replace("shininess = 8.0", "shininess = -8.0"))
    assert main(["lab", str(bad), "--no-browser"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "shininess" in err
