"""Size limits: what a scene may ask of the machine, checked before anything is allocated.

A scene that breaks one is refused with one line naming the file, the key,
the value and the limit (a :class:`LimitError`, exit code 2 on the command
line). The limits guard against typos and absurd inputs (a resolution of
100000 x 100000, ``detail = 100000``, 2000 lights), not against large work a
user means: ``--allow-large`` on the command line, or the environment
variable ``LIGHTCHECK_ALLOW_LARGE=1``, lifts them all. The ranges the
renderers need to stay finite (schema.py: positive, normal, int32) are not
limits and always hold.

| limit | value | why |
| --- | --- | --- |
| pixels | 4096 x 4096 = 16.8 M (each side at most 16384) | a float32 RGB film of 200 MB per renderer |
| spp | 4096 per pixel, camera or reference | the converged references need 256 (direct) to 1024 (path) |
| samples | 2^31 per render (pixels x spp) | one wavefront of Dr.Jit's LLVM backend; 1920 x 1080 at 1024 spp fits |
| triangles | 4 M in the whole scene (built-in shapes by their ``detail``, mesh files by their faces) | ~0.5 GB of vertex data and BVH per renderer |
| lights | 64 | every light is traced into the local model's kernel and sampled by the reference |
| mesh file | 256 MB | checked with ``stat`` before the file is read |
| texture | 4096 x 4096 pixels, 64 MB file | a float32 RGB copy of 200 MB per renderer; the size is read from the header before decoding |
"""

from __future__ import annotations

import contextlib
import contextvars
import os
from dataclasses import dataclass
from pathlib import Path

from .errors import SceneError

#: Set (to anything but "", "0", "false", "no") to lift every limit, as ``--allow-large`` does.
ENV = "LIGHTCHECK_ALLOW_LARGE"
LIFT = f"--allow-large (or {ENV}=1) lifts the limit"


class LimitError(SceneError):
    """A scene asks for more than a limit allows; the message is one line."""


@dataclass(frozen=True)
class Limits:
    pixels: int = 4096 * 4096
    side: int = 16384
    spp: int = 4096
    samples: int = 2**31
    triangles: int = 4_000_000
    lights: int = 64
    mesh_bytes: int = 256 * 2**20
    texture_pixels: int = 4096 * 4096
    texture_bytes: int = 64 * 2**20


DEFAULT = Limits()

#: Set by :func:`allowing` for the block that runs inside it (this thread or task only).
_allowed: contextvars.ContextVar[bool] = contextvars.ContextVar("lightcheck_allow_large", default=False)


#: Set (as ``--allow-outside`` does) to let a scene file name files outside its folder.
OUTSIDE_ENV = "LIGHTCHECK_ALLOW_OUTSIDE"


def env_flag(name: str) -> bool:
    """True where the environment variable ``name`` is set to anything but "", "0", "false", "no"."""
    return os.environ.get(name, "").strip().lower() not in ("", "0", "false", "no")


@contextlib.contextmanager
def env_flag_set(name: str, on: bool = True):
    """``with env_flag_set(NAME, args.flag):`` the environment variable ``name`` is "1" for the
    block (restored after; child processes see it); nothing changes when ``on`` is false."""
    if not on:
        yield
        return
    old = os.environ.get(name)
    os.environ[name] = "1"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = old


def outside_allowed() -> bool:
    """True where ``LIGHTCHECK_ALLOW_OUTSIDE`` lets scene files read paths outside their folder."""
    return env_flag(OUTSIDE_ENV)


def allowing_outside(allow: bool = True):
    """``with allowing_outside(args.allow_outside):`` files outside a scene's folder, for the block."""
    return env_flag_set(OUTSIDE_ENV, allow)


def lifted() -> bool:
    """True where ``--allow-large`` (:func:`allowing`) or ``LIGHTCHECK_ALLOW_LARGE`` lifts the limits."""
    return _allowed.get() or env_flag(ENV)


def active() -> Limits | None:
    """The limits in force, or None where they are lifted."""
    return None if lifted() else DEFAULT


@contextlib.contextmanager
def allowing(allow: bool = True):
    """``with allowing(args.allow_large):`` lift the limits for the block (restored after).

    A context variable, not the environment: other threads, and child processes, keep the
    limits (a thread started inside the block starts from an empty context too).
    """
    if not allow:
        yield
        return
    token = _allowed.set(True)
    try:
        yield
    finally:
        _allowed.reset(token)


def _count(n: int) -> str:
    """16777216 -> '16.8 M' (exact below a million)."""
    for size, unit in ((1e12, "T"), (1e9, "G"), (1e6, "M")):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return str(n)


def _refuse(where: str, what: str, limit: str) -> LimitError:
    return LimitError(f"{where}: {what}, above the limit of {limit}; {LIFT}")


def check_samples(where: str, width: int, height: int, spp: int, key: str = "spp") -> None:
    """Refuse ``spp`` above the per-pixel limit, or width x height x spp above the sample limit."""
    lim = active()
    if lim is None:
        return
    if spp > lim.spp:
        raise _refuse(f"{where}{key}", f"{spp} samples per pixel", f"{lim.spp}")
    total = width * height * spp
    if total > lim.samples:
        raise _refuse(
            f"{where}{key}",
            f"{width} x {height} pixels x {spp} spp = {_count(total)} samples per render",
            f"{_count(lim.samples)} (2^31)",
        )


def check_scene(scene, name: str) -> None:
    """Every limit a loaded scene can break: pixels, spp, samples, lights, triangles."""
    from . import meshcheck
    from .meshes import triangle_count

    lim = active()
    if lim is None:
        return
    width, height = scene.camera.resolution
    if max(width, height) > lim.side or width * height > lim.pixels:
        raise _refuse(
            f"{name}: camera.resolution",
            f"{width} x {height} = {_count(width * height)} pixels",
            f"{_count(lim.pixels)} (4096 x 4096, each side <= {lim.side})",
        )
    check_samples(f"{name}: ", width, height, scene.camera.spp, "camera.spp")
    if scene.reference.spp is not None:
        check_samples(f"{name}: ", width, height, scene.reference.spp, "reference.spp")
    if len(scene.lights) > lim.lights:
        raise _refuse(f"{name}: lights", f"{len(scene.lights)} lights", str(lim.lights))
    total = 0
    for i, obj in enumerate(scene.objects):
        if obj.file is not None:  # counted from the file itself, once per object using it
            n = meshcheck.inspect(obj.file).triangles
            if n > lim.triangles:
                raise _refuse(
                    f"{name}: objects[{i}].file",
                    f"{Path(obj.file).name} has {_count(n)} triangles",
                    f"{_count(lim.triangles)} in a scene",
                )
            total += n
            continue
        n = triangle_count(obj.shape, obj.detail)
        if n > lim.triangles:
            raise _refuse(
                f"{name}: objects[{i}].detail",
                f"{obj.shape} of detail {obj.detail} makes {_count(n)} triangles",
                f"{_count(lim.triangles)} in a scene",
            )
        total += n
    if total > lim.triangles:
        raise _refuse(
            f"{name}: objects",
            f"{len(scene.objects)} objects make {_count(total)} triangles",
            f"{_count(lim.triangles)} in a scene",
        )


def _size_on_disk(path) -> int:
    """The file's size from ``stat`` (nothing is read); 0 where it cannot be had."""
    try:
        return Path(path).stat().st_size
    except OSError:
        return 0


def check_mesh_file(path, where: str) -> None:
    """Refuse a mesh file larger than the limit, from its size on disk (nothing is read)."""
    lim = active()
    if lim is None:
        return
    size = _size_on_disk(path)  # 0 if unreadable: the loader reports a missing file itself
    if size > lim.mesh_bytes:
        raise _refuse(
            where,
            f"{Path(path).name} is {size / 2**20:.0f} MB",
            f"{lim.mesh_bytes // 2**20} MB per mesh file",
        )


def check_mesh_triangles(n: int, name: str, where: str) -> None:
    """Refuse a mesh file with more triangles than a whole scene may have."""
    lim = active()
    if lim is not None and n > lim.triangles:
        raise _refuse(where, f"{name} has {_count(n)} triangles", f"{_count(lim.triangles)} in a scene")


def check_texture(path, width: int | None, height: int | None, where: str) -> None:
    """Refuse a texture file larger than the limits: its bytes (``stat``), or, where known,
    its width x height (from the image's header, before it is decoded)."""
    lim = active()
    if lim is None:
        return
    size = _size_on_disk(path)
    if size > lim.texture_bytes:
        raise _refuse(
            where,
            f"{Path(path).name} is {size / 2**20:.0f} MB",
            f"{lim.texture_bytes // 2**20} MB per texture file",
        )
    if width is not None and height is not None and width * height > lim.texture_pixels:
        raise _refuse(
            where,
            f"{Path(path).name} is {width} x {height} pixels",
            f"{_count(lim.texture_pixels)} (4096 x 4096) per texture",
        )
