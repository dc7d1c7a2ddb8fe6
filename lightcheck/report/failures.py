"""A page of failed comparisons, for the pytest plugin (and anything else that collects them)."""

from __future__ import annotations

import datetime
from collections import Counter
from pathlib import Path

from ..store import storage
from ..store.result import Comparison
from . import cards, html


def failure_summary(
    comparisons: list[Comparison],
    out_dir,
    title: str = "lightcheck: failed comparisons",
    only_failures: bool = True,
    outcomes=None,
) -> Path:
    """Write ``out_dir/index.html`` showing each failing comparison as a scene card; returns its path.

    ``comparisons``: :class:`lightcheck.result.Comparison` objects. A card
    shows the two images (a golden-only comparison shows its golden as the
    reference), the figures, and one line per check (thresholds, golden,
    z-test, problems); the test id (``nodeid``) and the failures in one line
    (``note``) when present; below it the comparison's extra images (a failing
    golden's ``golden.png`` and ``golden-diff.png``, ``ztest.png``). Passing
    comparisons are left out (``only_failures=False`` keeps them). All text is HTML-escaped. The
    folder holds ``index.html`` and one sub-folder of PNGs per case; it is
    written beside ``out_dir`` and moved into place at the end, replacing
    what was there. With no failures the page says so.

    ``outcomes``: test id -> the test's outcome as pytest counts it (``failed``, ``xfailed``,
    ...), from the pytest plugin; a card of an xfailed test says so, and the page counts the
    cards by outcome ("4 failed, 2 xfailed") instead of calling them all failing.
    """
    outcomes = dict(outcomes or {})
    shown = [c for c in comparisons if not c.passed or not only_failures]
    out_dir = Path(out_dir)
    with storage.atomic_folder(out_dir) as tmp:
        taken: set[str] = set()
        card_list = []
        for c in shown:
            cid = storage.slug(c.nodeid or c.title, taken)
            extra = {}
            if c.nodeid:
                extra["nodeid"] = c.nodeid
            if c.note:
                extra["note"] = c.note
            if outcomes.get(c.nodeid, "failed") != "failed":
                extra["outcome"] = outcomes[c.nodeid]
            if c.extra_images:  # golden.png, golden-diff.png, ztest.png: shown under the card
                extra["extra_images"] = [
                    {"name": name, "src": f"cases/{cid}/{name}"} for name in c.extra_images
                ]
            card_list.append(cards.card(c, tmp, f"cases/{cid}", card_id=cid, extra=extra))
            for name, image in c.extra_images.items():
                storage.write_png(tmp / "cases" / cid / name, image)
        tally = Counter(outcomes.get(c.nodeid, "failed") for c in shown) if outcomes else None
        counted = ", ".join(f"{n} {k}" for k, n in sorted(tally.items())) if tally else None
        page = html.render(
            "failures.html.j2",
            title=title,
            cards=card_list,
            counted=counted,
            generated=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        )
        storage.write_text(tmp / "index.html", page)
    return out_dir / "index.html"
