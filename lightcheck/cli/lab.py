"""``lightcheck lab``: the lecture's model, live in the browser, against the physics (docs/lab.md)."""

from __future__ import annotations

import sys
import threading
import webbrowser
from pathlib import Path

from lightcheck import scenes

from ..runs import renderers, session
from .options import (
    InputError,
    add_allow_large,
    add_scene_argument,
    add_under_test_option,
    load_scene,
    parse_resolution,
)


def run(args) -> int:
    from ..lab import Lab

    if not 0 <= args.port <= 65535:
        raise InputError(f"--port {args.port}: must be in 0..65535 (0 picks a free port)")
    scene = load_scene(args.scene, args)
    resolution = parse_resolution(args.size)
    scenes.with_overrides(
        scene,
        {"camera.resolution": resolution},  # the limits, before serving
        name=f"{Path(args.scene).name} (--size)",
    )
    glsl = args.renderer == "glsl"
    if glsl or scene.glsl is not None:
        renderers.check_setup("glsl")
    session.start(args.variant)
    save_to = Path(args.save) if args.save else Path(f"{Path(args.scene).stem}.lab.toml")
    try:
        lab = Lab(scene, port=args.port, resolution=resolution, glsl=glsl, save_to=save_to.resolve())
    except OSError as exc:
        raise InputError(f"--port {args.port}: cannot listen on 127.0.0.1: {exc.strerror or exc}") from None
    print(f"lightcheck lab: {lab.url}", flush=True)
    print(f"lightcheck lab: 'save scene' writes {save_to}; Ctrl-C stops", file=sys.stderr)
    if not args.no_browser:
        threading.Timer(0.5, webbrowser.open, args=(lab.url,)).start()
    lab.serve()
    return 0


def register(sub):
    p = sub.add_parser("lab", help="the local model live in the browser, against the reference")
    add_scene_argument(p)
    add_allow_large(p)
    p.add_argument("--port", type=int, default=0, help="port on 127.0.0.1 (default 0: a free one)")
    p.add_argument("--no-browser", action="store_true", help="print the address, open no browser")
    add_under_test_option(
        p,
        "glsl: show the GLSL renderer's image too (a scene with [glsl] always does)",
        dest="renderer",
        default="local",
    )
    p.add_argument("--size", default="256x192", help="the lab's frame, WIDTHxHEIGHT (default 256x192)")
    p.add_argument(
        "--save",
        metavar="FILE.toml",
        help="where 'save scene' writes (default: SCENE's name + .lab.toml, here)",
    )
    p.set_defaults(func=run)
    return p
