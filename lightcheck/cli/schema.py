"""``lightcheck schema``: the scene format's JSON Schema, for editors (docs/editors.md)."""

from __future__ import annotations

from lightcheck.scenes import json_schema


def run(args) -> int:
    if args.path:
        print(json_schema.SHIPPED)
    else:
        print(json_schema.schema_text(), end="")
    return 0


def register(sub):
    p = sub.add_parser("schema", help="print the scene format's JSON Schema (for editors)")
    p.add_argument(
        "--path", action="store_true", help="print the path of the copy shipped in the package instead"
    )
    p.set_defaults(func=run)
    return p
