"""What the subcommands share: exit codes, the input error, the scene options and their loading."""

from __future__ import annotations

import argparse
from importlib import metadata
from pathlib import Path

from lightcheck import scenes
from lightcheck.scenes import tempfiles

from ..runs import renderers, scene_options

EXIT_OK, EXIT_FAIL, EXIT_INPUT, EXIT_SETUP = 0, 1, 2, 3


InputError = scene_options.InputError  # bad user input; the message is the one line to print


def version_text() -> str:
    """``lightcheck 0.1.0 (mitsuba 3.9.1, drjit 1.5.0)``: read from the installed metadata
    (importing Mitsuba would cost a second)."""
    from lightcheck import __version__

    def installed(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    return f"lightcheck {__version__} (mitsuba {installed('mitsuba')}, drjit {installed('drjit')})"


def docs_folder() -> Path:
    """Where the documentation is: shipped in the package (``lightcheck/docs``, pyproject's
    package-data; docs/architecture.md, "Where the docs are"), else the checkout's ``docs/``
    (an editable install or a source tree)."""
    package = Path(__file__).resolve().parent.parent
    installed = package / "docs"
    return installed if installed.is_dir() else package.parent / "docs"


def docs_epilog() -> str:
    """What ``--help`` says of the ``docs/NAME.md`` it names: where they are on this machine."""
    return f"docs/NAME.md: the documentation, installed in {docs_folder()}"


def add_variant_option(p: argparse.ArgumentParser, default) -> None:
    """``--variant``, accepted before the subcommand and after it (``default=SUPPRESS`` there,
    so that a value given before is kept)."""
    p.add_argument(
        "--variant",
        default=default,
        metavar="VARIANT",
        help="Mitsuba variant: llvm_ad_rgb (default, any CPU) or cuda_ad_rgb "
        "(an NVIDIA GPU); others are refused",
    )


def add_scene_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", metavar="SCENE", help="a scene file (TOML, docs/scene-format.md)")


def progress(args, desc: str, total: int | None = None, unit: str = "step"):
    """Progress on stderr (:func:`lightcheck.progress.bar`): a tqdm bar on a terminal, a
    line a minute in a log (no carriage returns); silent under ``--json`` (stdout is then one
    JSON object) and ``--quiet``."""
    from lightcheck.plumbing.progress import bar

    quiet = getattr(args, "json", False) or getattr(args, "quiet", False)
    return bar(desc=desc, total=total, unit=unit, enabled=not quiet)


def add_allow_large(p: argparse.ArgumentParser) -> None:
    """``--allow-large`` on a sub-command too (``lightcheck render s.toml --allow-large``)."""
    p.add_argument(
        "--allow-large",
        action="store_true",
        default=argparse.SUPPRESS,
        help="lift the size limits on pixels, samples, triangles, lights and mesh "
        "files (docs/limits.md; or set LIGHTCHECK_ALLOW_LARGE=1)",
    )
    p.add_argument(
        "--allow-outside",
        action="store_true",
        default=argparse.SUPPRESS,
        help="let the scene name files outside its folder (docs/limits.md)",
    )


def add_scene_options(p: argparse.ArgumentParser) -> None:
    """--preset, --set, --spp, --resolution, --allow-large: how a command changes its scene."""
    add_allow_large(p)
    p.add_argument(
        "--preset",
        choices=scenes.schema.PRESET_NAMES,
        help="render the local model with this preset (replaces the file's [local])",
    )
    add_set_option(
        p,
        "override a scene key, e.g. local.shading=gouraud; array items by index, "
        "e.g. objects.0.material=red or camera.eye.1=2 (repeatable)",
    )
    p.add_argument("--spp", type=int, help="samples per pixel (camera.spp / reference spp)")
    p.add_argument("--resolution", help="WIDTHxHEIGHT, e.g. 256x144")


def add_set_option(p: argparse.ArgumentParser, help: str) -> None:
    """``--set KEY=VALUE`` (repeatable) into ``args.overrides``."""
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=help)


def add_scene_command(sub, name: str, help: str) -> argparse.ArgumentParser:
    """A subcommand on one scene: ``SCENE``, the scene options and ``--json``."""
    p = sub.add_parser(name, help=help)
    add_scene_argument(p)
    add_scene_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object (and no progress)")
    return p


def add_renderer_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--renderer", choices=list(renderers.RENDERERS), default="local")


def add_under_test_option(
    p: argparse.ArgumentParser, help: str, dest: str = "under_test", default: str | None = None
) -> None:
    """``--renderer``: one of the renderers under test (:func:`renderers.under_test_names`)."""
    p.add_argument("--renderer", dest=dest, choices=renderers.under_test_names(), default=default, help=help)


def parse_resolution(text: str) -> list[int]:
    return scene_options.parse_resolution(text, cli=True)


#: The most warm runs ``--repeats`` may ask for (a median of 100 is as good as of a billion).
MAX_REPEATS = 100


def check_repeats(value: int) -> int:
    """``--repeats`` in 1..MAX_REPEATS (0, -1 and 1000000000 are one line, exit 2)."""
    if not 1 <= value <= MAX_REPEATS:
        raise InputError(f"--repeats {value}: must be 1..{MAX_REPEATS} (warm runs; their median is reported)")
    return value


def load_scene(path: str, args) -> scenes.Scene:
    """Load a scene file and apply --preset, --set, --resolution and --spp, validated again
    (:func:`lightcheck.scene_options.apply`, which the Python API uses too).

    A relative path in ``--set`` (``glsl.vertex=my.vert``) is relative to the scene file's
    folder, like the paths in the file (one rule; the error says so).

    ``--spp`` sets ``camera.spp`` when the local model or GLSL renders; for
    the reference it is the reference's spp, passed on by the command.
    """
    return scene_options.apply(
        scenes.load(path),
        name=str(path),
        preset=getattr(args, "preset", None),
        overrides=getattr(args, "overrides", []),
        resolution=getattr(args, "resolution", None),
        spp=getattr(args, "spp", None),
        renderer=getattr(args, "renderer", "local"),
        base_dir=Path(path).parent,
        cli=True,
    )


def check_out_file(out: str) -> None:
    """Refuse (one line) an --out image that cannot be written, before anything renders."""
    if Path(out).is_dir():
        raise InputError(f"--out {out}: is a folder; give an image file name")
    try:
        tempfiles.probe_writable(out)
    except NotADirectoryError as exc:
        raise InputError(f"--out {out}: {exc.filename} is not a folder") from None
    except OSError as exc:
        where = exc.filename or Path(out).absolute().parent
        raise InputError(f"--out {out}: cannot write in {where} ({exc.strerror or exc})") from None
