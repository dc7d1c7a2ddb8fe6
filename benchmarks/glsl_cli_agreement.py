"""The done-when check of issue 12, through the command line, at every library scene's own size.

For each scene (``scenes/*.toml``, ``scenes/calibration/*.toml``) it runs, in one process,
``lightcheck render S --renderer R [--preset classic] --out X.exr`` (``lightcheck.cli.main``)
and prints the median |diff| (max over channels) over covered pixels away from the
silhouette band (the GLSL renderer's object-id band, ``glsl.Renderer.interior``) for

- ``classic`` (median and p99): ``--renderer glsl --preset classic`` against ``--renderer
  local --preset classic`` (the like-for-like pair: ``--preset`` replaces the file's ``[local]``
  in both);
- ``as-is``: ``--renderer glsl`` (the file's ``[local]``) against ``--renderer local --preset
  classic``, the issue's literal pair; it differs wherever ``[local]`` sets a key ``--preset``
  drops (shading, attenuation, ...);
- ``own``: ``--renderer glsl`` against ``--renderer local``, both with the file's ``[local]``
  (``glsl.unsupported`` says where the built-in shaders cannot follow it);
- ``grid``: the matched sample grid (``testkit.glsl_agreement.agreement``, the local model on
  Mitsuba's stratified sampler without jitter), lecture-correct classic: the renderers' own
  difference with the sampling noise taken out.

The CLI's local model samples with Mitsuba's ``independent`` sampler, so ``classic`` includes
its sampling noise (``--spp 256`` shows it shrink). Run:
``python benchmarks/glsl_cli_agreement.py [--resolution WxH] [--spp N] [SCENE...]``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", help="instead of each scene's own")
    parser.add_argument("--spp", help="samples per pixel for both renderers, instead of the scene's")
    parser.add_argument("scenes", nargs="*")
    args = parser.parse_args()

    import numpy as np

    from lightcheck import glsl, scenes
    from lightcheck.runs import session
    from lightcheck.store import storage

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # testkit/ (not installed)
    from lightcheck.cli import main as cli
    from testkit import glsl_agreement as helpers

    session.start()
    paths = [Path(p).resolve() for p in args.scenes] or scenes.library() + scenes.library(
        "calibration/*.toml"
    )
    size = ["--resolution", args.resolution] if args.resolution else []
    size += ["--spp", args.spp] if args.spp else []
    tmp = Path(tempfile.mkdtemp(prefix="glsl-cli-"))

    def render(path, renderer, *extra):
        out = tmp / f"{path.stem}-{renderer}-{'-'.join(extra) or 'own'}.exr"
        with contextlib.redirect_stdout(io.StringIO()):
            rc = cli(["render", str(path), "--renderer", renderer, *extra, *size, "--out", str(out)])
        assert rc == 0, (path, renderer, extra, rc)
        return storage.read_image(out)

    print(
        f"{'scene':32s} {'size':>8s} {'classic':>9s} {'p99':>9s} {'as-is':>9s} {'own':>9s} {'grid':>9s} "
        f"{'interior':>8s}  not built in (own)"
    )
    for path in paths:
        scene = scenes.load(path)
        if args.resolution:
            scene = scenes.with_overrides(
                scene, {"camera.resolution": [int(v) for v in args.resolution.split("x")]}
            )
        if args.spp:
            scene = scenes.with_overrides(scene, {"camera.spp": int(args.spp)})
        inner, _ = glsl.Renderer(scene).interior()
        g_classic = render(path, "glsl", "--preset", "classic")
        l_classic = render(path, "local", "--preset", "classic")
        g_own, l_own = render(path, "glsl"), render(path, "local")

        def median(a, b):
            return float(np.median(np.abs(a - b).max(axis=2)[inner]))

        def p99(a, b):
            return float(np.percentile(np.abs(a - b).max(axis=2)[inner], 99))

        grid = helpers.agreement(helpers.lecture_scene(scene))["median"]
        w, h = scene.camera.resolution
        print(
            f"{str(path.relative_to(scenes.LIBRARY_DIR)):32s} {f'{w}x{h}':>8s} "
            f"{median(g_classic, l_classic):9.2e} {p99(g_classic, l_classic):9.2e} {median(g_own, l_classic):9.2e} "
            f"{median(g_own, l_own):9.2e} {grid:9.2e} {inner.mean():8.2f}  "
            f"{'; '.join(glsl.unsupported(scene)) or '-'}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
