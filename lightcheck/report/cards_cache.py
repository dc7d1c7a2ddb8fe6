"""The report's measurement cache: a scene's card, ``report.json`` entry and images, reused.

A warm ``lightcheck report`` (nothing changed since the last run) takes each unchanged
scene from here instead of measuring it again: no local render, no ladder rung, no
SSIM/FLIP, no sweep point, no PNG, no chart. What comes back is exactly what
:func:`lightcheck.report.merge` rebuilds a page from (a cached scene is a one-scene
shard): the card's template data, its ``report.json`` entry and its ``scenes/<id>/``
folder of images.

**Key** (:func:`key`): SHA-256 of

- the scene's canonical content: every key, texts included (they are on the card),
  with each mesh and ``[glsl]`` shader file replaced by its name and SHA-256; after
  ``--resolution``, so the override is part of it;
- its file name and card id (the id is in every image path of the card);
- the reference: its cache key (``reference.cache.key``) and the SHA-256 of the cached
  image (recorded in the reference entry's JSON). No cached reference: no key, the
  scene is measured (and stored once its reference is);
- the run's options that change measurements (:class:`Options`: variant, warm repeats,
  resolution override, GLSL column);
- the versions of the libraries that measure or draw (Mitsuba, Dr.Jit, NumPy,
  scikit-image, flip-evaluator, matplotlib, Pillow) and of Python;
- :func:`code_digest`: every ``.py`` file of the packages ``lightcheck`` (report and
  CLI included), ``lightcheck.scenes``, ``lightcheck.localmodel``,
  ``lightcheck.reference`` and ``lightcheck.glsl``, and the built-in shaders.
  Deliberately coarse: any change to that code measures every scene again, whether
  or not it could change a figure. The page templates are not in it: the page is
  drawn from the cached cards on every run, so a template change shows without
  measuring anything.

Not in the key, on purpose: the machine. A card's times are those of the run that
measured it; the card and ``report.json`` say so (``measured.at``, ``measured.host``).

**Entry**: ``<cache root>/cards/<key>/`` holding ``entry.json`` (format, key, when and
where it was measured, the card, the ``report.json`` entry, and every image file with
its size and SHA-256) and ``scene/`` (the files of ``scenes/<id>/``). It is built in a
temp folder beside it (``.lightcheck-tmp-*``, :mod:`lightcheck.scenes.tempfiles`) and
renamed into place whole, ``entry.json`` written last; a run killed before the rename
leaves only a temp folder, which no key names and the next writer there clears.

**Reading** (:func:`take`): ``entry.json`` must be a regular file holding a dict of
this format and key, listing every image path the card and entry name; each file is
linked (hard link where the file system allows, else copied) into the report and must
then have the recorded size and SHA-256. Anything else (truncated JSON, a missing or
changed image) is a miss: the scene is measured again and the entry replaced.

**Concurrent writers** (``report --shard I/N`` runs sharing a cache): each builds its
own temp folder and renames it into place; a rename onto an entry another run has just
completed fails and the existing entry is kept (both measured the same inputs). A
cache that cannot be written is one warning line; the report goes on without it.
"""

from __future__ import annotations

import datetime
import functools
import hashlib
import importlib.metadata as md
import json
import os
import re
import shutil
import socket
import stat
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

from ..scenes import diskcache, tempfiles, textures
from ..store import storage
from ..store.result import json_safe

#: Bump when the layout of an entry changes (old entries are then never read).
FORMAT_VERSION = 1
#: The folder of entries under the cache root, an entry's record and its images folder.
FOLDER, RECORD, IMAGES = "cards", "entry.json", "scene"
#: A record is a few hundred kB; anything longer is damage.
MAX_RECORD_BYTES = 1 << 26
#: The libraries whose versions are part of the key.
LIBRARIES = ("mitsuba", "drjit", "numpy", "scikit-image", "flip-evaluator", "matplotlib", "pillow")
#: An image path inside an entry: plain names, no ``..``, no absolute path.
_SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*(/[A-Za-z0-9_][A-Za-z0-9._-]*)*")


@dataclass(frozen=True)
class Options:
    """The options of a report run that change what a scene's card measures."""

    variant: str
    repeats: int
    resolution: tuple[int, int] | None
    glsl: bool  # the card has a GLSL column
    fits: bool = True  # the card has the fitted costs (report --no-fit: not)


@dataclass(frozen=True)
class Cached:
    """A valid entry, its files already placed in the report: the card, the entry, when measured."""

    card: dict
    entry: dict
    measured: dict  # {"at": ISO date, "host": name}


def folder() -> Path:
    """Where the entries live: ``<cache root>/cards``."""
    return storage.cache_root() / FOLDER


# -- the key ---------------------------------------------------------------------


def _package_dirs() -> list[tuple[str, Path]]:
    """(package name, its folder) of each package whose code is in :func:`code_digest`."""
    from lightcheck import glsl, localmodel, reference, scenes

    here = [("lightcheck", Path(__file__).resolve().parent.parent)]  # lightcheck's folder
    return here + [
        (m.__name__, Path(m.__file__).resolve().parent) for m in (scenes, localmodel, reference, glsl)
    ]


@functools.cache
def code_digest() -> str:
    """SHA-256 over the source that measures a scene and builds its card (see the module doc).

    Every ``*.py`` below each package folder (``__pycache__`` excluded; a package folder
    that holds another package's folder hashes it twice, which is harmless) and the
    built-in GLSL shaders, each as its path relative to the package and its bytes.
    """
    files = []
    for name, root in _package_dirs():
        files += diskcache.package_sources(name, root)
        if name == "lightcheck.glsl":
            files += [(f"{name}/shaders/{p.name}", p) for p in (root / "shaders").glob("*") if p.is_file()]
    return diskcache.code_fingerprint((), extra=files)


def scene_content(scene) -> dict:
    """Every key of the loaded ``scene``, JSON-ready, files as ``{name, sha256}`` (not paths)."""
    data = scene.model_dump(mode="json")
    data["written_format"] = scene.written_format  # the same tables mean another format's model
    for obj, raw in zip(data["objects"], scene.objects):
        if raw.file is not None:
            obj["file"] = {"name": Path(raw.file).name, "sha256": diskcache.file_sha256(raw.file)}
    textures.hash_paths(scene, data["materials"])
    if scene.glsl is not None:
        data["glsl"] = {
            stage: {
                "name": Path(getattr(scene.glsl, stage)).name,
                "sha256": diskcache.file_sha256(getattr(scene.glsl, stage)),
            }
            for stage in ("vertex", "fragment")
        }
    return data


@functools.cache
def _versions() -> dict:
    out = {"python": sys.version.split()[0]}
    for dist in LIBRARIES:
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = None
    return out


def key(scene, path: Path, card_id: str, options: Options) -> str | None:
    """The entry key of one scene of a run, or None when its reference is not cached."""
    from lightcheck.reference import cache

    ref_key = cache.key_for(scene, options.variant)
    ref_sha = cache.image_sha256(ref_key)
    if ref_sha is None:
        return None
    payload = {
        "format": FORMAT_VERSION,
        "code": code_digest(),
        "versions": _versions(),
        "scene": scene_content(scene),
        "file_name": Path(path).name,
        "card_id": card_id,
        "reference": {"key": ref_key, "sha256": ref_sha},
        "options": asdict(options),
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:40]


# -- reading ---------------------------------------------------------------------


def _read_record(path: Path):
    """The record at ``path`` if it is a regular file of at most MAX_RECORD_BYTES holding JSON."""
    return diskcache.load_json(path, limit=MAX_RECORD_BYTES)


#: Keys whose values are where the scene file is, never an image of the card.
_NOT_IMAGES = {"file", "scene_file"}


def _paths_named(value, prefix: str, found: set) -> set:
    """Every string in ``value`` (recursively) that names a file under ``prefix``."""
    if isinstance(value, dict):
        for k, v in value.items():
            if k not in _NOT_IMAGES:
                _paths_named(v, prefix, found)
    elif isinstance(value, list):
        for v in value:
            _paths_named(v, prefix, found)
    elif isinstance(value, str) and value.startswith(prefix):
        found.add(value[len(prefix) :])
    return found


def _valid_record(record, k: str, card_id: str) -> bool:
    """A record of this format and key whose file list covers every image its card names."""
    if (
        not isinstance(record, dict)
        or record.get("format") != FORMAT_VERSION
        or record.get("key") != k
        or record.get("card_id") != card_id
    ):
        return False
    card, entry, files, measured = (record.get(n) for n in ("card", "entry", "files", "measured"))
    if not (
        isinstance(card, dict)
        and isinstance(entry, dict)
        and isinstance(files, dict)
        and isinstance(measured, dict)
        and files
    ):
        return False
    for name, info in files.items():
        if not (
            isinstance(name, str)
            and _SAFE_NAME.fullmatch(name)
            and isinstance(info, dict)
            and isinstance(info.get("bytes"), int)
            and isinstance(info.get("sha256"), str)
        ):
            return False
    named = _paths_named([card, entry], f"scenes/{card_id}/", set())
    return named <= set(files)


def _link_or_copy(src: Path, dst: Path) -> None:
    """``dst`` becomes ``src``'s content: a hard link where the file system allows, else a copy."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


def _same_file(path: Path, info: dict) -> bool:
    try:
        st = path.lstat()
    except OSError:
        return False
    return (
        stat.S_ISREG(st.st_mode)
        and st.st_size == info["bytes"]
        and diskcache.file_sha256(path) == info["sha256"]
    )


def take(k: str, card_id: str, into: Path) -> Cached | None:
    """Entry ``k`` with its images placed in ``into`` (the card's ``scenes/<id>`` folder).

    None (and ``into`` left absent) if there is no such entry or any part of it is damaged:
    a record that is not valid JSON of this format, a file missing, or one whose size or
    SHA-256 (checked on the placed copy) is not the recorded one.
    """
    entry_dir = folder() / k
    record = _read_record(entry_dir / RECORD)
    if not _valid_record(record, k, card_id):
        return None
    images = entry_dir / IMAGES
    try:
        for name, info in record["files"].items():
            src = images / name
            if not stat.S_ISREG(src.lstat().st_mode):
                raise OSError(f"{name}: not a file")
            dst = into / name
            _link_or_copy(src, dst)
            if not _same_file(dst, info):
                raise OSError(f"{name}: changed")
    except OSError:
        shutil.rmtree(into, ignore_errors=True)
        return None
    return Cached(record["card"], record["entry"], record["measured"])


# -- writing ---------------------------------------------------------------------


def measured_now() -> dict:
    """When and where this run measured a scene (an entry's ``measured``)."""
    return {
        "at": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "host": socket.gethostname(),
    }


def _valid_entry(k: str, card_id: str) -> bool:
    """Is the stored entry ``k`` whole (record valid, every file of its recorded size and hash)?"""
    entry_dir = folder() / k
    record = _read_record(entry_dir / RECORD)
    if not _valid_record(record, k, card_id):
        return False
    return all(_same_file(entry_dir / IMAGES / name, info) for name, info in record["files"].items())


def store(k: str, card_id: str, card: dict, entry: dict, measured: dict, images: Path) -> bool:
    """Write entry ``k`` (``card``, ``entry``, the files of ``images``) atomically; True if stored.

    Built in a temp folder and renamed into place. An entry already there that is whole is
    kept (another run stored the same measurement first); a damaged one is replaced.
    False, after one warning line, where the cache cannot be written.
    """
    parent = folder()
    target = parent / k
    tmp = None
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = tempfiles.new_folder(parent)  # clears the temp folders of killed runs first
        files = {}
        for src in sorted(p for p in Path(images).rglob("*") if p.is_file()):
            name = src.relative_to(images).as_posix()
            dst = tmp / IMAGES / name
            _link_or_copy(src, dst)
            files[name] = {"bytes": dst.stat().st_size, "sha256": diskcache.file_sha256(dst)}
        record = {
            "format": FORMAT_VERSION,
            "key": k,
            "card_id": card_id,
            "measured": measured,
            "card": card,
            "entry": entry,
            "files": files,
        }
        (tmp / RECORD).write_text(json.dumps(json_safe(record), allow_nan=False), encoding="utf-8")
        if not _valid_record(json.loads((tmp / RECORD).read_text(encoding="utf-8")), k, card_id):
            tempfiles.discard(tmp)  # the card names a file it did not write: never store it
            return False
        _publish(tmp, target, k, card_id)
    except (OSError, ValueError) as exc:
        if tmp is not None:
            tempfiles.discard(tmp)
        diskcache.warn_once(
            f"cannot write the measurement cache {parent} ({diskcache.reason(exc)}); "
            "the report goes on without it"
        )
        return False
    return True


def _publish(tmp: Path, target: Path, k: str, card_id: str) -> None:
    """Rename the finished temp folder ``tmp`` to ``target``; keep a whole entry already there."""
    try:
        tempfiles.publish(tmp, target)  # fails if target is a non-empty folder
        return
    except OSError:
        if not target.exists():
            raise
    if _valid_entry(k, card_id):
        tempfiles.discard(tmp)  # another run was first with the same measurement
        return
    aside = tempfiles.new_folder(target.parent)  # a damaged entry: move it aside, then replace
    with tempfiles.deferred():
        os.replace(target, aside)
    tempfiles.discard(aside)
    tempfiles.publish(tmp, target)
