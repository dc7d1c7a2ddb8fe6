"""The report's measurement cache (``lightcheck.report.cards_cache``): a warm run measures nothing.

Two small delta-light scenes at 48x36, one warm repeat, one cache shared by the runs:

- a second run takes every scene from the cache and writes the same report.json scenes as
  the first (except the timing and cache markers), with every image in place;
- changing one scene's file measures that scene again and only it;
- a damaged entry (truncated ``entry.json``, an image missing or changed) is measured
  again, never trusted, and replaced by a whole one;
- ``--no-cache`` measures again;
- the key follows the scene's content (texts included), the run's options and the code,
  not where the file is;
- writers racing for one key, and a writer killed with SIGKILL mid-entry, leave the cache
  whole: a later run reads a whole entry or measures.

The charts' single draw (``charts.save``) is checked against ``savefig`` pixel for pixel.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from conftest import VARIANT
from lightcheck.report import build, cards_cache
from lightcheck.scenes import tempfiles
from report_baseline import differences, stable
from report_helpers import DELTA_SCENE as DELTA
from report_helpers import cache_at

RESOLUTION = (48, 36)
#: Every test here reads the module's report runs (seven builds, 40-70 s on 2 loaded cores).
pytestmark = pytest.mark.slow


def _write_scene(path: Path, title: str, x: float) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(DELTA.format(title=title, x=x), encoding="utf-8")
    return path


def _report(folder: Path) -> dict:
    return json.loads((folder / "report.json").read_text(encoding="utf-8"))


def _from_cache(report: dict) -> dict:
    return {e["id"]: e["measured"]["from_cache"] for e in report["scenes"]}


def _card_from_cache(report: dict) -> dict:
    return {e["id"]: e["measured"]["card_from_cache"] for e in report["scenes"]}


def _measurement_file(cache: Path, report: dict, scene_id: str) -> Path:
    entry = next(e for e in report["scenes"] if e["id"] == scene_id)
    return cache / cards_cache.MEASURED / f"{entry['measured']['measurement_key']}.pickle"


def _module_file(name: str) -> Path:
    return Path(importlib.import_module(name).__file__).resolve()


@contextlib.contextmanager
def _edited(files):
    """The key reads each of ``files`` (paths, or (name, path) pairs) with a line added."""
    targets = {Path(f[1] if isinstance(f, tuple) else f).resolve() for f in files}
    real = cards_cache._source_bytes

    def read(path):
        return real(path) + (b"\n# edited\n" if Path(path).resolve() in targets else b"")

    def clear():
        cards_cache.code_digest.cache_clear()
        cards_cache.presentation_digest.cache_clear()

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cards_cache, "_source_bytes", read)
        clear()
        try:
            yield
        finally:
            clear()
    clear()


def _entry_dir(cache: Path, report: dict, scene_id: str) -> Path:
    entry = next(e for e in report["scenes"] if e["id"] == scene_id)
    return cache / cards_cache.FOLDER / entry["measured"]["key"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """cold, warm, one scene changed, one entry damaged, --no-cache: each run's report folder."""
    root = tmp_path_factory.mktemp("cards")
    a = _write_scene(root / "scenes" / "left.toml", "left", -2.0)
    b = _write_scene(root / "scenes" / "right.toml", "right", 2.0)
    cache = root / "cache"
    out = {}

    def run(name, paths, **kwargs):
        out[name] = root / name
        build(
            [str(p) for p in paths],
            out[name],
            progress=False,
            resolution=RESOLUTION,
            variant=VARIANT,
            repeats=1,
            **kwargs,
        )
        return _report(out[name])

    with cache_at(cache):
        run("cold", [a, b])
        warm = run("warm", [a, b])
        _write_scene(b, "right", 2.5)  # the light moves: only this scene must be measured again
        changed = run("changed", [a, b])
        entry_a = _entry_dir(cache, changed, "left")
        record = entry_a / cards_cache.RECORD
        record.write_bytes(record.read_bytes()[:200])  # a truncated entry.json
        run("damaged", [a, b])
        damaged = _report(out["damaged"])
        record = _entry_dir(cache, damaged, "left") / cards_cache.RECORD
        record.write_bytes(record.read_bytes()[:200])  # the card and its measurement damaged
        kept = _measurement_file(cache, damaged, "left")
        body = bytearray(kept.read_bytes())
        body[len(body) // 2] ^= 0xFF
        kept.write_bytes(bytes(body))
        run("measurement_damaged", [a, b])
        run("repaired", [a, b])
        run("no_cache", [a], use_cache=False)
    return {"root": root, "cache": cache, "out": out, "warm_before_change": warm, "files": (a, b)}


def test_a_warm_run_takes_every_scene_from_the_cache(runs):
    cold, warm = _report(runs["out"]["cold"]), _report(runs["out"]["warm"])
    assert _from_cache(cold) == {"left": False, "right": False}
    assert _from_cache(warm) == {"left": True, "right": True}
    assert cold["timing"]["this_run"]["cache"] == "cold"
    assert warm["timing"]["this_run"]["cache"] == "warm"
    assert warm["timing"]["this_run"]["scenes_from_cache"] == 2
    phases = warm["timing"]["this_run"]["phases_ms"]
    assert set(phases) == {"card_cache_ms", "html_ms"}  # nothing measured, nothing drawn per scene
    for e in warm["scenes"]:
        assert e["timing_ms"]["local_renders"] == {"rendered": 0, "reused": 0}
        assert e["measured"]["timing_ms"]["ablation_ms"] > 0  # the measuring run's own times
        assert e["measured"]["at"] == next(c for c in cold["scenes"] if c["id"] == e["id"])["measured"]["at"]
        assert e["comparison"]["reference"]["cached"] is True


def test_the_cached_entries_equal_the_measured_ones(runs):
    cold, warm = _report(runs["out"]["cold"]), _report(runs["out"]["warm"])
    for key in ("scenes", "approximations", "summary"):
        assert differences(stable(cold[key]), stable(warm[key])) == [], key
        assert differences(stable(warm[key]), stable(cold[key])) == [], key


def test_every_image_of_a_cached_card_is_in_the_report(runs):
    folder = runs["out"]["warm"]
    report = _report(folder)
    cold_files = sorted(
        p.relative_to(runs["out"]["cold"]).as_posix()
        for p in (runs["out"]["cold"] / "scenes").rglob("*")
        if p.is_file()
    )
    warm_files = sorted(
        p.relative_to(folder).as_posix() for p in (folder / "scenes").rglob("*") if p.is_file()
    )
    assert warm_files == cold_files
    for entry in report["scenes"]:
        for rel in entry["images"].values():
            assert (folder / rel).read_bytes() == (runs["out"]["cold"] / rel).read_bytes(), rel
    page = (folder / "index.html").read_text(encoding="utf-8")
    assert page.count("taken from the measurement cache: measured") == 2
    assert "2 of 2 scenes taken from the measurement cache" in page


def test_changing_one_scene_measures_only_that_scene(runs):
    changed = _report(runs["out"]["changed"])
    assert _from_cache(changed) == {"left": True, "right": False}
    assert changed["timing"]["this_run"]["cache"] == "mixed"
    before = next(e for e in runs["warm_before_change"]["scenes"] if e["id"] == "right")
    after = next(e for e in changed["scenes"] if e["id"] == "right")
    assert after["comparison"]["metrics"] != before["comparison"]["metrics"]  # really measured


def test_a_damaged_entry_is_drawn_again_from_its_measurement_and_replaced(runs):
    damaged, repaired = _report(runs["out"]["damaged"]), _report(runs["out"]["repaired"])
    assert _from_cache(damaged) == {"left": True, "right": True}  # nothing measured
    assert _card_from_cache(damaged) == {"left": False, "right": True}  # left drawn again
    assert "compare_ms" not in damaged["timing"]["this_run"]["phases_ms"]
    assert _from_cache(repaired) == {"left": True, "right": True}
    assert _card_from_cache(repaired) == {"left": True, "right": True}
    record = json.loads(
        (_entry_dir(runs["cache"], repaired, "left") / cards_cache.RECORD).read_text(encoding="utf-8")
    )
    assert record["key"] == _entry_dir(runs["cache"], repaired, "left").name


def test_a_damaged_measurement_is_measured_again(runs):
    report = _report(runs["out"]["measurement_damaged"])
    assert _from_cache(report) == {"left": False, "right": True}
    left = next(e for e in report["scenes"] if e["id"] == "left")
    assert left["timing_ms"]["local_renders"]["rendered"] > 0


def test_no_cache_measures_again(runs):
    report = _report(runs["out"]["no_cache"])
    assert _from_cache(report) == {"left": False}
    assert report["scenes"][0]["comparison"]["reference"]["cached"] is False
    assert report["timing"]["this_run"]["cache"] == "cold"


@pytest.mark.parametrize("damage", ["missing image", "changed image", "not json", "other key"])
def test_take_refuses_a_damaged_entry(runs, tmp_path, monkeypatch, damage):
    repaired = _report(runs["out"]["repaired"])
    source = _entry_dir(runs["cache"], repaired, "right")
    cache = tmp_path / "cache"
    k = source.name
    shutil.copytree(source, cache / cards_cache.FOLDER / k)
    entry = cache / cards_cache.FOLDER / k
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(cache))
    assert cards_cache.take(k, "right", tmp_path / "whole") is not None  # the copy is whole
    images = sorted((entry / cards_cache.IMAGES).iterdir())
    if damage == "missing image":
        next(p for p in images if p.name == "local.png").unlink()
    elif damage == "changed image":
        path = next(p for p in images if p.suffix == ".js")
        path.write_bytes(path.read_bytes().replace(b"A", b"B", 1))  # same size, other bytes
    elif damage == "not json":
        (entry / cards_cache.RECORD).write_text("{not json", encoding="utf-8")
    else:
        record = json.loads((entry / cards_cache.RECORD).read_text(encoding="utf-8"))
        record["key"] = "0" * 40
        (entry / cards_cache.RECORD).write_text(json.dumps(record), encoding="utf-8")
    into = tmp_path / "report" / "scenes" / "right"
    assert cards_cache.take(k, "right", into) is None
    assert not into.exists()  # nothing half placed


def test_the_key_follows_content_options_and_code(runs, tmp_path, monkeypatch):
    from lightcheck import scenes
    from lightcheck.runs import session

    session.start(VARIANT)
    a, _ = runs["files"]
    options = cards_cache.Options(VARIANT, 1, RESOLUTION, False)

    def key_of(path, opts=options, card_id="left"):
        scene = scenes.with_overrides(
            scenes.load(path), {"camera.resolution": list(RESOLUTION)}, name=Path(path).name
        )
        return cards_cache.key(scene, Path(path), card_id, opts)

    with cache_at(runs["cache"]):
        base = key_of(a)
        assert base == _entry_dir(runs["cache"], _report(runs["out"]["repaired"]), "left").name
        moved = tmp_path / "elsewhere" / a.name
        moved.parent.mkdir()
        shutil.copy(a, moved)
        assert key_of(moved) == base  # where the file is does not matter
        retitled = tmp_path / "retitled" / a.name
        retitled.parent.mkdir()
        retitled.write_text(a.read_text().replace('description = "Lit', 'description = "Shone'))
        assert key_of(retitled) is not None and key_of(retitled) != base  # texts are on the card
        assert key_of(a, cards_cache.Options(VARIANT, 2, RESOLUTION, False)) != base
        assert key_of(a, cards_cache.Options(VARIANT, 1, RESOLUTION, True)) != base
        assert key_of(a, card_id="left-2") != base
        with _edited(cards_cache.measuring_files(cards_cache.RENDERERS)):
            assert key_of(a) != base  # any change to the measuring code measures again
        assert key_of(a) == base
    with cache_at(tmp_path / "empty"):
        assert key_of(a) is None  # no cached reference: nothing to key a card on


_WRITER = textwrap.dedent("""
    import json, os, sys, time
    from pathlib import Path
    from lightcheck.report import cards_cache
    k, card_id, images, mode = sys.argv[1:5]
    record = json.loads(Path(sys.argv[5]).read_text())
    if mode == "slow":  # stop after the first file: the test kills the writer there
        real = cards_cache._link_or_copy
        def slow(src, dst):
            real(src, dst)
            print("writing", flush=True)
            time.sleep(60)
        cards_cache._link_or_copy = slow
    for _ in range(int(mode) if mode.isdigit() else 1):
        cards_cache.store(k, card_id, record["card"], record["entry"], record["measured"],
                          Path(images))
""")


def _writer(cache: Path, k: str, images: Path, record: Path, mode: str):
    env = dict(os.environ, LIGHTCHECK_CACHE=str(cache))
    return subprocess.Popen(
        [sys.executable, "-c", _WRITER, k, "right", str(images), mode, str(record)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _source_entry(runs, tmp_path) -> tuple[str, Path, Path]:
    source = _entry_dir(runs["cache"], _report(runs["out"]["repaired"]), "right")
    images = tmp_path / "images"
    shutil.copytree(source / cards_cache.IMAGES, images)
    return source.name, images, source / cards_cache.RECORD


def test_concurrent_writers_of_one_key_leave_one_whole_entry(runs, tmp_path, monkeypatch):
    k, images, record = _source_entry(runs, tmp_path)
    cache = tmp_path / "cache"
    writers = [_writer(cache, k, images, record, "4") for _ in range(3)]
    for w in writers:
        _out, err = w.communicate(timeout=120)
        assert w.returncode == 0 and "warning" not in err, err
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(cache))
    assert sorted(p.name for p in (cache / cards_cache.FOLDER).iterdir()) == [k]  # no temp left
    assert cards_cache.take(k, "right", tmp_path / "placed") is not None


def test_a_writer_killed_mid_entry_leaves_nothing_trusted(runs, tmp_path, monkeypatch):
    k, images, record = _source_entry(runs, tmp_path)
    cache = tmp_path / "cache"
    writer = _writer(cache, k, images, record, "slow")
    try:
        assert writer.stdout.readline().strip() == "writing"
        writer.send_signal(signal.SIGKILL)
    finally:
        writer.communicate(timeout=60)
    cards = cache / cards_cache.FOLDER
    left = list(cards.iterdir())
    assert len(left) == 1 and left[0].name.startswith(tempfiles.PREFIX)  # a half entry, unnamed
    monkeypatch.setenv("LIGHTCHECK_CACHE", str(cache))
    assert cards_cache.take(k, "right", tmp_path / "placed") is None
    stored = json.loads(record.read_text(encoding="utf-8"))
    assert cards_cache.store(k, "right", stored["card"], stored["entry"], stored["measured"], images)
    assert sorted(p.name for p in cards.iterdir()) == [k]  # the killed run's temp folder is gone
    assert cards_cache.take(k, "right", tmp_path / "placed") is not None


def test_charts_drawn_once_are_savefigs_pixels(runs, tmp_path):
    from PIL import Image

    from lightcheck.report import charts
    from lightcheck.runs import accuracy

    entry = _report(runs["out"]["cold"])["scenes"][0]
    points = [accuracy.Point(**p) for p in entry["accuracy"]["points"]]
    draws = {
        "ablation": lambda path: charts.ablation_chart(entry["ablation"]["rungs"], path, "t"),
        "accuracy": lambda path: charts.accuracy_chart(
            points, path, "accuracy of a scene", entry["accuracy"]["matching_cost"]
        ),
    }
    for name, draw in draws.items():
        draw(tmp_path / f"{name}-once.png")
        real_save = charts.save
        try:
            charts.save = lambda fig, path, dpi: fig.savefig(path, dpi=dpi)
            draw(tmp_path / f"{name}-savefig.png")
        finally:
            charts.save = real_save
        once = np.asarray(Image.open(tmp_path / f"{name}-once.png"))
        twice = np.asarray(Image.open(tmp_path / f"{name}-savefig.png"))
        assert once.shape == twice.shape and np.array_equal(once, twice), name


# -- what a card's key holds: the code it runs (docs/caches.md) ---------------------

#: Code that measures nothing: the page, the CLI, the lab, the plugin, the API, the templates.
NOT_MEASURING = (
    "lightcheck.report.page",
    "lightcheck.report.html",
    "lightcheck.report.builder",
    "lightcheck.report.measure_all",
    "lightcheck.cli",
    "lightcheck.lab",
    "lightcheck.pytest_plugin",
    "lightcheck.api",
)


def _files_of(name: str) -> list[Path]:
    """A module's file, or every file below a package's folder."""
    file = _module_file(name)
    return sorted(file.parent.rglob("*.py")) if file.name == "__init__.py" else [file]


def test_the_measuring_code_is_its_import_graph_stopped_at_the_renderers():
    modules, renderers = cards_cache.code_closure(cards_cache.MEASURING)
    assert renderers == set(cards_cache.RENDERERS)  # the measuring code renders with all three
    assert {
        "lightcheck.figures.metrics",
        "lightcheck.runs.compare",
        "lightcheck.runs.accuracy",
        "lightcheck.runs.fit",
    } <= modules
    assert any(m.startswith("lightcheck.scenes") for m in modules)  # the scene format
    assert any(m.startswith("lightcheck.runs.ablate") for m in modules)
    assert not any(
        m.startswith(("lightcheck.report.charts", "lightcheck.cli", "lightcheck.lab")) for m in modules
    )
    assert not any(cards_cache._renderer_of(m) for m in modules)  # renderers enter whole, per card
    names = {n for n, _ in cards_cache.renderer_files("lightcheck.glsl")}
    assert any(n.startswith("lightcheck.glsl/shaders/") for n in names)  # the shaders with the code
    drawing = cards_cache.code_closure(cards_cache.PRESENTING)[0]
    assert "lightcheck.report.charts" in drawing and "lightcheck.report.page" not in drawing


@pytest.fixture(scope="module")
def keys(runs):
    """Every card key of the two scenes, with and without the GLSL column, as the code is now."""
    from lightcheck import scenes, session

    session.start(VARIANT)
    loaded = [
        scenes.with_overrides(scenes.load(p), {"camera.resolution": list(RESOLUTION)}, name=p.name)
        for p in runs["files"]
    ]

    def now():
        with cache_at(runs["cache"]):
            return {
                (path.stem, glsl): cards_cache.key(
                    scene, path, path.stem, cards_cache.Options(VARIANT, 1, RESOLUTION, glsl)
                )
                for path, scene in zip(runs["files"], loaded)
                for glsl in (False, True)
            }

    base = now()
    assert all(base.values())
    return base, now


def _changed(keys, files) -> set:
    base, now = keys
    with _edited(files):
        after = now()
    assert now() == base  # the edit is gone after the block
    return {k for k in base if after[k] != base[k]}


def test_an_edit_to_a_metric_changes_every_key(keys):
    assert _changed(keys, [_module_file("lightcheck.figures.metrics")]) == set(keys[0])
    imaging = _module_file("lightcheck.scenes.imaging")  # the figures' pipeline, floor 0
    assert _changed(keys, [imaging]) == set(keys[0])


def test_an_edit_to_the_glsl_renderer_changes_only_the_glsl_cards(keys):
    shader = next(p for n, p in cards_cache.renderer_files("lightcheck.glsl") if "/shaders/" in n)
    for edit in ([_module_file("lightcheck.glsl")], [shader]):
        assert _changed(keys, edit) == {k for k in keys[0] if k[1]}


def test_an_edit_to_the_local_model_or_the_reference_changes_every_key(keys):
    assert _changed(keys, [_module_file("lightcheck.localmodel")]) == set(keys[0])
    assert _changed(keys, [_module_file("lightcheck.reference")]) == set(keys[0])


def test_an_edit_to_the_page_cli_lab_plugin_or_templates_changes_no_key(keys):
    files = [f for name in NOT_MEASURING for f in _files_of(name)]
    files += list((_module_file("lightcheck.report").parent.parent / "templates").glob("*"))
    assert len(files) > 20
    assert _changed(keys, files) == set()


def test_an_edit_to_a_chart_changes_the_card_key_not_the_measurements(keys):
    from lightcheck.report import charts

    measuring = cards_cache.code_digest(cards_cache.RENDERERS)
    with _edited([charts.__file__]):
        assert cards_cache.code_digest(cards_cache.RENDERERS) == measuring
    assert _changed(keys, [charts.__file__]) == set(keys[0])  # each card is drawn again


@pytest.fixture(scope="module")
def edited_runs(runs, tmp_path_factory):
    """A report run after an edit to a chart, one after an edit to the local model and one
    after an edit to a metric, each on its own copy of the warm cache."""
    root = tmp_path_factory.mktemp("edited")
    out = {}
    edits = (
        ("chart", "lightcheck.report.charts"),
        ("local", "lightcheck.localmodel"),
        ("metric", "lightcheck.figures.metrics"),
    )
    for name, module in edits:
        cache = root / f"cache-{name}"
        shutil.copytree(runs["cache"], cache)
        with cache_at(cache), _edited([_module_file(module)]):
            build(
                [str(p) for p in runs["files"]],
                root / name,
                progress=False,
                resolution=RESOLUTION,
                variant=VARIANT,
                repeats=1,
            )
        out[name] = _report(root / name)
    out["folders"] = {name: root / name for name in ("chart", "local")}
    return out


def test_a_report_after_a_chart_edit_measures_nothing_and_draws_every_card(edited_runs, runs):
    report = edited_runs["chart"]
    assert _from_cache(report) == {"left": True, "right": True}
    assert _card_from_cache(report) == {"left": False, "right": False}
    phases = report["timing"]["this_run"]["phases_ms"]
    assert {"compare_ms", "ablation_ms", "sweep_ms"}.isdisjoint(phases) and phases["images_ms"] > 0
    before = _report(runs["out"]["repaired"])  # the same scene files, drawn by the code as it is
    assert differences(stable(before["scenes"]), stable(report["scenes"])) == []
    drawn, fresh = edited_runs["folders"]["chart"] / "scenes", runs["out"]["repaired"] / "scenes"
    files = sorted(p.relative_to(fresh) for p in fresh.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(drawn) for p in drawn.rglob("*") if p.is_file())
    for rel in files:  # every picture (rungs included) drawn again from the kept measurement
        assert (drawn / rel).read_bytes() == (fresh / rel).read_bytes(), rel


def test_a_report_after_a_local_model_edit_renders_only_the_local_model(edited_runs):
    report = edited_runs["local"]
    assert _from_cache(report) == {"left": False, "right": False}  # measured again
    for e in report["scenes"]:
        assert e["timing_ms"]["local_renders"]["rendered"] > 0
        assert e["comparison"]["reference"]["cached"] is True  # the reference is not rendered
        assert e["accuracy"]["monte_carlo"]["cached"] is True  # nor the Monte Carlo sweep


def test_a_report_after_a_metric_edit_measures_every_card_again(edited_runs):
    report = edited_runs["metric"]
    assert _from_cache(report) == {"left": False, "right": False}
    assert _card_from_cache(report) == {"left": False, "right": False}
    for e in report["scenes"]:
        assert e["timing_ms"]["local_renders"]["rendered"] > 0


_DIGESTS = (
    "import importlib, sys, lightcheck\n"
    "if sys.argv[1] == 'aliases':\n"
    "    for name in lightcheck.MOVED:\n"
    "        importlib.import_module(f'lightcheck.{name}')\n"
    "from lightcheck.report import cards_cache as c\n"
    "print(c.code_digest(c.RENDERERS), c.presentation_digest(), len(c.measuring_files(c.RENDERERS)))\n"
)


def test_the_code_digest_does_not_depend_on_what_was_imported_first():
    """A module first imported through an alias of ``lightcheck.MOVED`` carries the alias's
    spec (no file): the digest must still find every file (it lost the local model once)."""

    def digest(order):
        run = subprocess.run(
            [sys.executable, "-c", _DIGESTS, order], capture_output=True, text=True, timeout=300
        )
        assert run.returncode == 0, run.stderr
        return run.stdout.split()

    plain, aliased = digest("plain"), digest("aliases")
    assert plain == aliased and int(plain[2]) > 50
