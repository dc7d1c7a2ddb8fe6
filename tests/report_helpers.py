"""One tiny report, built once per test process and shared by test_report.py and test_browser.py.

Two scenes at 64x48: a test scene whose title and description carry HTML
(``<script>``, ``&``) and whose ``[expect]`` fails, and the library's spot
light scene (ambient light: a Monte Carlo reference and sweep). References go
to a cache under the build folder, never the user's.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

from conftest import ROOT, VARIANT

RESOLUTION = "64x48"

HOSTILE_TITLE = 'Sphere <script>alert("title")</script> & friends'
HOSTILE_DESCRIPTION = 'A <b>bold</b> claim & an <img src=x onerror="alert(1)"> tag.'

SCENE = f"""
format = 2
title = '{HOSTILE_TITLE}'
description = '{HOSTILE_DESCRIPTION}'
[camera]
eye = [0.0, 1.5, 5.0]
target = [0.0, 0.3, 0.0]
fov = 35.0
resolution = [320, 240]
spp = 2
[materials.red]
kd = [0.6, 0.15, 0.1]
ks = [0.4, 0.4, 0.4]
shininess = 30.0
[materials.floor]
kd = [0.5, 0.5, 0.5]
[[objects]]
shape = "sphere"
detail = 16
material = "red"
translate = [0.0, 1.0, 0.0]
[[objects]]
shape = "plane"
material = "floor"
scale = [3.0, 1.0, 3.0]
[[lights]]
type = "point"
position = [2.0, 4.0, 2.0]
color = [6.0, 6.0, 6.0]
[local]
preset = "classic"
# format 1's classic, kept when the scene moved to format 2 (the baseline's figures)
normal_matrix = "model"
renormalize_fragment = false
interpolate = "all"
one_sided = true
[expect]
ssim = 0.9999
flip = 0.0001
"""

#: a small delta-light scene, a file per title and light position (shards, measurement cache)
DELTA_SCENE = """
title = "{title}"
description = "Lit from x = {x}."
[camera]
eye = [0.0, 1.0, 5.0]
target = [0.0, 0.3, 0.0]
fov = 35.0
resolution = [320, 240]
spp = 2
[materials.m]
kd = [0.6, 0.3, 0.2]
ks = [0.3, 0.3, 0.3]
shininess = 20.0
[[objects]]
shape = "sphere"
detail = 12
material = "m"
[[lights]]
type = "point"
position = [{x}, 3.0, 2.0]
color = [5.0, 5.0, 5.0]
"""

LIBRARY_SCENE = ROOT / "scenes" / "spot_pawns.toml"

_built: dict[str, Path] = {}


def without_expect(text: str) -> str:
    """Scene TOML without its ``[expect]`` table (library thresholds are for another resolution)."""
    out, skipping = [], False
    for line in text.splitlines():
        if line.strip().startswith("["):
            skipping = line.strip() == "[expect]"
        if not skipping:
            out.append(line)
    return "\n".join(out) + "\n"


def library_copy(folder: Path) -> Path:
    """The library's spot light scene, without thresholds (it then has none: "no thresholds")."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LIBRARY_SCENE.name
    path.write_text(without_expect(LIBRARY_SCENE.read_text(encoding="utf-8")), encoding="utf-8")
    return path


def scene_file(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "hostile.toml"
    path.write_text(SCENE, encoding="utf-8")
    return path


@contextlib.contextmanager
def cache_at(path: Path):
    """``LIGHTCHECK_CACHE`` pointed at ``path`` for the duration."""
    old = os.environ.get("LIGHTCHECK_CACHE")
    os.environ["LIGHTCHECK_CACHE"] = str(path)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("LIGHTCHECK_CACHE", None)
        else:
            os.environ["LIGHTCHECK_CACHE"] = old


def build_once(tmp_path_factory) -> dict:
    """Run ``lightcheck report`` once (through the CLI); returns its paths and what it printed."""
    if "out" not in _built:
        from lightcheck.cli import main

        root = tmp_path_factory.mktemp("report")
        scene = scene_file(root / "scenes")
        out = root / "reports" / "latest"
        stdout, stderr = io.StringIO(), io.StringIO()
        with cache_at(root / "cache"), contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            rc = main(
                [
                    "--variant",
                    VARIANT,
                    "report",
                    str(library_copy(root / "scenes")),
                    str(scene),
                    "--resolution",
                    RESOLUTION,
                    "--out",
                    str(out),
                ]
            )
        _built.update(
            root=root,
            scene=scene,
            out=out,
            rc=rc,
            stdout=stdout.getvalue(),
            stderr=stderr.getvalue(),
            cache=root / "cache",
        )
    return dict(_built)
