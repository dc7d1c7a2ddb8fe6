"""Every case of a run, passing or not: the results file (``results.json``), the JUnit XML
properties and the terminal summary's worst margins (docs/pytest-plugin.md, "Every case's
figures").

A case is recorded as a plain dict (:func:`case_record`) where it is measured, travels to the
xdist controller with its test's report, and gets its test's pytest outcome there
(:func:`outcome_of`): ``passed``, ``failed``, ``xfailed``, ``xpassed`` or ``skipped``, as
pytest counts them.
"""

from __future__ import annotations

import json
from collections import Counter

from lightcheck.store.result import Comparison, json_safe

#: The results file, in the results folder (``--lightcheck-results``).
RESULTS_FILE = "results.json"
#: How many of the smallest margins the terminal summary lists.
WORST_SHOWN = 5
#: The results file's format; a change that breaks a reader bumps it.
RESULTS_FORMAT = 2  # 2: each case's metrics headline first (lightcheck-comparison/2)


def margin(check: dict) -> float | None:
    """How far a threshold check lies on the passing side (negative: it fails; None: no value)."""
    if check["value"] is None:
        return None
    diff = check["value"] - check["threshold"]
    return diff if check["op"] == ">=" else -diff


def case_record(c: Comparison) -> dict:
    """One case as JSON: :meth:`Comparison.as_dict` (figures, thresholds, golden, z-test), its
    test id, and each threshold's ``margin``."""
    data = json_safe(c.as_dict())
    data.pop("lines", None)
    data["nodeid"] = c.nodeid
    for check in data["checks"]:
        check["margin"] = margin(check)
    return data


def properties(record: dict) -> list[tuple[str, object]]:
    """A case as JUnit XML properties (``item.user_properties``): ``lightcheck.<case>.<metric>``
    with its value, ``...<metric>.threshold`` (``op`` prefixed: ``>=0.85``), and the verdict."""
    name = (
        record["name"]
        if record.get("renderer") in (None, "local")
        else f"{record['name']}[{record['renderer']}]"
    )
    base = f"lightcheck.{name}"
    out: list[tuple[str, object]] = []
    for check in record["checks"]:
        out.append((f"{base}.{check['metric']}", check["value"]))
        out.append((f"{base}.{check['metric']}.threshold", f"{check['op']}{check['threshold']}"))
    figures = record.get("metrics") or {}  # the headline, over the covered pixels where known
    if figures.get("over") == "covered":
        for key in ("psnr", "relmse", "energy_ratio", "hdr_flip"):
            if key in figures and not any(c["metric"] == key for c in record["checks"]):
                out.append((f"{base}.covered.{key}", figures[key]))
    out.append((f"{base}.passed", record["passed"]))
    return out


def outcome_of(report) -> str:
    """The test's outcome as pytest's summary counts it (from its call report, or a failed or
    skipped set-up)."""
    if hasattr(report, "wasxfail"):
        return "xfailed" if report.skipped else "xpassed"
    return report.outcome


def counts(records: list[dict]) -> str:
    """``"4 failed, 2 xfailed, 6 passed"``: the cases by their test's outcome, pytest's order."""
    tally = Counter(r.get("outcome", "passed") for r in records)
    order = ["failed", "passed", "skipped", "xfailed", "xpassed"]
    return ", ".join(f"{tally[k]} {k}" for k in order if tally[k])


def worst(records: list[dict], n: int = WORST_SHOWN) -> list[tuple[float, dict, dict]]:
    """The ``n`` threshold checks closest to failing (or furthest past it), smallest margin first."""
    rows = [(check["margin"], r, check) for r in records for check in r["checks"]]
    return sorted(rows, key=lambda t: float("-inf") if t[0] is None else t[0])[:n]


def worst_line(margin_: float | None, record: dict, check: dict) -> str:
    """One line of the terminal summary: margin, test id, figure against its threshold."""
    who = record.get("nodeid") or record["name"]
    if record.get("renderer") not in (None, "local"):
        who += f" [{record['renderer']}]"
    value = "n/a" if check["value"] is None else f"{check['value']:.4f}"
    shown = "    n/a" if margin_ is None else f"{margin_:+.4f}"
    outcome = record.get("outcome")
    tail = f" ({outcome})" if outcome not in (None, "passed") else ""
    return f"  {shown}  {who}: {check['metric']} {value} (expect {check['op']} {check['threshold']:g}){tail}"


def results_text(records: list[dict]) -> str:
    """The results file: ``{"format", "counts", "cases": [...]}``, cases in test order."""
    tally = Counter(r.get("outcome", "passed") for r in records)
    return (
        json.dumps(
            {"format": RESULTS_FORMAT, "counts": dict(sorted(tally.items())), "cases": records},
            indent=2,
            allow_nan=False,
        )
        + "\n"
    )
