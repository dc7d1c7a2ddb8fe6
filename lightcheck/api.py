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


def _config(config):
    if isinstance(config, str):
        from lightcheck.localmodel import PRESETS

        try:
            return PRESETS[config]
        except KeyError:
            raise ValueError(f"unknown preset {config!r}; known: {', '.join(PRESETS)}") from None
    return config


def _ensure(variant: str | None) -> str:
    from lightcheck import session

    return session.ensure(variant)


def render(scene, renderer: str = "local", *, spp: int | None = None, config=None,
           variant: str | None = None) -> np.ndarray:
    """One frame of ``scene``: linear float32 RGB, shape (H, W, 3).

    ``renderer``: ``"local"`` (the local model), ``"reference"`` (Mitsuba) or
    ``"glsl"`` (:data:`lightcheck.renderers.RENDERERS`); ``spp`` is the
    reference's samples per pixel; ``config`` a ``LocalConfig`` or a preset
    name (``"classic"``, ``"physical"``) for the local model.
    """
    scene = _scene(scene)
    _ensure(variant)
    from lightcheck import renderers

    return renderers.render(scene, renderer, spp=spp, config=_config(config)).image


def compare(scene, *, config=None, reference_spp: int | None = None, use_cache: bool = True,
            repeats: int = 3, variant: str | None = None, renderer: str = "local"):
    """The local model (or ``renderer``, e.g. ``"glsl"``: a name of
    :func:`lightcheck.renderers.under_test_names`) against the reference: a
    :class:`lightcheck.result.Comparison` (``lightcheck compare`` checks a scene with a
    ``[glsl]`` table with both: :func:`lightcheck.compare.compare_gated`).

    The figures: ``.metrics.headline`` (over the covered pixels, what the scene's
    ``[expect]`` checks ``.passed`` read), ``.metrics.covered`` and ``.metrics.full_frame``
    (each with ``.ssim``, ``.flip``, ``.hdr_flip``, ``.psnr``, ``.relmse``,
    ``.energy_ratio``; ``.metrics.ssim`` and the like are the full-frame ones); the
    local model's cold and warm times. The reference comes from the cache
    (``$LIGHTCHECK_CACHE``, else ``.cache/lightcheck``) when present.
    """
    path = scene if isinstance(scene, (str, Path)) else None
    scene = _scene(scene)
    _ensure(variant)
    from lightcheck.compare import compare as compare_scene

    return compare_scene(scene, config=_config(config), reference_spp=reference_spp,
                         use_cache=use_cache, repeats=repeats, scene_path=path, renderer=renderer)


def ablate(scene, *, reference_spp: int | None = None, repeats: int = 3,
           use_cache: bool = True, variant: str | None = None):
    """The approximation ladder of ``scene`` (:class:`lightcheck.ablate.Ladder`): the physical
    preset, each classic approximation alone, and the classic preset, each measured against
    the reference (``.rungs[i].metrics``, ``.warm_ms``, ``.what``, ``.drops``). The same
    reference and figures as ``lightcheck ablate`` and the report
    (:func:`lightcheck.ablate.scene_ladder`)."""
    scene = _scene(scene)
    _ensure(variant)
    from lightcheck.ablate import scene_ladder
    from lightcheck.compare import scene_reference

    ref, meta = scene_reference(scene, reference_spp, use_cache=use_cache)
    return scene_ladder(scene, ref, meta, repeats=repeats, use_cache=use_cache)


def report(scenes=None, out="reports/latest", *, resolution: tuple[int, int] | None = None,
           progress: bool = False, repeats: int = 3, use_cache: bool = True,
           variant: str | None = None):
    """The HTML report of scene files (default: the whole library) in the folder ``out``.

    Returns the :class:`lightcheck.report.Summary` (``.index``: the path of
    ``index.html``; ``.failed``: the titles of scenes that fail their ``[expect]``).
    """
    variant = _ensure(variant)
    from lightcheck.report import build

    paths = None if scenes is None else [scenes] if isinstance(scenes, (str, Path)) else list(scenes)
    return build(paths, out, progress=progress, resolution=resolution, variant=variant,
                 repeats=repeats, use_cache=use_cache)
