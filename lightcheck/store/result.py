"""The result of comparing a local render with a reference: one frozen :class:`Comparison`.

``lightcheck compare``, the regression checks behind the pytest plugin, the
report and the plugin's failure page all produce or read this one shape;
``compare --json``, ``case.json`` and each scene's ``comparison`` in
``report.json`` are :meth:`Comparison.as_dict`.

A comparison carries typed checks, each with ``passed``, ``describe()`` (one
line: the measured value next to its limit), ``as_dict()`` and ``row()`` (the
line of a report card's check list):

- :class:`Threshold` -- an ``[expect]`` limit on a metric (SSIM at least, FLIP at most);
- :class:`GoldenCheck` -- the local render against its stored golden;
- :class:`lightcheck.ztest.ZTest` -- a Monte Carlo render against a reference and its variance;
- :class:`Problem` -- something that failed without a number (a refused scene file, a stale
  golden); its ``kind`` is what code tests, never its text.

This module imports nothing heavy (no Mitsuba, no metrics libraries): the
pytest plugin reads it at start-up.
"""

from __future__ import annotations

import copyreg
import io
import math
import pickle
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Mapping

if TYPE_CHECKING:  # annotations only: importing them pulls in Mitsuba / scikit-image (and NumPy:
    # the pytest plugin imports this module on every pytest run, which then costs nothing)
    import numpy as np

    from ..figures.metrics import Metrics
    from ..figures.timing import Timing
    from ..figures.ztest import ZTest
    from .storage import SceneGoldens

#: Thresholds of a check that sets none (a scene file without them in ``[expect]``).
DEFAULT_SSIM = 0.90
DEFAULT_FLIP = 0.10

#: Local-model goldens: a pixel matches when every channel has
#: ``|new - golden| <= GOLDEN_RTOL * |golden| + GOLDEN_ATOL`` (linear), and the
#: image matches when at most ``GOLDEN_OUTLIER_SHARE`` of its pixels do not.
#: The local model is deterministic: on one machine renders are identical;
#: the tolerance absorbs another CPU's float rounding, and the outlier share
#: (0.1%) a silhouette sample that lands on the other side of an edge.
GOLDEN_RTOL = 1e-4
GOLDEN_ATOL = 1e-5
GOLDEN_OUTLIER_SHARE = 1e-3


def _row(metric: str, value: float, threshold: float, at_least: bool, passed: bool) -> dict:
    return {
        "metric": metric,
        "value": value,
        "threshold": threshold,
        "op": ">=" if at_least else "<=",
        "passed": passed,
    }


# -- the checks ------------------------------------------------------------------


@dataclass(frozen=True)
class Threshold:
    """One ``[expect]`` limit: ``value`` measured, ``threshold``, and which way it must lie.

    ``pixels``: which figure was checked, ``"covered"`` (over the covered
    pixels, the default of a scene check) or ``"full frame"`` (no mask known).
    """

    metric: str
    value: float
    threshold: float
    at_least: bool
    pixels: str = "full frame"

    @property
    def passed(self) -> bool:
        return self.value >= self.threshold if self.at_least else self.value <= self.threshold

    def describe(self) -> str:
        op = ">=" if self.at_least else "<="
        verdict = "pass" if self.passed else "FAIL"
        where = ", over the covered pixels" if self.pixels == "covered" else ""
        return f"{self.metric} {self.value:.4f} (expect {op} {self.threshold:g}): {verdict}{where}"

    def as_dict(self) -> dict:
        return {
            **_row(self.metric, self.value, self.threshold, self.at_least, self.passed),
            "pixels": self.pixels,
        }

    def row(self) -> dict:
        return _row(self.metric, self.value, self.threshold, self.at_least, self.passed)


@dataclass(frozen=True)
class GoldenCheck:
    """The local render against its stored golden (:func:`lightcheck.goldens.check`)."""

    path: Path
    max_abs: float
    share_outside: float
    pixels_outside: int
    rtol: float = GOLDEN_RTOL
    atol: float = GOLDEN_ATOL
    allowed_share: float = GOLDEN_OUTLIER_SHARE
    shape_mismatch: str | None = None

    @property
    def passed(self) -> bool:
        return self.shape_mismatch is None and self.share_outside <= self.allowed_share

    def describe(self) -> str:
        if self.shape_mismatch:
            return f"golden {self.path.name}: {self.shape_mismatch}: FAIL"
        verdict = "pass" if self.passed else "FAIL"
        return (
            f"golden {self.path.name}: {self.pixels_outside} pixels "
            f"({100 * self.share_outside:.2f}%) outside |diff| <= {self.rtol:g}*|golden| + "
            f"{self.atol:g} (expect <= {100 * self.allowed_share:g}%), max |diff| "
            f"{self.max_abs:.3g}: {verdict}"
        )

    def as_dict(self) -> dict:
        return {
            "path": str(self.path),
            "max_abs": self.max_abs,
            "share_outside": self.share_outside,
            "pixels_outside": self.pixels_outside,
            "rtol": self.rtol,
            "atol": self.atol,
            "allowed_share": self.allowed_share,
            "shape_mismatch": self.shape_mismatch,
            "passed": self.passed,
        }

    def row(self) -> dict:
        return _row(
            "golden (share of pixels off)", self.share_outside, self.allowed_share, False, self.passed
        )


@dataclass(frozen=True)
class Problem:
    """A failure without a measured value; ``kind`` says which (one of the constants below)."""

    kind: str
    text: str

    SCENE_REFUSED = "scene refused"
    STALE_REFERENCE = "stale reference golden"
    MISSING_GOLDEN = "missing golden"

    passed = False

    def describe(self) -> str:
        return f"{self.text}: FAIL"

    def as_dict(self) -> dict:
        return {"kind": self.kind, "text": self.text}

    def row(self) -> dict:
        return _row(self.text, 0.0, 1.0, True, False)


def thresholds(
    metrics: "Metrics",
    expect=None,
    *,
    ssim: float | None = None,
    flip: float | None = None,
    defaults: tuple = (None, None),
) -> tuple[Threshold, ...]:
    """The SSIM (at least) and mean-FLIP (at most) checks of ``metrics``.

    Each limit is the first set of: the explicit ``ssim`` / ``flip``, the
    scene's ``expect`` (its ``[expect]`` table), ``defaults``. A metric with
    no limit is not checked. The one place ``[expect]`` becomes checks.

    The figures checked are ``metrics.headline``: over the covered pixels
    when the comparison knows them (a scene was rendered: the scene checks,
    ``compare``, the report), else full-frame (two images given with no scene).
    """

    def pick(explicit, key, default):
        if explicit is not None:
            return float(explicit)
        from_scene = getattr(expect, key, None) if expect is not None else None
        return float(from_scene) if from_scene is not None else default

    out = []
    figures = metrics.headline
    pixels = "covered" if metrics.covered is not None else "full frame"
    s, f = pick(ssim, "ssim", defaults[0]), pick(flip, "flip", defaults[1])
    if s is not None:
        out.append(Threshold("ssim", figures.ssim, s, True, pixels))
    if f is not None:
        out.append(Threshold("flip", figures.flip, f, False, pixels))
    return tuple(out)


# -- what was rendered ------------------------------------------------------------


@dataclass(frozen=True)
class RenderInfo:
    """How one side of a comparison was made: the renderer, its spp, its times, its details.

    ``renderer``: a name of :data:`lightcheck.renderers.RENDERERS`, or
    ``"given"`` for an image the caller passed in. ``details``: what the
    renderer reports about itself (the reference: integrator, reason, spp,
    sampler, ``render_ms``, ``cached``...).
    """

    renderer: str
    spp: int | None = None
    timing: "Timing | None" = None
    details: Mapping = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "details", MappingProxyType(dict(self.details)))

    def as_dict(self) -> dict:
        out = {} if self.spp is None else {"spp": self.spp}
        if self.timing is not None:
            out.update(self.timing.as_dict())
        out.update((k, v) for k, v in self.details.items() if k != "sha256")
        return out


def _mapping_proxy(items: dict) -> Mapping:
    return MappingProxyType(items)


def pickled(value) -> bytes:
    """``value`` (a :class:`Comparison`, or anything holding one) pickled: its read-only
    mappings (``MappingProxyType``, which pickle refuses) as dicts that load read-only again.
    The one way lightcheck pickles a comparison (the plugin's workers, the report's cache)."""
    buffer = io.BytesIO()
    pickler = pickle.Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.dispatch_table = copyreg.dispatch_table.copy()
    pickler.dispatch_table[MappingProxyType] = lambda m: (_mapping_proxy, (dict(m),))
    pickler.dump(value)
    return buffer.getvalue()


# -- the comparison ---------------------------------------------------------------


def _frozen_images(images: Mapping) -> Mapping:
    return MappingProxyType(dict(images))


@dataclass(frozen=True)
class Comparison:
    """A local render against a reference: images, figures, checks, and how both were made.

    ``name`` identifies the case (a file name, a test id); ``title`` and
    ``description`` come from the scene. Images are linear float32 RGB
    (H, W, 3); ``variance`` is the reference's per-sample variance (XYZ) when
    it was rendered in this run (kept for updating goldens); ``extra_images``
    are uint8 RGB images written with the artefacts (e.g. ``ztest.png``).
    ``artefacts``: the files :func:`lightcheck.storage.write_artefacts` wrote.
    Derive changed copies with :meth:`but`.
    """

    name: str
    title: str = ""
    description: str = ""
    scene: object = None
    scene_path: Path | None = None
    local: np.ndarray | None = field(default=None, repr=False)
    reference: np.ndarray | None = field(default=None, repr=False)
    variance: np.ndarray | None = field(default=None, repr=False)
    metrics: "Metrics | None" = None
    thresholds: tuple[Threshold, ...] = ()
    golden: GoldenCheck | None = None
    ztest: "ZTest | None" = None
    problems: tuple[Problem, ...] = ()
    notes: tuple[str, ...] = ()
    local_info: RenderInfo | None = None
    reference_info: RenderInfo | None = None
    goldens: "SceneGoldens | None" = None
    nodeid: str | None = None
    extra_images: Mapping = field(default_factory=dict, repr=False)
    artefacts: tuple[Path, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "thresholds", tuple(self.thresholds))
        object.__setattr__(self, "problems", tuple(self.problems))
        object.__setattr__(self, "notes", tuple(self.notes))
        object.__setattr__(self, "extra_images", _frozen_images(self.extra_images))
        if not self.title:
            object.__setattr__(self, "title", getattr(self.scene, "title", None) or self.name)
        if not self.description:
            object.__setattr__(self, "description", getattr(self.scene, "description", None) or "")

    def but(self, **changes) -> "Comparison":
        """A copy with ``changes`` (``dataclasses.replace``)."""
        return replace(self, **changes)

    # -- verdicts

    @property
    def checks(self) -> tuple:
        """Every check, in the order messages list them: thresholds, golden, z-test, problems."""
        extra = tuple(c for c in (self.golden, self.ztest) if c is not None)
        return self.thresholds + extra + self.problems

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def thresholds_passed(self) -> bool:
        return all(c.passed for c in self.thresholds)

    def has_problem(self, kind: str) -> bool:
        return any(p.kind == kind for p in self.problems)

    @property
    def status(self) -> str:
        """``"fail"`` if a check fails, ``"pass"`` if all pass, ``"none"`` without checks."""
        if not self.checks:
            return "none"
        return "pass" if self.passed else "fail"

    # -- text

    def lines(self) -> list[str]:
        """Every measured value next to its limit, then the notes."""
        return [c.describe() for c in self.checks] + [f"note: {n}" for n in self.notes]

    def failure_lines(self) -> list[str]:
        return [c.describe() if not isinstance(c, Problem) else c.text for c in self.checks if not c.passed]

    @property
    def note(self) -> str:
        """The failures in one line (a card shows it)."""
        return "; ".join(self.failure_lines())

    @property
    def directory(self) -> Path | None:
        return self.artefacts[0].parent if self.artefacts else None

    @property
    def scene_version(self) -> str | None:
        """``"format 2, classic preset"`` (:attr:`Scene.version_label`); None without a scene."""
        return getattr(self.scene, "version_label", None)

    @property
    def renderer(self) -> str | None:
        """The renderer under test (``local_info.renderer``: ``"local"``, ``"glsl"``...;
        ``"given"`` for an image passed in), or None if unknown."""
        return self.local_info.renderer if self.local_info is not None else None

    def message(self) -> str:
        """The verdict, naming the renderer under test, then :meth:`lines` and the artefacts."""
        head = f"lightcheck {self.name}: {'passed' if self.passed else 'FAILED'}"
        if self.renderer not in (None, "given"):
            head += f" (renderer: {self.renderer})"
        if self.scene_version:
            head += f" ({self.scene_version})"
        body = [f"  {line}" for line in self.lines()]
        if self.artefacts:
            names = ", ".join(p.name for p in self.artefacts)
            body.append(f"  artefacts: {self.directory}/ ({names})")
        return "\n".join([head, *body])

    # -- notebooks and files

    def save(self, folder) -> list[Path]:
        """Write the images (``local.exr``, ``reference.exr``, linear; ``diff.png``,
        ``ssim.png``, ``flip.png``) and ``case.json`` (:meth:`as_dict`) into ``folder`` (made
        if missing), as ``compare --out`` does; returns the image paths."""
        from lightcheck.store import storage

        return storage.write_artefacts(Path(folder), self)

    def _repr_html_(self) -> str:
        """How Jupyter shows a comparison: the local and reference images (sRGB), the FLIP
        error map, the covered and full-frame figures, and each threshold with its verdict."""
        import html

        from lightcheck.figures import colormaps

        esc = html.escape
        images = []
        for label, image in (("local", self.local), ("reference", self.reference)):
            if image is not None:
                images.append((label, colormaps.png_data_url(colormaps.srgb8(image))))
        if self.metrics is not None and getattr(self.metrics, "flip_map", None) is not None:
            images.append(
                ("FLIP error", colormaps.png_data_url(colormaps.flip_map_image(self.metrics.flip_map).image))
            )
        figs = "".join(
            f'<figure style="display:inline-block;margin:0 8px 0 0"><img src="{src}" '
            f'alt="{esc(label)}" style="image-rendering:pixelated;min-width:128px">'
            f"<figcaption>{esc(label)}</figcaption></figure>"
            for label, src in images
        )
        rows = ""
        if self.metrics is not None:
            covered = self.metrics.covered
            full = self.metrics.full_frame
            for key in ("ssim", "flip", "hdr_flip", "psnr", "relmse", "energy_ratio"):

                def cell(f):
                    v = getattr(f, key, None) if f is not None else None
                    return "" if v is None or not math.isfinite(v) else f"{v:.4f}"

                rows += f"<tr><td>{key}</td><td>{cell(covered)}</td><td>{cell(full)}</td></tr>"
        table = (
            (
                "<table><thead><tr><th>figure</th><th>covered</th><th>full frame</th></tr>"
                f"</thead><tbody>{rows}</tbody></table>"
            )
            if rows
            else ""
        )
        checks = "".join(f"<li>{esc(line)}</li>" for line in self.lines())
        head = esc(f"{self.title or self.name}: {'passed' if self.passed else 'FAILED'}")
        return (
            f'<div class="lightcheck-comparison"><strong>{head}</strong>'
            f"<div>{figs}</div>{table}<ul>{checks}</ul></div>"
        )

    # -- serialization

    @property
    def resolution(self) -> list[int] | None:
        camera = getattr(self.scene, "camera", None)
        if camera is not None:
            return list(camera.resolution)
        if self.local is not None:
            return [int(self.local.shape[1]), int(self.local.shape[0])]
        return None

    def as_dict(self) -> dict:
        """The JSON form (``compare --json``, ``case.json``, ``report.json``'s ``comparison``):
        ``format`` (:data:`COMPARISON_FORMAT`), ``metrics`` headline first (the covered figures,
        ``metrics.over`` says so; the whole frame's under ``metrics.full_frame``)."""
        return {
            "format": COMPARISON_FORMAT,
            "scene": self.title,
            "name": self.name,
            "renderer": self.renderer,
            "scene_file": str(self.scene_path) if self.scene_path else None,
            "scene_format": getattr(self.scene, "written_format", None),
            "preset": getattr(getattr(self.scene, "local", None), "preset", None),
            "resolution": self.resolution,
            "metrics": self.metrics.as_dict() if self.metrics is not None else None,
            "local": self.local_info.as_dict() if self.local_info is not None else None,
            "reference": self.reference_info.as_dict() if self.reference_info is not None else None,
            "checks": [c.as_dict() for c in self.thresholds],
            "golden": self.golden.as_dict() if self.golden is not None else None,
            "ztest": self.ztest.as_dict() if self.ztest is not None else None,
            "problems": [p.as_dict() for p in self.problems],
            "notes": list(self.notes),
            "lines": self.lines(),
            "passed": self.passed,
        }


#: The version of :meth:`Comparison.as_dict`'s shape. 2: ``metrics``' top-level figures are the
#: headline (covered pixels; ``over`` says which), the full-frame ones under ``full_frame``
#: (1 had the full-frame figures at the top and a ``covered`` block).
COMPARISON_FORMAT = "lightcheck-comparison/2"


def json_safe(value):
    """NaN and infinities become None (JSON has neither); numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
