"""How long ``lightcheck lab`` takes from a change to the new local image, at 256x192.

The lab server runs in this process (port 0, its own thread); a websocket
client sends one change at a time and waits for the local image of that
change (the ``image`` message of its generation): the latency is the wall
time between the two, so it includes validation (``scenes.with_overrides``),
the render thread's queue, the local render, the sRGB/PNG encoding and the
websocket both ways. Three kinds of change, each ``--repeats`` times:

- ``local switch``: ``local.shading`` toggled between phong and gouraud once the
  reference has converged (no reference pass is in flight; each kernel has been
  compiled once before timing);
- ``shininess, seen values``: ``materials.phong8.shininess`` moved among values
  the renderer has already compiled, each change sent as soon as the previous one's
  image came back (a drag): the reference waits for the drag to stop
  (``engine.REFERENCE_DELAY``), so this is the local path alone;
- ``shininess, new values``: the same with a whole number never rendered before each time
  (what the slider sends, its step is 1), interleaved with the seen values: the shininess is
  a kernel parameter (``localmodel.numerics.param``), so no kernel is compiled for it;
- ``shininess, new fractions``: likewise with a fractional value never rendered before;
- ``shininess, after a pause``: a change 0.3 s after the previous one, when the
  reference of the previous state is being rendered (where in its work the change lands
  is left to chance);
- ``shininess, mid-reference-pass``: a change sent the moment the previous state's third
  reference pass is shown, so it lands as its fourth pass starts (the previous state is a
  value never rendered before each time, so its reference is not converged): the worst
  case for a lab whose local image waits for the pass in flight;
- ``shininess, during the figures``: a change sent the moment the previous state's
  figures without HDR-FLIP are shown, its reference converged, so it lands as its HDR-FLIP
  (0.6 s at 256x192) starts: the worst case for a lab whose figures share the server's
  process.

Run: ``python benchmarks/lab_latency.py [--scene scenes/specular_spheres.toml] [--repeats 20]``
(about two minutes on a quiet machine at 20 repeats). Prints the median and the 95th
percentile of each, and the load average before and after.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


async def _until(ws, predicate):
    while True:
        m = json.loads(await asyncio.wait_for(ws.recv(), 300))
        if predicate(m):
            return m


async def measure(lab, repeats: int) -> dict:
    import websockets

    url = f"ws://127.0.0.1:{lab.port}/ws?token={lab.token}"
    rows: dict[str, list[float]] = {}
    async with websockets.connect(url, origin=f"http://127.0.0.1:{lab.port}", max_size=2**24) as ws:
        await _until(ws, lambda m: m["type"] == "figures" and m.get("final"))  # the first frame settled
        gen = 0

        async def change(key, value, settle: bool) -> float:
            nonlocal gen
            start = time.perf_counter()
            await ws.send(json.dumps({"op": "set", "changes": {key: value}}))
            gen += 1
            await _until(ws, lambda m: m["type"] == "image" and m["image"] == "local" and m["gen"] == gen)
            elapsed = (time.perf_counter() - start) * 1e3
            if settle:
                await _until(ws, lambda m: m["type"] == "figures" and m.get("final") and m["gen"] == gen)
            return elapsed

        for shading in ("phong", "gouraud"):  # compile both once
            await change("local.shading", shading, True)
        rows["local switch"] = [
            await change("local.shading", ("phong", "gouraud")[i % 2], True) for i in range(repeats)
        ]
        seen = (8.0, 12.0)
        for v in seen:
            await change("materials.phong8.shininess", v, False)
        names = ("shininess, seen values", "shininess, new values", "shininess, new fractions")
        rows.update({name: [] for name in names})
        for i in range(repeats):  # interleaved, so the machine's drift falls on all alike
            for name, value in zip(names, (seen[i % 2], 20.0 + i, 20.37 + i)):
                rows[name].append(await change("materials.phong8.shininess", value, False))
        paused = []
        for i in range(repeats):
            await asyncio.sleep(0.3)  # the reference of the previous state has started
            paused.append(await change("materials.phong8.shininess", seen[i % 2], False))
        rows["shininess, after a pause"] = paused

        def of(kind, **fields):
            return lambda m: (
                m["type"] == kind and m["gen"] == gen and all(m.get(k) == v for k, v in fields.items())
            )

        mid = []
        for i in range(repeats):
            await change("materials.phong8.shininess", 100.5 + i, False)  # a new reference each time
            await _until(ws, of("reference", passes=3))  # its fourth pass starts now
            mid.append(await change("materials.phong8.shininess", seen[i % 2], False))
        rows["shininess, mid-reference-pass"] = mid
        for v in seen:  # both references converged (shared by physics key, kept)
            await change("materials.phong8.shininess", v, True)
        figures = []
        for i in range(repeats):
            await change("materials.phong8.shininess", seen[0], False)
            await _until(ws, of("figures", final=False))  # converged: its HDR-FLIP starts now
            figures.append(await change("materials.phong8.shininess", seen[1], False))
        rows["shininess, during the figures"] = figures
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default=str(ROOT / "scenes" / "specular_spheres.toml"))
    p.add_argument("--repeats", type=int, default=20)
    args = p.parse_args(argv)

    from lightcheck import scenes
    from lightcheck.lab import RESOLUTION, Lab
    from lightcheck.runs import session

    session.start(None)
    load_before = os.getloadavg()
    lab = Lab(scenes.load(args.scene), resolution=RESOLUTION).start()
    try:
        rows = asyncio.run(measure(lab, args.repeats))
    finally:
        lab.stop()
    w, h = RESOLUTION
    print(
        f"lightcheck lab: change -> new local image at {w}x{h}, {Path(args.scene).name}, "
        f"{os.cpu_count()} cores, {args.repeats} changes each"
    )
    print(f"{'change':<30} {'median ms':>10} {'p95 ms':>10} {'max ms':>10}")
    for name, times in rows.items():
        t = np.asarray(times)
        print(f"{name:<30} {np.median(t):10.1f} {np.percentile(t, 95):10.1f} {t.max():10.1f}")
    after = os.getloadavg()
    print(f"load average before {load_before[0]:.2f}, after {after[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
