"""The report.json of ``report_helpers.build_once`` as main produced it before the result-model
refactor (issue 10), with the fields that change from run to run taken out.

``stable(report)`` is what is compared: every scene entry and the approximations, without
times, dates, paths, cache states and versions. ``tests/fixtures/report_baseline.json`` was
written by ``stable()`` of a run of the old code; regenerate it (only for a change to the
figures you meant) with ``python tests/report_baseline.py --build`` (or from a report.json
built the same way: ``python tests/report_baseline.py REPORT.json``).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "report_baseline.json"

#: Keys whose values depend on the run (clock, date, machine, cache state, where files are).
VOLATILE = {
    "generated",
    "versions",
    "timing",
    "timing_ms",
    "cold_ms",
    "warm_ms",
    "warm_runs",
    "render_ms",
    "cached",
    "key",
    "measured",
    "reference_warm_ms",
    "file",
    "local_ms",
    "monte_carlo_ms",
    "matching_cost",  # which Monte Carlo point is cheapest: timing
    "seconds",
    "scene_file",  # a converged reference's wall time (issue 15); where the scene is
    "half_ms",
}  # half B's time of a converged reference (the noise floor's time)


def stable(value):
    """``value`` without the volatile keys, recursively."""
    if isinstance(value, dict):
        return {k: stable(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [stable(v) for v in value]
    return value


def differences(old, new, path="", rel=1e-4, abs_=1e-6) -> list[str]:
    """Where ``new`` lacks or changes what ``old`` has (keys ``new`` adds are allowed)."""
    out = []
    if isinstance(old, dict):
        if not isinstance(new, dict):
            return [f"{path}: was a table, now {type(new).__name__}"]
        for k, v in old.items():
            if k not in new:
                out.append(f"{path}.{k}: missing")
            else:
                out += differences(v, new[k], f"{path}.{k}", rel, abs_)
    elif isinstance(old, list):
        if not isinstance(new, list) or len(new) != len(old):
            return [f"{path}: list of {len(old)} became {new if not isinstance(new, list) else len(new)}"]
        for i, (a, b) in enumerate(zip(old, new)):
            out += differences(a, b, f"{path}[{i}]", rel, abs_)
    elif isinstance(old, float) and isinstance(new, (int, float)) and not isinstance(new, bool):
        if not math.isclose(old, new, rel_tol=rel, abs_tol=abs_):
            out.append(f"{path}: {old!r} -> {new!r}")
    elif old != new:
        out.append(f"{path}: {old!r} -> {new!r}")
    return out


def scenes_part(report: dict) -> dict:
    return stable(
        {
            "summary": report["summary"],
            "scenes": report["scenes"],
            "approximations": report["approximations"],
            "format": report["format"],
        }
    )


def build() -> dict:
    """Build the report the test builds (``report_helpers.build_once``) and return its JSON."""
    import tempfile

    import report_helpers

    class _Factory:
        def mktemp(self, name):
            return Path(tempfile.mkdtemp(prefix=name))

    built = report_helpers.build_once(_Factory())
    if built["rc"] != 0:
        raise SystemExit(built["stderr"])
    return json.loads((built["out"] / "report.json").read_text(encoding="utf-8"))


if __name__ == "__main__":
    # python tests/report_baseline.py REPORT.json   or   python tests/report_baseline.py --build
    if sys.argv[1] == "--build":
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        data = build()
    else:
        data = json.loads(Path(sys.argv[1]).read_text(encoding="utf-8"))
    FIXTURE.parent.mkdir(parents=True, exist_ok=True)
    FIXTURE.write_text(json.dumps(scenes_part(data), indent=1) + "\n", encoding="utf-8")
    print(f"wrote {FIXTURE}")
