"""The HTML side of reports: one Jinja2 environment over ``lightcheck/templates/``.

Autoescaping is on for every template, so scene-provided text (titles,
descriptions, test ids) is always HTML-escaped. The CSS and JavaScript are
inlined from the package (no CDN, no network): a report is one folder that
opens from disk.
"""

from __future__ import annotations

import functools
import os
import tempfile
from pathlib import Path

import jinja2
from markupsafe import Markup

TEMPLATES = Path(__file__).resolve().parent.parent / "templates"


def _magma_gradient(stops: int = 11) -> str:
    """CSS ``linear-gradient`` of matplotlib's magma, the colormap of every error map."""
    import matplotlib
    from matplotlib.colors import to_hex

    cmap = matplotlib.colormaps["magma"]
    return "linear-gradient(to right, " + ", ".join(
        to_hex(cmap(i / (stops - 1))) for i in range(stops)) + ")"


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


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
