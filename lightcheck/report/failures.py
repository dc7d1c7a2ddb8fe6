"""A page of failed comparisons, for the pytest plugin (and anything else that collects them)."""

from __future__ import annotations

import datetime
from pathlib import Path

from .. import storage
from ..result import Comparison
from . import cards, html


def failure_summary(comparisons: list[Comparison], out_dir, title: str = "lightcheck: failed comparisons",
                    only_failures: bool = True) -> Path:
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
    """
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
            if c.extra_images:  # golden.png, golden-diff.png, ztest.png: shown under the card
                extra["extra_images"] = [
                    {"name": name, "src": f"cases/{cid}/{name}"} for name in c.extra_images]
            card_list.append(cards.card(c, tmp, f"cases/{cid}", card_id=cid, extra=extra))
            for name, image in c.extra_images.items():
                storage.write_png(tmp / "cases" / cid / name, image)
        page = html.render("failures.html.j2", title=title, cards=card_list,
                           generated=datetime.datetime.now().astimezone().isoformat(
                               timespec="seconds"))
        storage.write_text(tmp / "index.html", page)
    return out_dir / "index.html"
