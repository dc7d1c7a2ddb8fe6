"""Splitting a report across machines: ``report --shard I/N`` and ``report --merge DIR...``.

A shard measures its share of the scenes and writes a complete report folder
of them, with ``report.json`` marked ``"shard": {"index": I, "count": N, ...}``
and the cards' template data in ``cards.json``. The share is a stable split by
file name: the scene files sorted by name, the k-th (from 0) going to shard
``k mod N + 1``; so every shard, given the same files in any order, takes the
same ones, and the shards' sizes differ by at most one. Card ids are assigned
over *all* the files (in the order given), so a shard's ids, folders and image
paths are those of a single run.

Merging reads the shards' ``report.json`` and ``cards.json``, copies their
``scenes/<id>/`` folders and writes one page (``index.html``, ``report.json``,
the library chart) without rendering. Its ``report.json`` ``scenes`` are those
of one run over all the files (``tests/test_shards.py``).
"""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

#: The template data of a shard's cards, beside its report.json.
CARDS_FILE = "cards.json"


class ShardError(ValueError):
    """A ``--shard`` that does not parse, or shards that cannot be merged (one line)."""


@dataclass(frozen=True)
class Shard:
    """Shard ``index`` of ``count`` (1-based, as on the command line: ``--shard 2/4``)."""

    index: int
    count: int

    @classmethod
    def parse(cls, text: str) -> "Shard":
        match = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", str(text))
        if not match:
            raise ShardError(f"--shard {text!r}: expected I/N, e.g. 1/4")
        index, count = int(match[1]), int(match[2])
        if count < 1 or not 1 <= index <= count:
            raise ShardError(f"--shard {text}: I must be between 1 and N (N >= 1)")
        return cls(index, count)

    def positions(self, paths) -> list[int]:
        """The positions in ``paths`` this shard takes: sorted by file name, every N-th."""
        order = sorted(range(len(paths)), key=lambda i: (Path(paths[i]).name, str(paths[i])))
        mine = {i for k, i in enumerate(order) if k % self.count == self.index - 1}
        return [i for i in range(len(paths)) if i in mine]

    def as_dict(self) -> dict:
        return {"index": self.index, "count": self.count}

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


@dataclass(frozen=True)
class ShardData:
    """One shard folder as read back: its report.json, its cards and where its images are."""

    folder: Path
    report: dict
    cards: list


def read(folder) -> ShardData:
    """A shard folder's report.json and cards.json; ``ShardError`` (one line) if it is not one."""
    folder = Path(folder)
    try:
        report = json.loads((folder / "report.json").read_text(encoding="utf-8"))
        cards = json.loads((folder / CARDS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ShardError(
            f"--merge {folder}: not a shard report folder ({getattr(exc, 'strerror', None) or exc})"
        ) from None
    shard = report.get("shard") if isinstance(report, dict) else None
    if not isinstance(shard, dict) or not isinstance(cards, list):
        raise ShardError(
            f"--merge {folder}: report.json is not marked as a shard "
            "(build it with lightcheck report --shard I/N)"
        )
    return ShardData(folder, report, cards)


def check_complete(shards: list[ShardData]) -> int:
    """The shards are 1..N of one split, each once, of the same run settings; returns N."""
    if not shards:
        raise ShardError("--merge: no shard folders given")
    counts = {s.report["shard"].get("count") for s in shards}
    if len(counts) != 1:
        raise ShardError(f"--merge: the shards come from different splits (N = {sorted(counts)})")
    count = counts.pop()
    indices = sorted(s.report["shard"].get("index") for s in shards)
    if indices != list(range(1, count + 1)):
        missing = sorted(set(range(1, count + 1)) - set(indices))
        raise ShardError(
            f"--merge: need shards 1..{count} once each; got {indices}"
            + (f" (missing {missing})" if missing else "")
        )
    for key in ("variant", "resolution_override", "format", "all_scenes"):
        values = {
            json.dumps(s.report.get(key) if key != "all_scenes" else s.report["shard"].get("all_scenes"))
            for s in shards
        }
        if len(values) != 1:
            raise ShardError(f"--merge: the shards differ in {key}")
    return count


def copy_scene_folders(shards: list[ShardData], folder: Path) -> None:
    """Each shard's ``scenes/<id>/`` into ``folder/scenes/`` (ids are unique across shards)."""
    (folder / "scenes").mkdir(parents=True, exist_ok=True)
    for s in shards:
        for entry in s.report.get("scenes", []):
            src = s.folder / "scenes" / entry["id"]
            if src.is_dir():
                shutil.copytree(src, folder / "scenes" / entry["id"])
