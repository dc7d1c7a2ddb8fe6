"""``lightcheck report --shard I/N`` and ``--merge DIR...`` (issue 15): shards 1/2 + 2/2 merged
give the same report.json scenes as one run; the split is stable; bad shards are one line.

Three small scenes at 48x36: two delta-light scenes and the library's ambient sphere (a Monte
Carlo reference, converged, and its accuracy sweep). One cache is shared, so the shards read
the references and sweeps the single run made (the figures are then the same by construction
of the renders, and the comparison checks everything else the report computes from them).
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from conftest import ROOT, VARIANT
from lightcheck.cli import main
from lightcheck.report.shards import Shard, ShardError
from report_baseline import differences, stable
from report_helpers import DELTA_SCENE as DELTA
from report_helpers import cache_at, without_expect

RESOLUTION = "48x36"

pytestmark = pytest.mark.slow  # four report runs and a merge of their shards (~15 s)


def _cli(args) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["--variant", VARIANT, *args])
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("shards")
    scenes_dir = root / "scenes"
    scenes_dir.mkdir()
    files = []
    for name, x in (("b_left.toml", -2.0), ("a_right.toml", 2.0)):
        path = scenes_dir / name
        path.write_text(DELTA.format(title=name, x=x), encoding="utf-8")
        files.append(path)
    ambient = ROOT / "scenes" / "ambient_diffuse_sphere.toml"
    files.append(scenes_dir / ambient.name)
    files[-1].write_text(without_expect(ambient.read_text(encoding="utf-8")), encoding="utf-8")
    common = ["--resolution", RESOLUTION, "--repeats", "1", "--quiet"]
    runs = {}
    with cache_at(root / "cache"):
        runs["one"] = _cli(["report", *map(str, files), *common, "--out", str(root / "one")])
        for i in (1, 2):
            runs[i] = _cli(
                ["report", *map(str, files), *common, "--shard", f"{i}/2", "--out", str(root / f"shard{i}")]
            )
        runs["merged"] = _cli(
            ["report", "--merge", str(root / "shard2"), str(root / "shard1"), "--out", str(root / "merged")]
        )
    return root, runs


def _report(folder: Path) -> dict:
    return json.loads((folder / "report.json").read_text(encoding="utf-8"))


def test_every_run_succeeds(built):
    _, runs = built
    for name, (rc, _out, err) in runs.items():
        assert rc == 0, (name, err)


def test_shards_split_the_scenes_and_are_marked(built):
    root, _ = built
    one, s1, s2 = _report(root / "one"), _report(root / "shard1"), _report(root / "shard2")
    ids1, ids2 = [e["id"] for e in s1["scenes"]], [e["id"] for e in s2["scenes"]]
    assert sorted(ids1 + ids2) == sorted(e["id"] for e in one["scenes"])
    assert not set(ids1) & set(ids2) and ids1 and ids2
    assert s1["shard"]["index"] == 1 and s2["shard"]["count"] == 2
    assert "shard" not in one
    # the split is by file name (sorted: a_right, ambient_diffuse_sphere, b_left); order as given
    assert ids1 == ["b-left", "a-right"] and ids2 == ["ambient-diffuse-sphere"]


def test_merge_equals_one_run(built):
    root, _ = built
    one, merged = _report(root / "one"), _report(root / "merged")
    assert [e["id"] for e in merged["scenes"]] == [e["id"] for e in one["scenes"]]
    for key in ("scenes", "approximations", "summary"):
        assert differences(stable(one[key]), stable(merged[key])) == [], key
        assert differences(stable(merged[key]), stable(one[key])) == [], key
    assert [m["index"] for m in merged["merged_from"]] == [1, 2]
    assert "shard" not in merged
    for entry in merged["scenes"]:
        for rel in entry["images"].values():
            assert (root / "merged" / rel).is_file(), rel
    page = (root / "merged" / "index.html").read_text(encoding="utf-8")
    assert all(f'id="{e["id"]}"' in page for e in one["scenes"])


def test_monte_carlo_reference_states_its_noise(built):
    root, _ = built
    entry = next(e for e in _report(root / "merged")["scenes"] if e["id"] == "ambient-diffuse-sphere")
    noise = entry["reference_noise"]
    assert noise["within_target"] or noise["capped"]
    assert noise["line"].startswith("reference noise: ")
    assert noise["target"] >= 0.002 and noise["local_error"] is not None
    assert "reference noise: 1 \u2212 SSIM between halves" in (root / "merged" / "index.html").read_text(
        encoding="utf-8"
    )
    delta = next(e for e in _report(root / "merged")["scenes"] if e["id"] == "a-right")
    assert delta["reference_noise"] is None


def test_split_is_stable_and_balanced():
    names = [Path(f"s{i:02d}.toml") for i in range(7)]
    for n in (1, 2, 3, 7, 9):
        taken = [Shard(i, n).positions(names) for i in range(1, n + 1)]
        assert sorted(sum(taken, [])) == list(range(7))
        assert max(map(len, taken)) - min(map(len, taken)) <= 1
        shuffled = names[3:] + names[:3]
        again = [sorted(shuffled[j].name for j in Shard(i, n).positions(shuffled)) for i in range(1, n + 1)]
        assert again == [sorted(names[j].name for j in t) for t in taken]


@pytest.mark.parametrize("text", ["0/2", "3/2", "1/0", "a/b", "1", "1/2/3"])
def test_bad_shard_is_one_line(text):
    with pytest.raises(ShardError):
        Shard.parse(text)


def test_incomplete_merge_is_refused(built, tmp_path):
    root, _ = built
    rc, _out, err = _cli(["report", "--merge", str(root / "shard1"), "--out", str(tmp_path / "m")])
    assert rc == 2 and "missing [2]" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m").exists()
    rc, _out, err = _cli(
        ["report", "--merge", str(root / "one"), str(root / "shard1"), "--out", str(tmp_path / "m")]
    )
    assert rc == 2 and "not" in err and len(err.strip().splitlines()) == 1
