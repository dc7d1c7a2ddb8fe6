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


def _write_scene(path: Path, title: str, x: float) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(DELTA.format(title=title, x=x), encoding="utf-8")
    return path


def _report(folder: Path) -> dict:
    return json.loads((folder / "report.json").read_text(encoding="utf-8"))


def _from_cache(report: dict) -> dict:
    return {e["id"]: e["measured"]["from_cache"] for e in report["scenes"]}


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


def test_a_damaged_entry_is_measured_again_and_replaced(runs):
    damaged, repaired = _report(runs["out"]["damaged"]), _report(runs["out"]["repaired"])
    assert _from_cache(damaged) == {"left": False, "right": True}
    assert _from_cache(repaired) == {"left": True, "right": True}
    record = json.loads(
        (_entry_dir(runs["cache"], repaired, "left") / cards_cache.RECORD).read_text(encoding="utf-8")
    )
    assert record["key"] == _entry_dir(runs["cache"], repaired, "left").name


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
        code = tmp_path / "code" / "lightcheck"
        code.mkdir(parents=True)
        (code / "x.py").write_text("print('changed')\n")
        cards_cache.code_digest.cache_clear()
        monkeypatch.setattr(cards_cache, "_package_dirs", lambda: [("lightcheck", code)])
        try:
            assert key_of(a) != base  # any code change measures again
        finally:
            monkeypatch.undo()
            cards_cache.code_digest.cache_clear()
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
