"""Regression checks of the local model: thresholds against the reference, goldens, z-tests.

The machinery behind the pytest plugin (:mod:`lightcheck.pytest_plugin`), with
no pytest in it. Every check returns a :class:`lightcheck.result.Comparison`:
the two images, the figures, the typed checks (thresholds, golden, z-test,
problems) and notes, in lines that put each measured value next to its limit.

Thresholds: ``ssim`` is a lower bound, ``flip`` (mean LDR-FLIP) an upper
bound, both as :func:`lightcheck.metrics.compare` computes them (sRGB-encoded,
clipped images; HDR-FLIP is left out here, no threshold reads it), over the
scene's covered pixels (:func:`lightcheck.scenes.stage.covered_mask`); two
images given without a scene are checked full-frame. Unset
thresholds take :data:`lightcheck.result.DEFAULT_SSIM` and ``DEFAULT_FLIP``.

Goldens of a scene file ``x.toml`` live next to it or in a goldens folder
(:class:`lightcheck.storage.SceneGoldens`): ``x.golden.exr`` (the local
model's output, checked to a tight tolerance), ``x.reference.exr`` with
``x.reference.json`` (the reference the thresholds are measured against, and
how it was rendered: the stale check), and ``x.variance.exr`` (per-sample
variance, for the z-test); a case other than the folder mode's (a name, a
config, the user's own renderer) and another resolution add to the names
(:func:`lightcheck.goldens.case_goldens`). A scene without a reference golden renders its
reference (through the on-disk cache); without a local golden the golden
check is skipped, and said so.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lightcheck import reference, scenes
from lightcheck.scenes.stage import covered_mask

from ..figures import metrics
from ..figures import ztest as zt
from ..store import goldens as goldens_module
from ..store import storage
from ..store.result import DEFAULT_FLIP, DEFAULT_SSIM, Comparison, Problem, RenderInfo, thresholds
from . import renderers, session
from .compare import scene_reference


def measure(local: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None) -> metrics.Metrics:
    """The figures a regression check needs: :func:`metrics.compare` without HDR-FLIP
    (``mask``: the covered pixels, whose figures the thresholds then read)."""
    return metrics.compare(local, ref, hdr_flip=False, mask=mask)


def compare_images(
    local,
    reference,
    ssim: float | None = None,
    flip: float | None = None,
    name: str = "images",
    defaults: tuple = (DEFAULT_SSIM, DEFAULT_FLIP),
) -> Comparison:
    """``local`` against ``reference`` (arrays or EXR paths); unset thresholds take ``defaults``."""
    loc = storage.read_image(local, "local")
    ref = storage.read_image(reference, "reference")
    m = measure(loc, ref)
    return Comparison(
        name,
        local=loc,
        reference=ref,
        metrics=m,
        thresholds=thresholds(m, ssim=ssim, flip=flip, defaults=defaults),
        local_info=RenderInfo("given"),
        reference_info=RenderInfo("given"),
    )


def with_ztest(
    c: Comparison,
    image,
    reference,
    variance,
    spp: int,
    reference_spp: int | None = None,
    alpha: float | None = None,
) -> Comparison:
    """``c`` with the z-test of ``image`` against ``reference`` + ``variance`` (and its failure map)."""
    result = zt.z_test(
        storage.read_image(image, "image"),
        storage.read_image(reference, "reference"),
        storage.read_image(variance, "variance"),
        spp,
        reference_spp,
        alpha=zt.SIGNIFICANCE if alpha is None else alpha,
    )
    extra = dict(c.extra_images)
    if not result.passed:
        mask = np.zeros(result.failed.shape + (3,), np.uint8)
        mask[result.failed] = (255, 40, 40)
        extra["ztest.png"] = mask
    return c.but(ztest=result, extra_images=extra)


def with_golden(c: Comparison, golden: Path, update: bool) -> tuple[Comparison, list[str]]:
    """``c`` with its local image checked against the golden EXR ``golden``.

    With ``update``, a missing or failing golden is rewritten (and then
    passes); without it, a missing golden is a problem. Returns the comparison
    and the lines saying what was written.
    """
    golden = Path(golden)
    check = goldens_module.check(c.local, golden) if golden.is_file() else None
    if update and (check is None or not check.passed):
        line = goldens_module.write_local(golden, c.local)
        return c.but(golden=goldens_module.check(c.local, golden)), [line]
    if check is None:
        return c.but(
            problems=c.problems
            + (
                Problem(
                    Problem.MISSING_GOLDEN, f"no golden {golden} (run with --lightcheck-update to create it)"
                ),
            )
        ), []
    return c.but(golden=check), []


# -- scene files -------------------------------------------------------------------


def render_reference(scene, with_variance: bool, use_cache: bool = True):
    """(image, variance or None, seconds, metadata): the converged planned reference.

    ``metadata``: the reference cache's (``cached``: taken from the reference cache,
    not rendered; ``spp``: what it holds), or the moment render's spp.
    """
    start = time.perf_counter()
    if with_variance:
        image, variance, spp = zt.moment_render(scene, seed=0)
        meta = {"cached": False, "spp": spp}
    else:
        image, meta = scene_reference(scene, use_cache=use_cache)  # compare's, whoever asks first
        variance = None
    return image, variance, time.perf_counter() - start, meta


@dataclass(frozen=True)
class SceneOptions:
    """How :func:`scene_case` checks a scene file."""

    goldens_dir: Path | None = None
    max_width: int | None = None
    ztest: bool = False
    ztest_spp: int | None = None
    use_cache: bool = True
    defaults: tuple = (DEFAULT_SSIM, DEFAULT_FLIP)


def _stored_reference(g: "storage.SceneGoldens", fingerprint: dict):
    """(image, problem): the stored reference golden if it is current, else why not."""
    if not g.reference.is_file():
        return None, None
    reason = goldens_module.stale_reason(goldens_module.read_reference_meta(g.reference_meta), fingerprint)
    if reason is not None:
        return None, Problem(
            Problem.STALE_REFERENCE, f"reference golden {g.reference.name} is stale: {reason}"
        )
    return storage.read_image(g.reference, "reference golden"), None


def _local_image(scene, local, config, renderer: str = "local") -> tuple[np.ndarray, RenderInfo]:
    if local is None:
        r = renderers.make(renderer, scene, config=config)
        return r.render(), RenderInfo(renderer, r.spp)
    image = local(scene) if callable(local) else local
    return storage.read_image(image, "local"), RenderInfo("given")


def scene_case(
    path,
    options: SceneOptions = SceneOptions(),
    name: str | None = None,
    ssim: float | None = None,
    flip: float | None = None,
    local=None,
    config=None,
    key: str = "",
) -> Comparison:
    """Check one scene file: its local render against its reference, its golden, its z-test.

    ``local`` replaces the local model's render: an image, an EXR path, or a
    callable ``local(scene) -> image``. ``key`` names the case among the cases
    of this scene file (:func:`lightcheck.goldens.case_key`: its local golden is
    its own). Sets the Mitsuba variant if none is set. The local model only;
    :func:`scene_cases` checks every renderer the scene puts under test.
    """
    return scene_cases(path, options, name, ssim, flip, local, config, key, only="local")[0]


def scene_cases(
    path,
    options: SceneOptions = SceneOptions(),
    name: str | None = None,
    ssim: float | None = None,
    flip: float | None = None,
    local=None,
    config=None,
    key: str = "",
    only: str | None = None,
) -> tuple[Comparison, ...]:
    """One scene file checked with every renderer it puts under test, one comparison each.

    The renderers are :func:`lightcheck.renderers.gated`'s (``only``: that one): the local
    model, and GLSL (its ``[glsl]`` shaders) where the scene has a ``[glsl]`` table; with
    ``local`` given (the caller's own renderer), that one only. All of them are measured
    against one reference, with the same thresholds. The local model's comparison is
    :func:`scene_case`'s (the local golden, the z-test); the first carries the reference
    golden's problems and notes; another renderer's is named ``"name [renderer]"`` and has
    no golden of its own (a rasterizer's pixels depend on the GL driver: it is held to the
    thresholds).
    """
    path = Path(path)
    name = name or path.name
    try:
        as_written = scenes.load(path)
        scene = goldens_module.at_width(as_written, options.max_width)
    except scenes.SceneError as exc:
        return (
            Comparison(
                name,
                scene_path=path,
                problems=(Problem(Problem.SCENE_REFUSED, f"scene file refused: {exc}"),),
            ),
        )
    session.ensure()
    resized = tuple(scene.camera.resolution) != tuple(as_written.camera.resolution)
    g = goldens_module.case_goldens(
        path, options.goldens_dir, key=key, resolution=tuple(scene.camera.resolution) if resized else None
    )
    fingerprint = goldens_module.reference_fingerprint(scene)

    # the reference: the stored golden (checked for staleness) or a render
    meta = reference.plan(scene).as_dict()
    ref, stale = _stored_reference(g, fingerprint)
    problems, notes = ([stale] if stale else []), []
    if ref is not None:
        meta["reason"] += f" (stored: {g.reference.name})"
        meta["cached"] = True  # not rendered in this run
        fresh_variance = None
    else:
        ref, fresh_variance, seconds, got = render_reference(scene, options.ztest, options.use_cache)
        meta["render_ms"] = seconds * 1e3
        where = "stale" if g.reference.is_file() else "no"
        how = (
            f"took the reference from the reference cache ({fingerprint['integrator']}, {got.get('spp')} spp)"
            if got.get("cached")
            else f"rendered the reference ({fingerprint['integrator']}, {got.get('spp')} spp, "
            f"{seconds:.1f} s)"
        )
        notes.append(f"{where} reference golden: {how}")
    mask = covered_mask(scene)
    names = ("local",) if local is not None else renderers.gated(scene, only)
    cases = []
    for renderer in names:
        first = not cases  # carries the reference's problems and notes
        own = local is not None or renderer == "local"  # the case's golden is the local model's
        case = name if own else renderers.case_name(name, renderer)
        try:  # the local model takes ``config``; another renderer configures itself
            image, local_info = _local_image(scene, local, config if own else None, renderer)
        except scenes.SceneError as exc:  # e.g. the scene's [glsl] shaders do not compile
            cases.append(
                Comparison(
                    case,
                    scene=scene,
                    scene_path=path,
                    problems=(Problem(Problem.SCENE_REFUSED, f"scene file refused: {exc}"),),
                )
            )
            continue
        m = measure(image, ref, mask)
        golden = None
        if own and g.local.is_file():
            golden = goldens_module.check(image, g.local)
        elif own:
            notes.append(f"no golden {g.local.name}: golden check skipped (--lightcheck-update writes it)")
        c = Comparison(
            case,
            scene=scene,
            scene_path=path,
            title="" if own else renderers.case_name(scene.title, renderer),
            local=image,
            reference=ref,
            variance=fresh_variance if first else None,
            metrics=m,
            thresholds=thresholds(m, scene.expected, ssim=ssim, flip=flip, defaults=options.defaults),
            golden=golden,
            problems=problems if first else (),
            notes=notes if first else (),
            local_info=local_info,
            reference_info=RenderInfo("reference", meta.get("spp"), details=meta),
            goldens=g if own else None,
        )
        if own and options.ztest:
            c = _scene_ztest(c, options, fingerprint)
        if resized and not c.thresholds_passed:
            c = c.but(notes=c.notes + (size_hint(scene, as_written),))
        cases.append(c)
    return tuple(cases)


def size_hint(scene, as_written) -> str:
    """What a failure at another size than the file's says about its thresholds."""
    w, h = scene.camera.resolution
    fw, fh = as_written.camera.resolution
    key = f"{w}x{h}"
    if key in scene.expect.sizes:
        return f"rendered at {key} (the file: {fw}x{fh}): thresholds from its [expect.{key}]"
    return (
        f"rendered at {key} (the file: {fw}x{fh}); [expect] holds at the file's size: "
        f"state this size's thresholds in [expect.{key}] (docs/pytest-plugin.md)"
    )


def _scene_ztest(c: Comparison, options: SceneOptions, fingerprint) -> Comparison:
    """A fresh low-spp reference against the stored reference golden and its variance."""
    g = c.goldens
    if not (g.reference.is_file() and g.variance.is_file()) or c.has_problem(Problem.STALE_REFERENCE):
        return c.but(
            notes=c.notes
            + (
                "z-test skipped: no current reference golden with a variance image "
                "(--lightcheck-update --lightcheck-ztest writes them)",
            )
        )
    w, h = c.scene.camera.resolution
    spp = options.ztest_spp or zt.budget_spp(w, h)
    fresh, spp = zt.fresh_render(c.scene, spp, seed=1)
    c = with_ztest(
        c,
        fresh,
        c.reference,
        storage.read_image(g.variance, "variance"),
        spp,
        reference_spp=fingerprint["spp"],
    )
    return c.but(
        notes=c.notes
        + (
            f"z-test: a fresh reference at {spp} spp (seed 1) against the "
            f"stored one ({fingerprint['spp']} spp)",
        )
    )


def update_goldens(
    c: Comparison, ztest: bool = False, store_failing: bool = True
) -> tuple[Comparison, list[str]]:
    """Rewrite the goldens ``c`` found failing (or missing); the new comparison and one line per file.

    The local golden when it failed or is missing; the reference golden (and
    variance, with ``ztest``) when it is stale, failed its z-test, or is
    missing. Threshold failures are not a golden's fault: nothing is written
    for them, and without ``store_failing`` a local render that fails its
    thresholds (against the new reference) is not stored as the golden.
    """
    g, scene = c.goldens, c.scene
    if g is None or scene is None:
        return c, []
    changed = []
    stale = c.has_problem(Problem.STALE_REFERENCE)
    ref_missing = not g.reference.is_file() or (ztest and not g.variance.is_file())
    ref_failed = c.ztest is not None and not c.ztest.passed
    if stale or ref_missing or ref_failed:
        old = storage.read_image(g.reference) if g.reference.is_file() else None
        image, variance = c.reference, c.variance
        if ref_failed or (ztest and variance is None) or (stale and image is None):
            image, variance, _, _ = render_reference(scene, ztest, use_cache=False)
        goldens_module.write_reference(g, scene, image, variance if ztest else None)
        why = "stale" if stale else "z-test failed" if ref_failed else "missing"
        changed.append(f"{g.reference} ({why}): {goldens_module.describe_change(old, image)}")
        if variance is not None and ztest:
            changed.append(f"{g.variance}: written with the reference")
        # the thresholds are measured against the new reference
        m = measure(c.local, image, covered_mask(scene))
        limits = {t.metric: t.threshold for t in c.thresholds}
        c = c.but(
            reference=image,
            metrics=m,
            thresholds=thresholds(m, ssim=limits.get("ssim"), flip=limits.get("flip")),
            problems=tuple(p for p in c.problems if p.kind != Problem.STALE_REFERENCE),
            ztest=None if ref_failed else c.ztest,
            notes=c.notes + (("z-test: reference golden re-rendered",) if ref_failed else ()),
        )
    if (c.golden is None or not c.golden.passed) and (store_failing or c.thresholds_passed):
        changed.append(goldens_module.write_local(g.local, c.local))
        c = c.but(golden=goldens_module.check(c.local, g.local))
    return c, changed
