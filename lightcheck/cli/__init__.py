"""The ``lightcheck`` command line: one module per subcommand, shared options in ``options``.

``lightcheck`` and ``python -m lightcheck`` are the same (``lightcheck.entry``).
Exit codes: 0 success, 1 a threshold failed, 2 bad input (one line on
stderr: file, key, reason), 3 the machine cannot run the renderer (one line
saying how to fix it). Options common to every subcommand (``--variant``,
``--allow-large``) go before or after its name.
"""

from __future__ import annotations

import argparse
import sys

from lightcheck import scenes
from lightcheck.scenes.runtime import RuntimeSetupError

from ..plumbing import interrupts
from . import ablate, cache, check, compare, export, fit, importing, lab, render, report, schema
from .options import (
    EXIT_FAIL,
    EXIT_INPUT,
    EXIT_SETUP,
    InputError,
    add_variant_option,
    docs_epilog,
    version_text,
)

__all__ = ["main", "build_parser", "InputError", "EXIT_FAIL", "EXIT_INPUT", "EXIT_SETUP"]

#: The subcommands, in the order ``--help`` lists them.
COMMANDS = (check, render, compare, ablate, fit, report, importing, lab, schema, cache, export)


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad option is one line (values escaped and cut, docs/limits.md), exit 2."""

    def error(self, message):
        print(
            f"lightcheck: {scenes.shorten(' '.join(message.split()), 240)} (see {self.prog} --help)",
            file=sys.stderr,
        )
        raise SystemExit(EXIT_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="lightcheck",
        description="What the classic local lighting model costs, measured against Mitsuba 3.",
        epilog=docs_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=version_text())
    add_variant_option(parser, default=None)
    parser.add_argument(
        "--allow-large",
        action="store_true",
        help="lift the size limits on pixels, samples, triangles, lights and mesh "
        "files (docs/limits.md; or set LIGHTCHECK_ALLOW_LARGE=1)",
    )
    parser.add_argument(
        "--allow-outside",
        action="store_true",
        help="let a scene file name mesh and shader files (and a shader #include) "
        "outside its own folder (docs/limits.md; or set LIGHTCHECK_ALLOW_OUTSIDE=1)",
    )
    parser.add_argument(
        "--strict",
        action="store_true",
        help="refuse (exit 2) an asset (.gltf, .glb, .obj) with anything lightcheck "
        "would ignore, instead of listing it on stderr (docs/import.md)",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        p = command.register(sub)
        p.epilog = p.epilog or docs_epilog()  # a path is not wrapped (it stays copyable)
        p.formatter_class = argparse.RawDescriptionHelpFormatter
        add_variant_option(p, default=argparse.SUPPRESS)  # after the subcommand, too
    return parser


def main(argv: list[str] | None = None) -> int:
    with interrupts.handled():  # Ctrl-C / SIGTERM: clean up, one line, exit 130 / 143
        parser = build_parser()
        args = parser.parse_args(argv)
        with (
            scenes.limits.allowing(args.allow_large),
            scenes.limits.allowing_outside(args.allow_outside),
            scenes.importers.strictly(args.strict),
        ):
            return _run(args)


def _line(message) -> str:
    """An error as one line under 300 characters, control and bidi characters escaped."""
    return scenes.shorten(str(message).replace("\n", " "), 260)


def _run(args) -> int:
    try:
        return args.func(args)
    except (scenes.SceneError, InputError, ValueError) as exc:
        print(f"lightcheck: {_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:  # an output that cannot be written after all (disk full, ...)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"lightcheck: {_line(f'{where}{exc.strerror or exc}')}", file=sys.stderr)
        return EXIT_INPUT
    except RuntimeSetupError as exc:
        print(f"lightcheck: {_line(exc)}", file=sys.stderr)
        return EXIT_SETUP
    except KeyboardInterrupt:
        print("lightcheck: interrupted", file=sys.stderr)
        return 130
