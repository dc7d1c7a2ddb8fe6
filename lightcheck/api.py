"""The public Python API: ``lightcheck.load``, ``render``, ``compare``, ``ablate``, ``report``.

Each function takes a scene (a loaded :class:`lightcheck.scenes.Scene` or the
path of a scene file) and sets up the renderers itself on first use: the
Mitsuba variant is ``llvm_ad_rgb`` (or ``variant=``) unless the program has
already chosen one, which is kept (:func:`lightcheck.session.ensure`). The
CLI subcommands are these functions with a command line around them.

``lightcheck.compare``, ``lightcheck.ablate`` and ``lightcheck.report`` are
also the modules of those names; calling one of them calls the function here
(see ``lightcheck/__init__.py``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def load(path):
    """The validated scene file at ``path`` (:func:`lightcheck.scenes.load`; raises ``SceneError``)."""
    from lightcheck import scenes

    return scenes.load(path)


def _scene(scene):
    return load(scene) if isinstance(scene, (str, Path)) else scene


def _prepared(scene, *, preset=None, overrides=None, resolution=None, spp=None, renderer: str = "local"):
    """The scene (a path is loaded) with the options applied as the CLI applies them
    (:func:`lightcheck.scene_options.apply`): the same checks, the same one-line errors."""
    from lightcheck.runs import scene_options

    path = Path(scene) if isinstance(scene, (str, Path)) else None
    loaded = _scene(scene)
    return path, scene_options.apply(
        loaded,
        name=str(path) if path else loaded.title,
        preset=preset,
        overrides=overrides,
        resolution=resolution,
        spp=spp,
        renderer=renderer,
        base_dir=path.parent if path else None,
        cli=False,
    )


def _config(config):
    if isinstance(config, str):
        from lightcheck.localmodel import PRESETS
        from lightcheck.runs.scene_options import InputError

        try:
            return PRESETS[config]
        except KeyError:
            raise InputError(f"config={config!r}: unknown preset; known: {', '.join(PRESETS)}") from None
    return config


def _renderer(name: str, under_test: bool) -> str:
    from lightcheck.runs import renderers
    from lightcheck.runs.scene_options import InputError

    known = renderers.under_test_names() if under_test else list(renderers.RENDERERS)
    if name not in known:
        raise InputError(f"renderer={name!r}: unknown renderer; known: {', '.join(known)}")
    return name


def _ensure(variant: str | None) -> str:
    from lightcheck.runs import session

    return session.ensure(variant)


def render(
    scene,
    renderer: str = "local",
    *,
    preset: str | None = None,
    overrides=None,
    resolution=None,
    spp: int | None = None,
    config=None,
    variant: str | None = None,
) -> np.ndarray:
    """Render one frame of a scene, as ``lightcheck render`` does.

    Parameters
    ----------
    scene : Scene or str or Path
        A loaded scene (:func:`load`) or the path of a scene file.
    renderer : str, default ``"local"``
        ``"local"`` (the local model), ``"reference"`` (Mitsuba) or ``"glsl"``
        (:data:`lightcheck.renderers.RENDERERS`).
    preset : str, optional
        Replace the scene's ``[local]`` table by this preset (``--preset``).
    overrides : dict or list of str, optional
        Scene keys to change (``--set``): ``{"local.shading": "gouraud"}`` or
        ``["local.shading=gouraud"]``; a relative path is relative to the scene file.
    resolution : str or (int, int), optional
        ``"256x144"`` or ``(256, 144)`` (``--resolution``).
    spp : int, optional
        Samples per pixel, at least 1 (``--spp``): the reference's spp, else ``camera.spp``.
    config : LocalConfig or str, optional
        The local model's configuration (or a preset name), instead of the scene's ``[local]``.
    variant : str, optional
        Mitsuba variant, if the program has not chosen one (default ``llvm_ad_rgb``).

    Returns
    -------
    numpy.ndarray
        Linear float32 RGB, shape (H, W, 3).

    Raises
    ------
    lightcheck.scenes.SceneError
        A scene file or override that breaks the format (one line: file, key, reason).
    lightcheck.scene_options.InputError
        A bad option (``spp=0``, ``resolution="big"``, an unknown renderer or preset), a
        ``ValueError``; the message is the CLI's line with the option spelled ``spp=0``.
    """
    _renderer(renderer, under_test=False)
    _, scene = _prepared(
        scene, preset=preset, overrides=overrides, resolution=resolution, spp=spp, renderer=renderer
    )
    _ensure(variant)
    from lightcheck.runs import renderers

    return renderers.render(
        scene, renderer, spp=spp if renderer == "reference" else None, config=_config(config)
    ).image


def compare(
    scene,
    *,
    renderer: str = "local",
    preset: str | None = None,
    overrides=None,
    resolution=None,
    spp: int | None = None,
    config=None,
    reference_spp: int | None = None,
    use_cache: bool = True,
    repeats: int = 3,
    variant: str | None = None,
):
    """Measure a renderer against the reference, as ``lightcheck compare`` does.

    Parameters
    ----------
    scene : Scene or str or Path
        A loaded scene (:func:`load`) or the path of a scene file.
    renderer : str, default ``"local"``
        The renderer under test (:func:`lightcheck.renderers.under_test_names`: ``"local"``,
        ``"glsl"``). ``lightcheck compare`` checks a scene with a ``[glsl]`` table with both:
        :func:`lightcheck.compare.compare_gated`.
    preset, overrides, resolution : optional
        As for :func:`render` (``--preset``, ``--set``, ``--resolution``).
    spp : int, optional
        Samples per pixel, at least 1 (``--spp``): ``camera.spp`` and the reference's.
    config : LocalConfig or str, optional
        The local model's configuration (or a preset name).
    reference_spp : int, optional
        The reference's spp alone (default: ``spp``, else chosen from the scene).
    use_cache : bool, default True
        Take the reference from the user cache (docs/caches.md) when it is there.
    repeats : int, default 3
        Warm runs timed; their median is reported.
    variant : str, optional
        Mitsuba variant, if the program has not chosen one.

    Returns
    -------
    lightcheck.result.Comparison
        ``.metrics.headline`` (over the covered pixels, what the scene's ``[expect]`` checks
        ``.thresholds`` and ``.passed`` read), ``.metrics.covered`` and
        ``.metrics.full_frame`` (each with ``.ssim``, ``.flip``, ``.hdr_flip``, ``.psnr``,
        ``.relmse``, ``.energy_ratio``), the cold and warm times (``.local_info``). In a
        notebook it shows itself (the images, the figures, the thresholds);
        ``.save(folder)`` writes its images and ``case.json``.

    Raises
    ------
    lightcheck.scenes.SceneError, lightcheck.scene_options.InputError
        As :func:`render`.
    """
    _renderer(renderer, under_test=True)
    path, scene = _prepared(
        scene, preset=preset, overrides=overrides, resolution=resolution, spp=spp, renderer="local"
    )
    if reference_spp is not None:
        from lightcheck.runs.scene_options import positive

        positive(reference_spp, "reference_spp", cli=False)
    _ensure(variant)
    from lightcheck.runs.compare import compare as compare_scene

    return compare_scene(
        scene,
        config=_config(config),
        reference_spp=reference_spp if reference_spp is not None else spp,
        use_cache=use_cache,
        repeats=repeats,
        scene_path=path,
        renderer=renderer,
    )


def ablate(
    scene,
    *,
    preset: str | None = None,
    overrides=None,
    resolution=None,
    reference_spp: int | None = None,
    repeats: int = 3,
    use_cache: bool = True,
    variant: str | None = None,
):
    """The approximation ladder of ``scene`` (:class:`lightcheck.ablate.Ladder`): the physical
    preset, each classic approximation alone, and the classic preset, each measured against
    the reference (``.rungs[i].metrics``, ``.warm_ms``, ``.what``, ``.drops``). The same
    reference and figures as ``lightcheck ablate`` and the report
    (:func:`lightcheck.ablate.scene_ladder`). ``preset``, ``overrides``, ``resolution``: as
    for :func:`render`, with the same checks and errors."""
    _, scene = _prepared(scene, preset=preset, overrides=overrides, resolution=resolution)
    if reference_spp is not None:
        from lightcheck.runs.scene_options import positive

        positive(reference_spp, "reference_spp", cli=False)
    _ensure(variant)
    from lightcheck.runs.ablate import scene_ladder
    from lightcheck.runs.compare import scene_reference

    ref, meta = scene_reference(scene, reference_spp, use_cache=use_cache)
    return scene_ladder(scene, ref, meta, repeats=repeats, use_cache=use_cache)


def report(
    scenes=None,
    out="reports/latest",
    *,
    resolution: tuple[int, int] | None = None,
    progress: bool = False,
    repeats: int = 3,
    use_cache: bool = True,
    variant: str | None = None,
):
    """The HTML report of scene files (default: the whole library) in the folder ``out``.

    Returns the :class:`lightcheck.report.Summary` (``.index``: the path of
    ``index.html``; ``.failed``: the titles of scenes that fail their ``[expect]``).
    """
    variant = _ensure(variant)
    from lightcheck.report import build

    paths = None if scenes is None else [scenes] if isinstance(scenes, (str, Path)) else list(scenes)
    return build(
        paths,
        out,
        progress=progress,
        resolution=resolution,
        variant=variant,
        repeats=repeats,
        use_cache=use_cache,
    )
