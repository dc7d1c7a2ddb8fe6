"""A renderer against the reference for one scene: metrics, times, thresholds (``lightcheck compare``).

The renderer under test is one of :func:`lightcheck.renderers.under_test_names`:
the local model (default) or the GLSL renderer (``renderer="glsl"``: the
scene's ``[glsl]`` shaders, else the built-in ones). :func:`compare_gated`
checks a scene with every renderer it puts under test
(:func:`lightcheck.renderers.gated`: a scene with a ``[glsl]`` table is checked
with GLSL as well as the local model).
"""

from __future__ import annotations

from lightcheck import localmodel, reference
from lightcheck.scenes import imaging
from lightcheck.scenes import stage as stage_module

from ..figures import metrics
from ..store.result import Comparison, RenderInfo, thresholds
from . import renderers, session
from .local_renders import LocalRenders
from .renderers import case_name


def render_timed(
    scene, renderer: str = "local", config=None, repeats: int = 3, renders: LocalRenders | None = None
) -> tuple[object, RenderInfo]:
    """Render ``scene`` with the renderer under test, timed cold and warm: (image, RenderInfo).

    Each renderer's own timing rule is its registry entry's
    (:func:`lightcheck.renderers.timed`): local, cold is the first ``render()`` (Dr.Jit's
    JIT compilation included), warm the median of ``repeats`` more; glsl, a frame is drawn
    and box-filtered up to ``ctx.finish()`` (no read-back), cold the first frame after
    set-up, and the set-up (shaders compiled and linked, meshes uploaded) is
    ``details["setup_ms"]``. ``renders``: a :class:`LocalRenders` shared with the rest of a
    scene's measurement (the local render is then made once for all of it).
    """
    return renderers.timed(renderer, scene, config, repeats, renders)


def against(
    scene,
    image,
    info: RenderInfo,
    ref,
    ref_meta: dict,
    *,
    name: str | None = None,
    scene_path=None,
    hdr_flip: bool = True,
    mask=None,
    renders: LocalRenders | None = None,
) -> Comparison:
    """``image`` (rendered as ``info`` says) measured against the reference ``ref``.

    Every figure is taken over the covered pixels (``mask``, default
    :func:`lightcheck.scenes.stage.covered_mask`) and over the full frame; the
    scene's ``[expect]`` thresholds read the covered figures. ``renders``: the scene's
    shared :class:`LocalRenders`, whose figures of an equal image are taken (computed once).
    """
    mask = stage_module.covered_mask(scene) if mask is None else mask
    m = (
        renders.figures(image, ref, mask, hdr_flip, lend=False)
        if renders is not None
        else metrics.compare(image, ref, hdr_flip=hdr_flip, mask=mask)
    )
    return Comparison(
        name=name or scene.title,
        scene=scene,
        scene_path=scene_path,
        local=image,
        reference=ref,
        metrics=m,
        thresholds=thresholds(m, scene.expected),
        local_info=info,
        reference_info=RenderInfo("reference", ref_meta.get("spp"), details=ref_meta),
    )


def compare(
    scene,
    config=None,
    reference_spp: int | None = None,
    use_cache: bool = True,
    repeats: int = 3,
    *,
    name: str | None = None,
    scene_path=None,
    hdr_flip: bool = True,
    renderer: str = "local",
    progress=None,
    renders: LocalRenders | None = None,
) -> Comparison:
    """Render both, measure everything; the reference comes from the cache when present.

    ``renderer``: the one under test, a name of :func:`lightcheck.renderers.under_test_names` (:func:`render_timed`,
    which times it); the checks are the scene's ``[expect]`` thresholds (none if it sets
    none), the same for either renderer. ``progress(stage)`` is called as each of the
    three stages starts (the renderer's label, ``"reference"``, ``"metrics"``).
    """
    step = progress or (lambda stage: None)
    session.ensure()
    step(renderers.entry(renderer, under_test=True).label)
    image, info = render_timed(scene, renderer, config, repeats, renders)
    step("reference")
    # the covered pixels once per scene: the shared LocalRenders' (its stage is the scene's)
    mask = renders.covered(scene) if renders is not None else stage_module.covered_mask(scene)
    own = renderer == "local" and (config is None or config == localmodel.resolve(scene.local))
    ref, meta = scene_reference(
        scene, reference_spp, use_cache=use_cache, mask=mask, renders=renders, image=image if own else None
    )
    step("metrics")
    return against(
        scene,
        image,
        info,
        ref,
        meta,
        name=name,
        scene_path=scene_path,
        hdr_flip=hdr_flip,
        mask=mask,
        renders=renders,
    )


def scene_reference(
    scene,
    reference_spp: int | None = None,
    *,
    use_cache: bool = True,
    mask=None,
    renders: LocalRenders | None = None,
    image=None,
):
    """The reference every figure of ``scene`` is measured against: (image, metadata).

    One request for every caller (``compare`` whatever the renderer under test or preset,
    ``ablate``, the report, the pytest plugin), so a figure depends only on the scene and
    the options, never on which command filled the cache first: a Monte Carlo reference
    converges to ``max(0.002, e / 10)``, ``e`` the error of the scene's *own* local model
    (its ``[local]`` config) against the estimate (:func:`local_error`), rendered only
    when the reference converges (``image``: that render where the caller has it;
    ``renders``: the scene's shared :class:`LocalRenders`).
    """
    mask = stage_module.covered_mask(scene) if mask is None else mask
    own = [image]

    def error(estimate) -> float:
        if own[0] is None:
            config = localmodel.resolve(scene.local)
            own[0] = (
                renders.render(scene, config)[0]
                if renders is not None
                else localmodel.Renderer(scene, config=config).render()
            )
        return local_error(own[0], mask)(estimate)

    return reference.render_cached(scene, reference_spp, use_cache=use_cache, local_error=error, mask=mask)


def compare_gated(
    scene, only: str | None = None, *, name: str | None = None, **kwargs
) -> tuple[Comparison, ...]:
    """``scene`` checked with every renderer it puts under test (``only``: with that one):
    one :func:`compare` each, in registry order (the local model first), against the same
    cached reference. A comparison other than the local model's is named
    ``"name [renderer]"`` (:func:`lightcheck.renderers.case_name`); ``kwargs`` go to :func:`compare`."""
    name = name or scene.title
    return tuple(
        compare(scene, name=case_name(name, r), renderer=r, **kwargs) for r in renderers.gated(scene, only)
    )


def local_error(image, mask):
    """The error of the image under test against a reference estimate, for the reference's
    convergence: ``estimate -> 1 - SSIM(image, estimate)`` over the covered pixels ``mask``
    (:func:`lightcheck.scenes.imaging.covered_ssim`, the figure the reference's
    noise is measured with).

    A Monte Carlo reference converges until its halves agree to a tenth of this (or
    0.002, whichever is larger), so its noise cannot change a conclusion about the
    renderer under test (the local model, or GLSL).
    """

    def error(estimate) -> float:
        return 1.0 - imaging.covered_ssim(image, estimate, mask)

    return error


def noise_line(details) -> str | None:
    """The reference's noise figure in one line (None for a delta-light reference: no noise).

    ``details``: the reference's metadata (``reference.ReferenceInfo.of`` reads it).
    ``reference noise: 1 - SSIM between halves X at N spp (target T)``, or
    ``capped at CAPS: ...`` (``Noise.caps``) where the loop stopped at its budget before the target.
    """
    info = reference.ReferenceInfo.of(details)
    noise = info.noise if info is not None else None
    if noise is None:
        return None
    figure = f"1 - SSIM between halves {noise.ssim_error:.4f} at {noise.spp} spp"
    if noise.target is None:
        return f"reference noise: {figure} (spp given, no target)"
    if noise.capped:
        return (
            f"reference noise: capped at {noise.caps_text() or 'budget'}: {figure} "
            f"(target {noise.target:.4g})"
        )
    return f"reference noise: {figure} (target {noise.target:.4g})"


def figure_line(f: metrics.Figures) -> str:
    """The six figures of ``f`` on one line."""
    return (
        f"SSIM {f.ssim:.4f}  FLIP {f.flip:.4f}  HDR-FLIP {f.hdr_flip:.4f}  "
        f"PSNR {f.psnr:.2f} dB  relMSE {f.relmse:.3g}  energy {f.energy_ratio:.3f}"
    )


def summary_lines(c: Comparison) -> list[str]:
    """What ``lightcheck compare`` prints: figures, times, the reference's plan, the checks."""
    m = c.metrics
    ref = c.reference_info.details
    under = c.local_info
    timing = under.timing
    label = f"{under.renderer:<10}"
    lines = [f"scene      {c.title}" + (f" ({c.scene_version})" if c.scene_version else "")]
    if m.covered is not None:
        lines.append(
            f"covered    {figure_line(m.covered)}  "
            f"({100 * m.covered.coverage:.1f}% of the frame; the thresholds read these)"
        )
    lines.append(f"full frame {figure_line(m.full)}")
    if m.exposures is not None:
        e = m.exposures
        lines.append(
            f"HDR-FLIP   {e.count} exposures, {e.start:+.2f} to {e.stop:+.2f} stops "
            f"(range from the {e.source})"
        )
    lines.append(
        f"{label} cold {timing.cold_ms:.1f} ms  warm {timing.warm_ms:.2f} ms "
        f"(median of {len(timing.warm_runs)})"
    )
    if under.renderer in renderers.RENDERERS:
        lines += renderers.RENDERERS[under.renderer].lines(under.details)
    info = reference.ReferenceInfo.of(ref)
    if info is not None:
        lines += [
            f"reference  {info.integrator} at {info.spp} spp: {info.render_ms or 0:.0f} ms"
            f"{' (cached)' if info.cached else ''}",
            f"           why: {info.reason}",
        ]
    noise = noise_line(ref)
    if noise:
        lines.append(f"           {noise}")
    lines += [f"expect     {chk.describe()}" for chk in c.thresholds] or ["expect     (no thresholds)"]
    lines.append(f"verdict    {under.renderer}: {verdict(c)}")
    return lines


def verdict(c: Comparison) -> str:
    """``pass``, ``FAIL`` or ``no thresholds``: the word a result line gives ``c``."""
    return {"pass": "pass", "fail": "FAIL", "none": "no thresholds"}[c.status]
