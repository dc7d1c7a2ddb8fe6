"""Regression checks of the local model: thresholds against the reference, goldens, z-tests.

The machinery behind the pytest plugin (:mod:`lightcheck.pytest_plugin`) and
the project's own scene suite, with no pytest in it. One check is a
:class:`Case`: a name, the two images, the measured metrics, the threshold
:class:`~lightcheck.compare.Check` results, optionally a golden check and a
z-test, and whatever went wrong, in lines that put the measured value next
to the threshold.

Thresholds: ``ssim`` is a lower bound, ``flip`` (mean LDR-FLIP) an upper
bound, both as :func:`lightcheck.metrics.compare` computes them (sRGB-encoded,
clipped images). Unset thresholds take :data:`DEFAULT_SSIM` and
:data:`DEFAULT_FLIP`.

Goldens of a scene file ``x.toml`` (next to it, or in a goldens folder):

| file | what | written by |
| --- | --- | --- |
| ``x.golden.exr`` | the local model's output (deterministic: a tight tolerance) | ``--lightcheck-update`` |
| ``x.reference.exr`` | the reference the thresholds are measured against | ``--lightcheck-update`` |
| ``x.reference.json`` | how it was rendered: integrator, spp, scene hash (stale check) | with it |
| ``x.variance.exr`` | per-sample variance (XYZ) of the reference, for the z-test | with ``--lightcheck-ztest`` |

A scene without a reference golden renders its reference (through the
on-disk cache, :func:`reference.render`); without a local golden the golden
check is skipped (and said so).
"""

from __future__ import annotations

import hashlib
import json
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Thresholds for a check that sets none (a scene file without them in ``[expect]``).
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

ARTEFACTS = ("local.exr", "reference.exr", "diff.png", "ssim.png", "flip.png")


def safe_name(name: str) -> str:
    """A file-system-safe folder name for a case (``tests/a.py::test[x]`` -> ``tests_a.py_test_x``)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "case"


def as_image(value, what: str = "image") -> np.ndarray:
    """An (H, W, 3) float32 linear image from an array or an ``.exr`` / ``.npy`` path."""
    if isinstance(value, (str, Path)):
        path = Path(value)
        if not path.is_file():
            raise FileNotFoundError(f"{what}: no such file: {path}")
        if path.suffix.lower() == ".npy":
            arr = np.load(path)
        elif path.suffix.lower() == ".exr":
            from .images import read_exr

            arr = read_exr(path)
        else:
            raise ValueError(f"{what}: {path}: use a linear .exr (or .npy) image")
    else:
        arr = np.asarray(value)
    arr = np.asarray(arr, dtype=np.float32)
    if arr.ndim == 3 and arr.shape[-1] == 4:
        arr = arr[..., :3]
    if arr.ndim != 3 or arr.shape[-1] != 3:
        raise ValueError(f"{what} must be a linear RGB image (H, W, 3); got shape {arr.shape}")
    return np.ascontiguousarray(arr)


def at_width(scene, width: int | None):
    """``scene`` rendered at most ``width`` pixels wide, keeping its aspect ratio (height rounded)."""
    if not width:
        return scene
    from lightcheck import scenes

    w, h = scene.camera.resolution
    if w <= width:
        return scene
    return scenes.with_overrides(scene, {"camera.resolution": [int(width), max(1, round(h * width / w))]},
                                 name=f"{scene.title} (at {width} px)")


# -- golden of the local model -------------------------------------------------------


@dataclass(frozen=True)
class GoldenCheck:
    """The local render against its stored golden."""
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
        return (f"golden {self.path.name}: {self.pixels_outside} pixels "
                f"({100 * self.share_outside:.2f}%) outside |diff| <= {self.rtol:g}*|golden| + "
                f"{self.atol:g} (expect <= {100 * self.allowed_share:g}%), max |diff| "
                f"{self.max_abs:.3g}: {verdict}")

    def as_dict(self) -> dict:
        return {"path": str(self.path), "max_abs": self.max_abs,
                "share_outside": self.share_outside, "pixels_outside": self.pixels_outside,
                "rtol": self.rtol, "atol": self.atol, "allowed_share": self.allowed_share,
                "shape_mismatch": self.shape_mismatch, "passed": self.passed}


def golden_check(image: np.ndarray, golden_path, rtol: float = GOLDEN_RTOL,
                 atol: float = GOLDEN_ATOL, allowed_share: float = GOLDEN_OUTLIER_SHARE) -> GoldenCheck:
    """Compare ``image`` with the golden EXR at ``golden_path`` (which must exist)."""
    path = Path(golden_path)
    golden = as_image(path, "golden")
    if golden.shape != image.shape:
        return GoldenCheck(path, float("inf"), 1.0, image.shape[0] * image.shape[1], rtol, atol,
                           allowed_share, f"shape {image.shape[:2]} != golden's {golden.shape[:2]}")
    diff = np.abs(image.astype(np.float64) - golden.astype(np.float64))
    outside = (diff > rtol * np.abs(golden.astype(np.float64)) + atol).any(axis=-1)
    n = int(np.count_nonzero(outside))
    return GoldenCheck(path, float(diff.max()), n / outside.size, n, rtol, atol, allowed_share)


def describe_change(old: np.ndarray | None, new: np.ndarray) -> str:
    """One line on how ``new`` differs from ``old`` (for ``--lightcheck-update``)."""
    if old is None:
        return "created"
    if old.shape != new.shape:
        return f"resized {old.shape[1]}x{old.shape[0]} -> {new.shape[1]}x{new.shape[0]}"
    diff = np.abs(new.astype(np.float64) - old.astype(np.float64))
    changed = (diff > GOLDEN_RTOL * np.abs(old.astype(np.float64)) + GOLDEN_ATOL).any(axis=-1)
    mean_old = float(old.mean()) or 1.0
    return (f"{100 * changed.mean():.1f}% of pixels changed, max |diff| {diff.max():.3g}, "
            f"mean {float(new.mean()) / mean_old:.3f}x the old")


# -- a case ---------------------------------------------------------------------------


@dataclass
class Case:
    """One regression check: what was compared, what was measured, what failed."""
    name: str
    local: np.ndarray | None = None
    reference: np.ndarray | None = None
    metrics: object = None                      # lightcheck.metrics.Metrics
    checks: list = field(default_factory=list)  # lightcheck.compare.Check
    golden: GoldenCheck | None = None
    ztest: object = None                        # lightcheck.ztest.ZTest
    problems: list[str] = field(default_factory=list)  # failures that are not a metric
    notes: list[str] = field(default_factory=list)     # said, not failed
    scene: object = None
    scene_path: Path | None = None
    goldens: "SceneGoldens | None" = None
    directory: Path | None = None               # where the artefacts were written
    artefacts: list[Path] = field(default_factory=list)
    extra_images: dict = field(default_factory=dict)  # name -> uint8 RGB image, written too
    fresh_variance: np.ndarray | None = field(default=None, repr=False)  # rendered, not stored
    reference_meta: dict = field(default_factory=dict)  # how the reference was made
    nodeid: str | None = None                   # the pytest test id, when run by the plugin

    @property
    def passed(self) -> bool:
        return (not self.problems and all(c.passed for c in self.checks)
                and (self.golden is None or self.golden.passed)
                and (self.ztest is None or self.ztest.passed))

    @property
    def title(self) -> str:
        return getattr(self.scene, "title", None) or self.name

    @property
    def thresholds_passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def description(self) -> str:
        return getattr(self.scene, "description", None) or ""

    @property
    def note(self) -> str:
        """The failures in one line (the HTML summary shows it)."""
        return "; ".join(self.failure_lines())

    def lines(self) -> list[str]:
        """Every measured value next to its threshold, then problems and notes."""
        out = [c.describe() for c in self.checks]
        if self.golden is not None:
            out.append(self.golden.describe())
        if self.ztest is not None:
            out.append(self.ztest.describe())
        out += [f"{p}: FAIL" for p in self.problems]
        out += [f"note: {n}" for n in self.notes]
        return out

    def failure_lines(self) -> list[str]:
        out = [c.describe() for c in self.checks if not c.passed]
        if self.golden is not None and not self.golden.passed:
            out.append(self.golden.describe())
        if self.ztest is not None and not self.ztest.passed:
            out.append(self.ztest.describe())
        return out + list(self.problems)

    def message(self) -> str:
        head = f"lightcheck {self.name}: {'passed' if self.passed else 'FAILED'}"
        body = [f"  {line}" for line in self.lines()]
        if self.directory is not None:
            names = ", ".join(p.name for p in self.artefacts)
            body.append(f"  artefacts: {self.directory}/ ({names})")
        return "\n".join([head, *body])

    def write(self, out: Path) -> list[Path]:
        """local.exr, reference.exr, diff.png, ssim.png, flip.png (and any extra maps), case.json."""
        from . import colormaps
        from .images import write_exr, write_png

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        if self.local is not None:
            write_exr(out / "local.exr", self.local)
            written.append(out / "local.exr")
        if self.reference is not None:
            write_exr(out / "reference.exr", self.reference)
            written.append(out / "reference.exr")
        m = self.metrics
        if m is not None:
            for name, image in (("diff.png", colormaps.error_map(m.abs_diff).image),
                                ("ssim.png", colormaps.ssim_map_image(m.ssim_map).image),
                                ("flip.png", colormaps.flip_map_image(m.flip_map).image)):
                write_png(out / name, image)
                written.append(out / name)
        for name, image in self.extra_images.items():
            write_png(out / name, image)
            written.append(out / name)
        (out / "case.json").write_text(json.dumps(self.as_dict(), indent=1))
        self.directory, self.artefacts = out, written
        return written

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "title": self.title,
            "scene": str(self.scene_path) if self.scene_path else None,
            "passed": self.passed,
            "metrics": self.metrics.as_dict() if self.metrics is not None else None,
            "checks": [c.as_dict() for c in self.checks],
            "golden": self.golden.as_dict() if self.golden is not None else None,
            "ztest": self.ztest.as_dict() if self.ztest is not None else None,
            "problems": list(self.problems),
            "notes": list(self.notes),
            "lines": self.lines(),
        }


def measure(local: np.ndarray, reference: np.ndarray):
    """The figures a regression check needs, as a :class:`lightcheck.metrics.Metrics`.

    SSIM and mean LDR-FLIP (the thresholds), PSNR, relMSE, the energy ratio,
    and the maps the artefacts show. HDR-FLIP is left out (``nan``, and a zero
    map): it costs ten times the rest together and no threshold reads it.
    """
    from . import metrics

    ssim, ssim_map = metrics.ssim(local, reference)
    flip, flip_map = metrics.flip(local, reference)
    diff = np.abs(local.astype(np.float32) - reference.astype(np.float32)).mean(axis=-1)
    return metrics.Metrics(ssim=ssim, flip=flip, hdr_flip=float("nan"),
                           psnr=metrics.psnr(local, reference),
                           relmse=metrics.relmse(local, reference),
                           energy_ratio=metrics.energy_ratio(local, reference),
                           ssim_map=ssim_map, flip_map=flip_map,
                           hdr_flip_map=np.zeros(local.shape[:2], np.float32),
                           abs_diff=diff.astype(np.float32))


def threshold_checks(metrics, ssim: float | None, flip: float | None) -> list:
    from .compare import Check

    out = []
    if ssim is not None:
        out.append(Check("ssim", metrics.ssim, float(ssim), True))
    if flip is not None:
        out.append(Check("flip", metrics.flip, float(flip), False))
    return out


def compare_images(local, reference, ssim: float | None = None, flip: float | None = None,
                   name: str = "images", defaults: tuple = (DEFAULT_SSIM, DEFAULT_FLIP)) -> Case:
    """``local`` against ``reference`` (arrays or EXR paths); unset thresholds take ``defaults``."""
    loc = as_image(local, "local")
    ref = as_image(reference, "reference")
    m = measure(loc, ref)
    ssim = defaults[0] if ssim is None else ssim
    flip = defaults[1] if flip is None else flip
    return Case(name, loc, ref, m, threshold_checks(m, ssim, flip))


def add_ztest(case: Case, image, reference, variance, spp: int, reference_spp: int | None = None,
              alpha: float | None = None) -> Case:
    """Run the z-test of ``image`` against ``reference`` + ``variance`` and attach it to ``case``."""
    from . import ztest as zt

    img = as_image(image, "image")
    ref = as_image(reference, "reference")
    var = as_image(variance, "variance")
    result = zt.z_test(img, ref, var, spp, reference_spp,
                       alpha=zt.SIGNIFICANCE if alpha is None else alpha)
    case.ztest = result
    if not result.passed:
        mask = np.zeros(result.failed.shape + (3,), np.uint8)
        mask[result.failed] = (255, 40, 40)
        case.extra_images["ztest.png"] = mask
    return case


# -- scene files -------------------------------------------------------------------


@dataclass(frozen=True)
class SceneGoldens:
    """Where the goldens of one scene file live."""
    local: Path
    reference: Path
    reference_meta: Path
    variance: Path

    @classmethod
    def of(cls, scene_path, goldens_dir=None) -> "SceneGoldens":
        scene_path = Path(scene_path)
        base = Path(goldens_dir) if goldens_dir else scene_path.parent
        stem = scene_path.stem
        return cls(base / f"{stem}.golden.exr", base / f"{stem}.reference.exr",
                   base / f"{stem}.reference.json", base / f"{stem}.variance.exr")


def reference_fingerprint(scene, spp: int | None = None) -> dict:
    """What a stored reference must have been rendered from: the canonical scene's hash and the plan."""
    from lightcheck import reference
    from lightcheck.reference import cache

    plan = reference.plan(scene, spp)
    text = json.dumps(cache.canonical(scene), sort_keys=True, separators=(",", ":"))
    return {"scene_sha256": hashlib.sha256(text.encode()).hexdigest(),
            "integrator": plan.integrator, "spp": plan.spp,
            "resolution": list(scene.camera.resolution)}


def read_reference_meta(path: Path) -> dict | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def stale_reason(meta: dict | None, fingerprint: dict) -> str | None:
    """Why a stored reference does not belong to the scene as it is now (None: it does)."""
    if meta is None:
        return "its .json (how it was rendered) is missing or unreadable"
    for key, what in (("resolution", "resolution"), ("integrator", "integrator"),
                      ("spp", "spp"), ("scene_sha256", "scene (camera, lights, materials, "
                                                       "objects or effects)")):
        if meta.get(key) != fingerprint[key]:
            return f"the {what} changed since it was rendered"
    return None


def write_reference_golden(goldens: SceneGoldens, scene, image, variance=None, spp=None,
                           half: bool = False) -> None:
    """Store a reference golden (and its variance) with the fingerprint that makes it checkable."""
    import mitsuba as mi

    from .images import write_exr

    fingerprint = reference_fingerprint(scene, spp)
    goldens.reference.parent.mkdir(parents=True, exist_ok=True)
    if half:
        from .images import _atomic_bitmap_write

        bitmap = mi.Bitmap(np.ascontiguousarray(image, dtype=np.float32))
        _atomic_bitmap_write(bitmap.convert(component_format=mi.Struct.Type.Float16),
                             goldens.reference)
    else:
        write_exr(goldens.reference, image)
    meta = dict(fingerprint, variant=mi.variant(), mitsuba=mi.__version__,
                precision="float16" if half else "float32", variance=variance is not None)
    if variance is not None:
        from .images import _atomic_bitmap_write

        bitmap = mi.Bitmap(np.ascontiguousarray(variance, dtype=np.float32),
                           mi.Bitmap.PixelFormat.XYZ)
        _atomic_bitmap_write(bitmap, goldens.variance)
    goldens.reference_meta.write_text(json.dumps(meta, indent=1) + "\n")


def render_reference(scene, with_variance: bool, use_cache: bool = True):
    """(image, variance or None, seconds): the converged planned reference."""
    start = time.perf_counter()
    if with_variance:
        from . import ztest as zt

        image, variance, _ = zt.moment_render(scene, seed=0)
    else:
        from lightcheck import reference

        image, _ = reference.render_cached(scene, use_cache=use_cache)
        variance = None
    return image, variance, time.perf_counter() - start


@dataclass(frozen=True)
class SceneOptions:
    """How :func:`scene_case` checks a scene file."""
    goldens_dir: Path | None = None
    max_width: int | None = None
    ztest: bool = False
    ztest_spp: int | None = None
    use_cache: bool = True
    defaults: tuple = (DEFAULT_SSIM, DEFAULT_FLIP)


def thresholds_of(scene, ssim=None, flip=None, defaults=(DEFAULT_SSIM, DEFAULT_FLIP)):
    """Explicit values first, then the scene's ``[expect]``, then ``defaults`` (key by key)."""
    if ssim is None:
        ssim = scene.expect.ssim if scene.expect.ssim is not None else defaults[0]
    if flip is None:
        flip = scene.expect.flip if scene.expect.flip is not None else defaults[1]
    return ssim, flip


def scene_case(path, options: SceneOptions = SceneOptions(), name: str | None = None,
               ssim: float | None = None, flip: float | None = None, local=None,
               config=None) -> Case:
    """Check one scene file: its local render against its reference, its golden, its z-test.

    ``local`` replaces the local model's render: an image, an EXR path, or a
    callable ``local(scene) -> image``. The variant must be set.
    """
    from lightcheck import scenes

    from lightcheck import localmodel

    path = Path(path)
    case = Case(name or path.name, scene_path=path)
    try:
        scene = at_width(scenes.load(path), options.max_width)
    except scenes.SceneError as exc:
        case.problems.append(f"scene file refused: {exc}")
        return case
    case.scene = scene
    goldens = SceneGoldens.of(path, options.goldens_dir)
    case.goldens = goldens

    # the reference: the stored golden (checked for staleness) or a render
    fingerprint = reference_fingerprint(scene)
    from lightcheck import reference as reference_package

    case.reference_meta = reference_package.plan(scene).as_dict()
    ref = variance = None
    if goldens.reference.is_file():
        reason = stale_reason(read_reference_meta(goldens.reference_meta), fingerprint)
        if reason is None:
            ref = as_image(goldens.reference, "reference golden")
            case.reference_meta["reason"] += f" (stored: {goldens.reference.name})"
            case.reference_meta["cached"] = True  # not rendered in this run
            if goldens.variance.is_file():
                variance = as_image(goldens.variance, "variance golden")
        else:
            case.problems.append(f"reference golden {goldens.reference.name} is stale: {reason}")
    if ref is None:
        ref, variance, seconds = render_reference(scene, options.ztest, options.use_cache)
        case.reference_meta["render_ms"] = seconds * 1e3
        where = "stale" if goldens.reference.is_file() else "no"
        case.notes.append(f"{where} reference golden: rendered the reference "
                          f"({fingerprint['integrator']}, {fingerprint['spp']} spp, {seconds:.1f} s)")
    case.reference = ref
    case.fresh_variance = variance  # kept for --lightcheck-update

    # the local model
    if local is None:
        image = localmodel.Renderer(scene, config=config).render()
    elif callable(local):
        image = local(scene)
    else:
        image = local
    case.local = as_image(image, "local")

    case.metrics = measure(case.local, case.reference)
    s, f = thresholds_of(scene, ssim, flip, options.defaults)
    case.checks = threshold_checks(case.metrics, s, f)

    if goldens.local.is_file():
        case.golden = golden_check(case.local, goldens.local)
    else:
        case.notes.append(f"no golden {goldens.local.name}: golden check skipped "
                          "(--lightcheck-update writes it)")

    if options.ztest:
        _scene_ztest(case, scene, goldens, options, fingerprint)
    return case


def _scene_ztest(case: Case, scene, goldens: SceneGoldens, options: SceneOptions, fingerprint):
    """A fresh low-spp reference against the stored reference golden and its variance."""
    from . import ztest as zt

    if not (goldens.reference.is_file() and goldens.variance.is_file()) or any(
            p.startswith("reference golden") for p in case.problems):
        case.notes.append("z-test skipped: no current reference golden with a variance image "
                          "(--lightcheck-update --lightcheck-ztest writes them)")
        return
    w, h = scene.camera.resolution
    spp = options.ztest_spp or zt.budget_spp(w, h)
    fresh, spp = zt.fresh_render(scene, spp, seed=1)
    add_ztest(case, fresh, case.reference, as_image(goldens.variance, "variance"), spp,
              reference_spp=fingerprint["spp"])
    case.notes.append(f"z-test: a fresh reference at {spp} spp (seed 1) against the stored one "
                      f"({fingerprint['spp']} spp)")


def update_goldens(case: Case, ztest: bool = False) -> list[str]:
    """Rewrite the goldens ``case`` found failing (or missing); one line per file changed.

    The local golden when it failed or is missing; the reference golden (and
    variance, with ``ztest``) when it is stale, failed its z-test, or is
    missing. Threshold failures are not a golden's fault: nothing is written
    for them.
    """
    from .images import write_exr

    g, scene = case.goldens, case.scene
    if g is None or scene is None:
        return []
    changed = []
    stale = any(p.startswith("reference golden") for p in case.problems)
    ref_missing = not g.reference.is_file() or (ztest and not g.variance.is_file())
    ref_failed = case.ztest is not None and not case.ztest.passed
    if stale or ref_missing or ref_failed:
        old = as_image(g.reference) if g.reference.is_file() else None
        variance = case.fresh_variance
        image = case.reference
        if ref_failed or (ztest and variance is None) or (stale and image is None):
            image, variance, _ = render_reference(scene, ztest, use_cache=False)
        write_reference_golden(g, scene, image, variance if ztest else None)
        why = "stale" if stale else "z-test failed" if ref_failed else "missing"
        changed.append(f"{g.reference} ({why}): {describe_change(old, image)}")
        if variance is not None and ztest:
            changed.append(f"{g.variance}: written with the reference")
        case.reference = image
        case.problems = [p for p in case.problems if not p.startswith("reference golden")]
        if ref_failed:
            case.ztest = None
            case.notes.append("z-test: reference golden re-rendered")
        # the thresholds are measured against the new reference
        case.metrics = measure(case.local, case.reference)
        limits = {c.metric: c.threshold for c in case.checks}
        case.checks = threshold_checks(case.metrics, limits.get("ssim"), limits.get("flip"))
    if case.golden is None or not case.golden.passed:
        old = as_image(g.local) if g.local.is_file() else None
        write_exr(g.local, case.local)
        why = "missing" if old is None else "did not match"
        changed.append(f"{g.local} ({why}): {describe_change(old, case.local)}")
        case.golden = golden_check(case.local, g.local)
    return changed
