"""Files on disk: atomic writes, the cache root, images, and where a comparison's artefacts go.

Every file lightcheck writes goes through :func:`atomic_file`: it is written to a
temporary sibling named ``.lightcheck-tmp-HOST+PID+<random><suffix>`` and renamed
into place, so a reader sees the old file or the new one, never half of one.
Temporary files and folders get the permissions the umask allows (files
``0666 & ~umask``, folders ``0777 & ~umask``, like ``open()`` and ``mkdir``),
not ``mkstemp``'s ``0600``. :func:`clear_stale_temp` removes the leftovers of
a process that was killed between the two steps. The temp paths themselves are
``lightcheck.scenes.tempfiles``, which the reference's cache uses too.

Images are linear float32 RGB ``(H, W, 3)``: EXR keeps them as they are, PNG is
the display encoding (``colormaps.srgb8``: clipped, sRGB).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

import mitsuba as mi
import numpy as np

from ..figures import colormaps
from ..scenes import tempfiles
from ..scenes.diskcache import cache_root  # noqa: F401  (the cache root: storage.cache_root())

#: The artefacts of one comparison, in the order a failure message lists them.
ARTEFACTS = ("local.exr", "reference.exr", "diff.png", "ssim.png", "flip.png")

#: The file that records a comparison beside its artefacts (``Comparison.as_dict``).
RECORD = "case.json"


def slug(text: str, taken: set | None = None) -> str:
    """A file-system and URL-safe name for ``text``, unique within ``taken`` (updated)."""
    base = re.sub(r"[^a-z0-9]+", "-", str(text).lower()).strip("-")[:60] or "scene"
    name, i = base, 2
    while taken is not None and name in taken:
        name, i = f"{base}-{i}", i + 1
    if taken is not None:
        taken.add(name)
    return name


# -- atomic writes -------------------------------------------------------------
# The temp paths themselves (naming, umask modes, tracking for Ctrl-C, stale clean-up) are
# lightcheck.scenes.tempfiles: the reference's cache, one floor down, writes through it too.

#: The prefix of every temporary file and folder lightcheck creates.
TMP_PREFIX = tempfiles.PREFIX


@contextlib.contextmanager
def atomic_file(path):
    """``with atomic_file(p) as tmp:`` write the file ``tmp``; on success it replaces ``p``.

    ``tmp`` exists (empty) when the block starts, has ``p``'s suffix (writers
    that pick the format from the name keep working) and gets mode
    ``0666 & ~umask`` before the rename. On any exception, KeyboardInterrupt
    included, it is removed and ``p`` is left as it was. The parent folder is
    created if missing; stale temp files of killed runs there are cleared.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfiles.writing(path) as tmp:
        try:
            yield tmp
        except OSError as exc:  # a full disk names the file asked for, not its temp sibling
            if exc.filename is None or Path(exc.filename) == tmp:
                raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
            raise


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path``."""
    with atomic_file(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    return write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def atomic_folder(target):
    """``with atomic_folder("reports/latest") as tmp:`` fill ``tmp``; on success it becomes ``target``.

    ``tmp`` is a hidden sibling (``.lightcheck-tmp-HOST+PID+XXXX``, mode
    ``0777 & ~umask`` once published). On any exception (or Ctrl-C, see
    ``lightcheck.interrupts``) it is deleted and the previous ``target``, if
    any, is left as it was.
    """
    target = Path(target).absolute()
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = tempfiles.new_folder(target.parent)
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~tempfiles.umask())
        with tempfiles.deferred():  # a signal waits until the swap is done
            replace_folder(tmp, target)
            tempfiles.untrack(tmp)
    except BaseException:
        tempfiles.discard(tmp)
        raise


@contextlib.contextmanager
def naming_target(tmp: Path, target: Path):
    """An OSError in the block that names a path under the temp folder ``tmp`` names it under
    ``target`` instead (a full disk says which output file, not which temp file)."""
    try:
        yield
    except OSError as exc:
        name = str(exc.filename or "")
        if name.startswith(str(tmp)):
            raise OSError(exc.errno, exc.strerror or str(exc), str(target) + name[len(str(tmp)) :]) from None
        raise


@contextlib.contextmanager
def output_set(folder):
    """``with output_set(out) as tmp:`` write a command's files into ``tmp``; they appear in ``out``
    together, or (on any error, a full disk, Ctrl-C) none of them does.

    ``tmp`` is a temp folder inside ``out`` where it exists (one file system:
    ``out`` may be a mount point), else beside it; a new ``out`` is ``tmp``
    renamed, an existing one gets the files by one rename each (other files
    in it stay). An OSError names the path under ``out``, not the temp one.
    """
    folder = Path(folder).absolute()
    if os.path.lexists(folder) and not folder.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "exists and is not a folder", str(folder))
    fresh = not folder.exists()
    if fresh:
        folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = tempfiles.new_folder(folder.parent if fresh else folder)
    try:
        with naming_target(tmp, folder):
            yield tmp
        os.chmod(tmp, 0o777 & ~tempfiles.umask())
        with tempfiles.deferred():  # a signal waits until every file is in place
            if fresh:
                os.rename(tmp, folder)
            else:
                for root, _, names in os.walk(tmp):
                    rel = Path(root).relative_to(tmp)
                    (folder / rel).mkdir(exist_ok=True)
                    for name in names:
                        os.replace(Path(root) / name, folder / rel / name)
                tempfiles.discard(tmp)
            tempfiles.untrack(tmp)
    except BaseException:
        tempfiles.discard(tmp)
        raise


def replace_folder(new: Path, target: Path) -> None:
    """Move folder ``new`` to ``target``, replacing a previous ``target`` (restored on failure).

    Two renames on one file system: between them ``target`` is briefly absent,
    never half-written.
    """
    old = None
    if target.exists():
        old = tempfiles.new_folder(target.parent)
        os.rmdir(old)
        os.rename(target, old)
    try:
        os.rename(new, target)
    except BaseException:
        if old is not None:
            os.rename(old, target)
        raise
    if old is not None:
        tempfiles.discard(old)


def clear_stale_temp(folder) -> list[Path]:
    """Remove the temp files and folders that killed runs left in ``folder``; returns them.

    A temp path is stale when the process that made it (on this host) is gone,
    or it is older than a day (another host's): ``tempfiles.is_stale``.
    """
    return tempfiles.clean_stale(folder)


# -- where things live ---------------------------------------------------------


def safe_name(name: str) -> str:
    """A file-system-safe folder name (``tests/a.py::test[x]`` -> ``tests_a.py_test_x``)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "case"


@dataclass(frozen=True)
class SceneGoldens:
    """Where the goldens of one scene file live.

    | file | what |
    | --- | --- |
    | ``local`` | the local model's output (deterministic: checked to a tight tolerance) |
    | ``reference`` | the reference the thresholds are measured against |
    | ``reference_meta`` | how it was rendered: integrator, spp, scene hash (the stale check) |
    | ``variance`` | per-sample variance (XYZ) of the reference, for the z-test |
    """

    local: Path
    reference: Path
    reference_meta: Path
    variance: Path

    @classmethod
    def of(cls, scene_path, goldens_dir=None) -> "SceneGoldens":
        """Beside the scene file ``x.toml`` (or in ``goldens_dir``): ``x.golden.exr``,
        ``x.reference.exr``, ``x.reference.json``, ``x.variance.exr`` (the pytest plugin's layout)."""
        scene_path = Path(scene_path)
        base = Path(goldens_dir) if goldens_dir else scene_path.parent
        stem = scene_path.stem
        return cls(
            base / f"{stem}.golden.exr",
            base / f"{stem}.reference.exr",
            base / f"{stem}.reference.json",
            base / f"{stem}.variance.exr",
        )

    @classmethod
    def in_suite(cls, golden_dir, scene_id: str) -> "SceneGoldens":
        """The project's scene suite: ``local/<id>.exr``, ``reference/<id>.exr`` (+ ``.json``,
        ``.variance.exr``) under ``golden_dir`` (``tests/golden``; see :mod:`lightcheck.goldens`)."""
        golden_dir = Path(golden_dir)
        ref = golden_dir / "reference"
        return cls(
            golden_dir / "local" / f"{scene_id}.exr",
            ref / f"{scene_id}.exr",
            ref / f"{scene_id}.json",
            ref / f"{scene_id}.variance.exr",
        )


# -- images ----------------------------------------------------------------------


def _write_bitmap(path, bitmap) -> Path:
    with atomic_file(path) as tmp:
        try:
            bitmap.write(str(tmp))
        except RuntimeError as exc:  # Mitsuba's FileStream: "[FileStream] ... No space left on device"
            text = str(exc)
            code = next(
                (e for e in (errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EROFS) if os.strerror(e) in text),
                errno.EIO,
            )
            raise OSError(code, os.strerror(code), str(path)) from None
    return Path(path)


def write_exr(path, linear: np.ndarray, *, half: bool = False, xyz: bool = False) -> Path:
    """Linear float32 RGB as OpenEXR (``half``: 16-bit floats; ``xyz``: tagged as CIE XYZ)."""
    data = np.array(linear, dtype=np.float32, order="C")
    bitmap = mi.Bitmap(data, mi.Bitmap.PixelFormat.XYZ) if xyz else mi.Bitmap(data)
    if half:
        bitmap = bitmap.convert(component_format=mi.Struct.Type.Float16)
    return _write_bitmap(path, bitmap)


def write_png(path, rgb8: np.ndarray) -> Path:
    """An 8-bit RGB image (already display-encoded) as PNG."""
    return _write_bitmap(path, mi.Bitmap(np.array(rgb8, dtype=np.uint8, order="C")))


def write_image(path, linear: np.ndarray) -> Path:
    """``.exr``: linear; ``.png``: sRGB-encoded and clipped."""
    suffix = Path(path).suffix.lower()
    if suffix == ".exr":
        return write_exr(path, linear)
    if suffix == ".png":
        return write_png(path, colormaps.srgb8(linear))
    raise ValueError(f"{path}: unsupported image type {suffix!r} (use .exr or .png)")


def read_exr(path) -> np.ndarray:
    """An EXR's first three channels as float32 (H, W, 3)."""
    return np.array(mi.Bitmap(str(path)), dtype=np.float32)[..., :3]


def read_image(value, what: str = "image") -> np.ndarray:
    """An (H, W, 3) float32 linear image from an array or an ``.exr`` / ``.npy`` path.

    Raises FileNotFoundError for a missing file, ValueError for another type or shape.
    """
    if isinstance(value, (str, Path)):
        path = Path(value)
        if not path.is_file():
            raise FileNotFoundError(f"{what}: no such file: {path}")
        if path.suffix.lower() == ".npy":
            arr = np.load(path)
        elif path.suffix.lower() == ".exr":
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


# -- a comparison's artefacts ------------------------------------------------------


def write_maps(out, metrics) -> dict:
    """diff.png, ssim.png and flip.png of a :class:`lightcheck.metrics.Metrics` under ``out``.

    diff.png: linear ``|local - reference|`` (channel mean), magma on
    ``[0, vmax]``, vmax its 99.5th percentile; ssim.png: ``1 - SSIM`` on
    ``[0, 1]``; flip.png: the LDR-FLIP map on ``[0, 1]``. NaN pixels are drawn
    as 0. Returns ``{"diff_vmax": ..., "cmap": ...}``.
    """
    out = Path(out)
    diff = colormaps.error_map(np.nan_to_num(metrics.abs_diff, nan=0.0))
    write_png(out / "diff.png", diff.image)
    write_png(out / "ssim.png", colormaps.ssim_map_image(np.nan_to_num(metrics.ssim_map, nan=0.0)).image)
    write_png(out / "flip.png", colormaps.flip_map_image(np.nan_to_num(metrics.flip_map, nan=0.0)).image)
    return {"diff_vmax": diff.vmax, "cmap": diff.cmap}


def write_artefacts(out, comparison, *, record: bool = True) -> list[Path]:
    """A comparison's files under ``out``: :data:`ARTEFACTS` (those it has), its extra
    images (``ztest.png``...), and with ``record`` its :data:`RECORD`. Returns the image paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, image in (("local.exr", comparison.local), ("reference.exr", comparison.reference)):
        if image is not None:
            written.append(write_exr(out / name, image))
    if comparison.metrics is not None:
        write_maps(out, comparison.metrics)
        written += [out / n for n in ("diff.png", "ssim.png", "flip.png")]
    for name, image in comparison.extra_images.items():
        written.append(write_png(out / name, image))
    if record:
        write_text(out / RECORD, json.dumps(comparison.as_dict(), indent=1))
    return written
