"""Goldens: stored images a scene's renders are checked against, and how to keep them current.

Two layouts (:class:`lightcheck.storage.SceneGoldens`): beside each scene file
(the pytest plugin's, ``x.golden.exr``, ``x.reference.exr``..., keyed by case:
:func:`case_goldens`), and the
project's own scene suite under ``tests/golden`` (``local/<id>.exr``,
``reference/<id>.exr``), whose scenes are the library's lecture and
calibration scenes at :data:`SUITE_WIDTH` pixels wide (:func:`suite_scenes`,
:func:`suite_id`, :func:`suite_scene`).

A stored reference carries a fingerprint (:func:`reference_fingerprint`): the
hash of the canonical scene and the plan it was rendered with, so a golden
whose scene changed is reported stale (:func:`stale_reason`), never silently used.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import mitsuba as mi
import numpy as np

from lightcheck import reference, scenes
from lightcheck.reference import cache as reference_cache

from . import storage
from .result import GOLDEN_ATOL, GOLDEN_OUTLIER_SHARE, GOLDEN_RTOL, GoldenCheck
from .storage import SceneGoldens

#: The scene suite renders every scene at most this many pixels wide (aspect kept).
SUITE_WIDTH = 128


# -- the local model's golden ------------------------------------------------------


def check(
    image: np.ndarray,
    golden_path,
    rtol: float = GOLDEN_RTOL,
    atol: float = GOLDEN_ATOL,
    allowed_share: float = GOLDEN_OUTLIER_SHARE,
) -> GoldenCheck:
    """``image`` against the golden EXR at ``golden_path`` (which must exist).

    A pixel is outside when a channel has ``|image - golden| > rtol*|golden| + atol``.
    """
    path = Path(golden_path)
    golden = storage.read_image(path, "golden")
    if golden.shape != image.shape:
        return GoldenCheck(
            path,
            float("inf"),
            1.0,
            image.shape[0] * image.shape[1],
            rtol,
            atol,
            allowed_share,
            f"shape {image.shape[:2]} != golden's {golden.shape[:2]}",
        )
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
    return (
        f"{100 * changed.mean():.1f}% of pixels changed, max |diff| {diff.max():.3g}, "
        f"mean {float(new.mean()) / mean_old:.3f}x the old"
    )


def write_local(path, image: np.ndarray) -> str:
    """Store ``image`` as the local golden at ``path``; returns the change line (``path (why): ...``)."""
    path = Path(path)
    old = storage.read_image(path) if path.is_file() else None
    storage.write_exr(path, image)
    why = "missing" if old is None else "did not match"
    return f"{path} ({why}): {describe_change(old, image)}"


# -- which goldens a case uses ------------------------------------------------------


def case_key(name: str | None = None, config: str | None = None, renderer: str | None = None) -> str:
    """The part of a local golden's name that tells cases of one scene file apart.

    A case is (scene, renderer, config, name): the folder mode (lightcheck's
    local model, the scene's own ``[local]``, no name) has the empty key; a
    marker's ``name``, a ``config`` preset and a user's own renderer each add
    a dotted part, in that order: ``pawn.mine.classic.my_renderer.golden.exr``.
    """
    parts = [storage.safe_name(p) for p in (name, config, renderer) if p]
    return ".".join(parts)


def case_goldens(
    scene_path, goldens_dir=None, *, key: str = "", resolution: tuple[int, int] | None = None
) -> SceneGoldens:
    """The goldens of one case of the scene file ``x.toml``, beside it or in ``goldens_dir``.

    ``resolution`` (W, H) is given when the case renders at another size than
    the file's (``--lightcheck-max-width``); it adds ``.<W>x<H>`` to every
    golden, so a smaller CI run never reads the full-size goldens. The
    reference goldens depend on the scene and the resolution only (Mitsuba
    renders the file's scene), the local golden on the case ``key`` too
    (:func:`case_key`). With neither: :meth:`SceneGoldens.of`'s plain names.
    """
    scene_path = Path(scene_path)
    base = Path(goldens_dir) if goldens_dir else scene_path.parent
    stem = scene_path.stem + (f".{resolution[0]}x{resolution[1]}" if resolution else "")
    local = f"{stem}.{key}" if key else stem
    return SceneGoldens(
        base / f"{local}.golden.exr",
        base / f"{stem}.reference.exr",
        base / f"{stem}.reference.json",
        base / f"{stem}.variance.exr",
    )


# -- the stored reference ----------------------------------------------------------


def reference_fingerprint(scene, spp: int | None = None) -> dict:
    """What a stored reference must have been rendered from: the canonical scene's hash and the plan."""
    plan = reference.plan(scene, spp)
    text = json.dumps(reference_cache.canonical(scene), sort_keys=True, separators=(",", ":"))
    return {
        "scene_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "integrator": plan.integrator,
        "spp": plan.spp,
        "resolution": list(scene.camera.resolution),
    }


def read_reference_meta(path: Path) -> dict | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def stale_reason(meta: dict | None, fingerprint: dict) -> str | None:
    """Why a stored reference does not belong to the scene as it is now (None: it does)."""
    if meta is None:
        return "its .json (how it was rendered) is missing or unreadable"
    for key, what in (
        ("resolution", "resolution"),
        ("integrator", "integrator"),
        ("spp", "spp"),
        ("scene_sha256", "scene (camera, lights, materials, objects or effects)"),
    ):
        if meta.get(key) != fingerprint[key]:
            return f"the {what} changed since it was rendered"
    return None


def write_reference(goldens: SceneGoldens, scene, image, variance=None, spp=None, half: bool = False) -> None:
    """Store a reference golden (and its variance) with the fingerprint that makes it checkable."""
    fingerprint = reference_fingerprint(scene, spp)
    storage.write_exr(goldens.reference, image, half=half)
    meta = dict(
        fingerprint,
        variant=mi.variant(),
        mitsuba=mi.__version__,
        precision="float16" if half else "float32",
        variance=variance is not None,
    )
    if variance is not None:
        storage.write_exr(goldens.variance, variance, xyz=True)
    storage.write_text(goldens.reference_meta, json.dumps(meta, indent=1) + "\n")


# -- the project's scene suite ------------------------------------------------------


def at_width(scene, width: int | None):
    """``scene`` rendered at most ``width`` pixels wide, keeping its aspect ratio (height rounded)."""
    if not width:
        return scene
    w, h = scene.camera.resolution
    if w <= width:
        return scene
    return scenes.with_overrides(
        scene,
        {"camera.resolution": [int(width), max(1, round(h * width / w))]},
        name=f"{scene.title} (at {width} px)",
    )


def suite_scenes() -> list[Path]:
    """The suite: every lecture scene (``scenes/*.toml``) and calibration scene."""
    return scenes.library() + scenes.library("calibration/*.toml")


def suite_id(path) -> str:
    """A suite scene's id: its stem, ``calibration/<stem>`` for calibration scenes."""
    path = Path(path)
    return f"{path.parent.name}/{path.stem}" if path.parent.name == "calibration" else path.stem


def suite_scene(path):
    """The suite scene file at ``path``, at the suite's resolution."""
    return at_width(scenes.load(path), SUITE_WIDTH)


def suite_goldens(golden_dir, path) -> SceneGoldens:
    """Where the suite keeps the goldens of the scene file at ``path``."""
    return SceneGoldens.in_suite(golden_dir, suite_id(path))
