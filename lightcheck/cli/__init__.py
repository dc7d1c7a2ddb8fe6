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

from .. import interrupts
from . import ablate, check, compare, lab, render, report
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
COMMANDS = (check, render, compare, ablate, report, lab)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lightcheck",
        description="What the classic local lighting model costs, measured against Mitsuba 3.",
        epilog=docs_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=version_text())
    add_variant_option(parser, default=None)
    parser.add_argument("--allow-large", action="store_true",
                        help="lift the size limits on pixels, samples, triangles, lights and mesh "
                             "files (docs/limits.md; or set LIGHTCHECK_ALLOW_LARGE=1)")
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
        with scenes.limits.allowing(args.allow_large):
            return _run(args)


def _run(args) -> int:
    try:
        return args.func(args)
    except (scenes.SceneError, InputError, ValueError) as exc:
        print(f"lightcheck: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:  # an output that cannot be written after all (disk full, ...)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"lightcheck: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_INPUT
    except RuntimeSetupError as exc:
        print(f"lightcheck: {exc}", file=sys.stderr)
        return EXIT_SETUP
    except KeyboardInterrupt:
        print("lightcheck: interrupted", file=sys.stderr)
        return 130
