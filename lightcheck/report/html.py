"""The HTML side of reports: one Jinja2 environment over ``lightcheck/templates/``.

Autoescaping is on for every template, so scene-provided text (titles,
descriptions, test ids) is always HTML-escaped. The CSS and JavaScript are
inlined from the package (no CDN, no network): a report is one folder that
opens from disk.
"""

from __future__ import annotations

import functools
from pathlib import Path

import jinja2
import matplotlib
from markupsafe import Markup
from matplotlib.colors import to_hex

TEMPLATES = Path(__file__).resolve().parent.parent / "templates"


def _magma_gradient(stops: int = 11) -> str:
    """CSS ``linear-gradient`` of matplotlib's magma, the colormap of every error map."""

    cmap = matplotlib.colormaps["magma"]
    return "linear-gradient(to right, " + ", ".join(to_hex(cmap(i / (stops - 1))) for i in range(stops)) + ")"


def _asset(name: str) -> Markup:
    """The text of a static asset (CSS, JS), inlined verbatim (trusted: it ships with the package)."""
    return Markup((TEMPLATES / name).read_text(encoding="utf-8"))


@functools.cache
def environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        autoescape=True,  # every template, whatever its extension
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.globals["asset"] = _asset
    env.globals["magma_gradient"] = _magma_gradient()
    return env


def render(template: str, **context) -> str:
    return environment().get_template(template).render(**context)
