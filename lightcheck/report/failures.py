"""A page of failed comparisons, for the pytest plugin (and anything else that collects them)."""

from __future__ import annotations

import datetime
from pathlib import Path

from . import atomic, cards, html


def _failed(case) -> bool:
    passed = getattr(case, "passed", None)
    if passed is None:
        checks = getattr(case, "checks", None) or []
        passed = all((c.passed if hasattr(c, "passed") else dict(c).get("passed", True))
                     for c in checks)
    return not passed


def failure_summary(cases, out_dir, title: str = "lightcheck: failed comparisons",
                    only_failures: bool = True) -> Path:
    """Write ``out_dir/index.html`` showing each failing case as a scene card; returns its path.

    ``cases``: an iterable of :class:`lightcheck.compare.Comparison` objects,
    or anything shaped like one:

    - ``local``, ``reference``: linear float32 RGB arrays, (H, W, 3), same shape
      (at least 11 x 11 pixels, the SSIM window);
    - ``metrics``: a :class:`lightcheck.metrics.Metrics` (its maps become the
      difference, SSIM and FLIP images), or ``None`` to compute it here;
    - ``checks``: a list of :class:`lightcheck.compare.Check` (or dicts with
      ``metric``, ``value``, ``threshold``, ``op`` (">=" / "<=") and
      ``passed``);
    - a title: ``case.title``, else ``case.scene.title``.

    Optional attributes, shown when present: ``description`` (else
    ``scene.description``), ``local_timing`` (``timing.Timing``),
    ``reference_meta`` (the dict of ``reference.render_cached``), ``nodeid`` (the
    pytest test id) and ``note`` (one line of text, e.g. the assertion message).

    A case fails when ``case.passed`` is false or, without that attribute,
    when any check fails; passing cases are left out (``only_failures=False``
    keeps them). All text from the cases is HTML-escaped. The folder holds
    ``index.html`` and one sub-folder of PNGs per case; it is written beside
    ``out_dir`` and moved into place at the end, replacing what was there.
    With no failures the page says so.
    """
    cases = [c for c in cases if (_failed(c) or not only_failures)]
    out_dir = Path(out_dir)
    with atomic.folder(out_dir) as tmp:
        taken: set[str] = set()
        card_list = []
        for case in cases:
            name = getattr(case, "nodeid", None) or cards.case_title(case)
            cid = cards.slug(name, taken)
            extra = {}
            if getattr(case, "nodeid", None):
                extra["nodeid"] = str(case.nodeid)
            if getattr(case, "note", None):
                extra["note"] = str(case.note)
            card_list.append(cards.card(case, tmp, f"cases/{cid}", card_id=cid, extra=extra))
        page = html.render("failures.html.j2", title=title, cards=card_list,
                           generated=datetime.datetime.now().astimezone().isoformat(
                               timespec="seconds"))
        html.write_text(tmp / "index.html", page)
    return out_dir / "index.html"
