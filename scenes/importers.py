"""Assets as scenes: glTF 2.0 (``.gltf``, ``.glb``) and OBJ + MTL in, scene tables out (docs/import.md).

:func:`import_asset` turns an asset into an :class:`Imported`: the scene's tables
(format 2: materials, objects, lights, camera) and one world-space triangle mesh
per object, plus what the asset has that lightcheck does not render
(``unsupported``, listed on one stderr line; ``strict=True`` refuses instead).

* glTF is parsed by **pygltflib** (the JSON and GLB containers, every extension
  kept as written); the accessors are read with numpy views (offset, stride,
  component type) after every size and bound has been checked.
* OBJ + MTL by **trimesh** (``trimesh.load`` grouped by material,
  ``trimesh.exchange.obj.parse_mtl`` for the MTL's keys).

Every mesh is baked into the asset's world space (node transforms multiplied
root to leaf, normals by the inverse transpose, the winding reversed under a
mirroring transform) and written as a binary ``.ply`` (Mitsuba reads it).
Bad input is a :class:`SceneError` (one line, exit 2), checked before anything
is allocated: the limits are :data:`MAX_BUFFER_BYTES`, :data:`MAX_NODES`, and a
buffer must be a data URI or a file inside the asset's folder (never fetched).
"""

from __future__ import annotations

import base64
import binascii
import contextlib
import hashlib
import json
import math
import os
import re
import struct
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np

from . import cachedir, limits
from .discover import ASSET_SUFFIXES, looks_like_asset  # noqa: F401  (one rule for folders)
from .errors import SceneError

#: One buffer (or a .glb file) of at most this many bytes.
MAX_BUFFER_BYTES = 2 * 2**30
#: A .gltf's JSON of at most this many bytes (data URIs included: base64 is 4/3 of the data).
MAX_JSON_BYTES = MAX_BUFFER_BYTES * 4 // 3 + 2**20
#: A node tree of at most this many nodes.
MAX_NODES = 100_000
#: The default camera and film when an asset has none (docs/import.md, "Defaults").
DEFAULT_FOV = 40.0
DEFAULT_HEIGHT = 240
DEFAULT_RESOLUTION = (320, 240)
#: The default camera looks at the bounding sphere's centre from this direction (unnormalized).
DEFAULT_VIEW = (1.0, 0.6, 1.6)
#: The default key light: a directional light of colour 1 from above the camera's left.
KEY_LIGHT_FROM = (-0.5, 1.0, 0.8)
#: Photometric intensity to the scene's colour: 1 cd (point, spot) -> colour 1 (C / d^2 at
#: distance d, scene units taken for metres), 1 lux (directional) -> colour 1.
SCENE_PER_CANDELA = 1.0
SCENE_PER_LUX = 1.0

_COMPONENTS = {
    5120: np.int8,
    5121: np.uint8,
    5122: np.int16,
    5123: np.uint16,
    5125: np.uint32,
    5126: np.float32,
}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_MODES = {
    0: "points",
    1: "lines",
    2: "line loops",
    3: "line strips",
    4: "triangles",
    5: "triangle strips",
    6: "triangle fans",
}
#: Material extensions whose meaning lightcheck renders.
_MATERIAL_EXTENSIONS = {"KHR_materials_ior"}
#: Every extension the importer reads; any other one an asset uses is listed as not supported.
_SUPPORTED_EXTENSIONS = _MATERIAL_EXTENSIONS | {"KHR_lights_punctual"}


@dataclass
class Imported:
    """An asset read in: scene tables, world-space meshes (name -> (positions, normals, faces))."""

    source: Path
    importer: str
    data: dict
    meshes: dict = field(default_factory=dict)
    #: mesh name -> (V, 2) texture coordinates (glTF's TEXCOORD_0), written into its .ply
    uvs: dict = field(default_factory=dict)
    #: file name -> bytes of each texture image, written beside the meshes (write_meshes)
    images: dict = field(default_factory=dict)
    unsupported: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def summary_line(self) -> str:
        """The one stderr line: importer, what was ignored, what was approximated."""
        parts = [f"{self.source.name}: imported with {self.importer}"]
        if self.unsupported:
            parts.append("not supported (ignored): " + ", ".join(self.unsupported))
        if self.notes:
            parts.append("; ".join(self.notes))
        return "; ".join(parts)


@dataclass(frozen=True)
class Origin:
    """Where a scene (or some of its objects) came from: the asset's file name, the library
    that read it, what of it is not rendered (``ignored``) and what was approximated or
    defaulted (``notes``). ``embedded``: a mesh object of a TOML scene named the asset (its
    camera and lights were not used). Shown on the report's card (docs/import.md)."""

    file: str
    importer: str
    ignored: tuple = ()
    notes: tuple = ()
    embedded: bool = False

    @classmethod
    def of(cls, imp: "Imported", embedded: bool = False) -> "Origin":
        notes = () if embedded else tuple(imp.notes)
        return cls(imp.source.name, imp.importer, tuple(imp.unsupported), notes, embedded)

    def line(self) -> str:
        """``duck.glb, imported with pygltflib; ignored: ...; notes``: one line."""
        what = "meshes and materials from" if self.embedded else "from"
        parts = [f"{what} {self.file}, imported with {self.importer}"]
        parts.append("ignored: " + (", ".join(self.ignored) if self.ignored else "nothing"))
        parts.extend(self.notes)
        return "; ".join(parts)

    def as_dict(self) -> dict:
        return {
            "file": self.file,
            "importer": self.importer,
            "ignored": list(self.ignored),
            "notes": list(self.notes),
            "embedded": self.embedded,
        }


def is_asset(path) -> bool:
    return Path(str(path)).suffix.lower() in ASSET_SUFFIXES


def _bad(path: Path, what: str) -> SceneError:
    line = " ".join(f"{path.name}: {what}".split())
    return SceneError(line[:300])


# --- geometry helpers -----------------------------------------------------------------------


def _bake(positions, normals, faces, world):
    """World-space positions, normals (inverse transpose), faces (reversed where det < 0)."""
    world = np.asarray(world, np.float64)
    p = positions @ world[:3, :3].T + world[:3, 3]
    lin = world[:3, :3]
    det = np.linalg.det(lin)
    if abs(det) < 1e-300:
        return None
    n = normals @ np.linalg.inv(lin)  # (M^-T n) as rows
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.where(length > 0, length, 1), [0.0, 1.0, 0.0])
    f = faces[:, ::-1] if det < 0 else faces
    return p, n, np.ascontiguousarray(f)


def _flat(positions, faces):
    """Unindexed copies with one normal per face (glTF: flat normals when NORMAL is absent)."""
    p = positions[faces.reshape(-1)]
    tri = p.reshape(-1, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.where(length > 0, length, 1), [0.0, 1.0, 0.0])
    return p, np.repeat(n, 3, axis=0), np.arange(len(p), dtype=np.int64).reshape(-1, 3)


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def _key(name: str, taken: set, fallback: str) -> str:
    """A TOML-friendly unique key from an asset's name."""
    base = re.sub(r"[^A-Za-z0-9_-]+", "_", name or "").strip("_") or fallback
    key, i = base, 2
    while key in taken:
        key, i = f"{base}_{i}", i + 1
    taken.add(key)
    return key


def _clamp_colour(c):
    from .schema import MAX_COLOUR

    return [float(min(max(x, 0.0), MAX_COLOUR)) for x in c]


def _unit_interval(c):
    return [float(min(max(x, 0.0), 1.0)) for x in c]


# --- defaults ----------------------------------------------------------------------------------


def bounding_sphere(meshes: dict) -> tuple[np.ndarray, float]:
    """Centre and radius of the world-space vertices' bounding box's sphere."""
    pts = np.concatenate([p for p, _, _ in meshes.values()]) if meshes else np.zeros((1, 3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 1e-3)


def default_camera(meshes: dict) -> dict:
    """Frames the bounding sphere from :data:`DEFAULT_VIEW` with a vertical fov of
    :data:`DEFAULT_FOV` (the sphere fills the frame's height with 10% to spare)."""
    centre, radius = bounding_sphere(meshes)
    distance = 1.1 * radius / math.sin(math.radians(DEFAULT_FOV) / 2)
    eye = centre + _unit(DEFAULT_VIEW) * distance
    return {
        "eye": [float(x) for x in eye],
        "target": [float(x) for x in centre],
        "up": [0.0, 1.0, 0.0],
        "fov": DEFAULT_FOV,
        "resolution": list(DEFAULT_RESOLUTION),
    }


def _camera_frame(camera: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A camera dict's orthonormal frame ``(right, up, back)``: ``back`` from the target to the
    eye, ``right`` = up x back (the x axis where up is parallel to the view)."""
    back = _unit(np.asarray(camera["eye"], np.float64) - np.asarray(camera["target"], np.float64))
    right = np.cross(np.asarray(camera.get("up", [0.0, 1.0, 0.0]), np.float64), back)
    right = _unit(right) if np.linalg.norm(right) > 0 else np.array([1.0, 0.0, 0.0])
    return right, np.cross(back, right), back


def key_light(camera: dict) -> dict:
    """A directional light of colour 1 coming from :data:`KEY_LIGHT_FROM` in the camera's frame
    (right, up, back): above the camera's left shoulder."""
    right, up, back = _camera_frame(camera)
    a, b, c = KEY_LIGHT_FROM
    towards_light = _unit(a * right + b * up + c * back)
    return {"type": "directional", "direction": [float(-x) for x in towards_light], "color": [1.0, 1.0, 1.0]}


def _finish(imp: Imported, camera: dict | None, lights: list) -> Imported:
    from .schema import MAX_MAGNITUDE

    if not imp.meshes:
        raise _bad(imp.source, "no triangle geometry to render")
    for name, (p, n, _) in imp.meshes.items():
        if not (np.isfinite(p).all() and np.isfinite(n).all()) or np.abs(p).max() > MAX_MAGNITUDE:
            raise _bad(
                imp.source,
                f"{name}: vertex positions or normals are not finite numbers "
                f"within +-{MAX_MAGNITUDE:g} (after the node transforms)",
            )
    if camera is None:
        camera = default_camera(imp.meshes)
        imp.notes.append("no camera: the default one framing the bounds")
    if not lights:
        lights = [key_light(camera)]
        imp.notes.append("no lights: the default key light")
    imp.data.update(
        {
            "format": 2,
            "title": imp.source.stem,
            "description": imp.summary_line()
            .replace(": imported with", f": imported from {imp.source.name} with", 1)
            .split(": ", 1)[1],
            "camera": camera,
            "lights": lights,
        }
    )
    return imp


# --- glTF ---------------------------------------------------------------------------------------


def _precheck(path: Path, text: bytes) -> None:
    """The limits pygltflib would otherwise only meet after building every node: the node count
    and each buffer's declared size, on the JSON as the ``json`` module reads it."""
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise _bad(path, f"not a valid glTF file: {type(exc).__name__}: {exc}") from None
    if not isinstance(doc, dict):
        raise _bad(path, "not a valid glTF file: the JSON is not an object")
    nodes = doc.get("nodes") or []
    if isinstance(nodes, list) and len(nodes) > MAX_NODES:
        raise _bad(path, f"nodes: {len(nodes)} nodes, above the limit of {MAX_NODES}")
    for i, buf in enumerate(doc.get("buffers") or []):
        length = buf.get("byteLength") if isinstance(buf, dict) else None
        if isinstance(length, (int, float)) and length > MAX_BUFFER_BYTES:
            raise _bad(
                path,
                f"buffers[{i}].byteLength: {length:.0f} bytes, above the limit of "
                f"{MAX_BUFFER_BYTES // 2**30} GB per buffer",
            )


def _glb_json(path: Path) -> bytes:
    """A .glb's JSON chunk (the 12-byte header, then the chunk's length and type), for the
    pre-check only; pygltflib reads the container."""
    with open(path, "rb") as fh:
        head = fh.read(20)
        if len(head) < 20 or head[:4] != b"glTF":
            raise _bad(path, "not a valid .glb file (no glTF header)")
        length, kind = struct.unpack("<II", head[12:20])
        if kind != 0x4E4F534A:
            raise _bad(path, "not a valid .glb file (the first chunk is not JSON)")
        if length > path.stat().st_size:
            raise _bad(path, "not a valid .glb file (its JSON chunk runs past the file's end)")
        return fh.read(length)


def _gltf_document(path: Path):
    """The pygltflib document and the .glb's binary chunk (None for .gltf), size checked first."""
    import pygltflib

    size = path.stat().st_size
    limit = MAX_BUFFER_BYTES if path.suffix.lower() == ".glb" else MAX_JSON_BYTES
    if size > limit:
        raise _bad(path, f"{size / 2**20:.0f} MB, above the limit of {limit // 2**20} MB")
    _precheck(path, _glb_json(path) if path.suffix.lower() == ".glb" else path.read_bytes())
    try:
        if path.suffix.lower() == ".glb":
            gltf = pygltflib.GLTF2().load_binary(str(path))
            blob = gltf.binary_blob()
        else:
            gltf = pygltflib.GLTF2().load_json(str(path))
            blob = None
    except SceneError:
        raise
    except Exception as exc:  # json errors, struct errors, dataclass type errors
        raise _bad(path, f"not a valid glTF file: {type(exc).__name__}: {exc}") from None
    if gltf is None:
        raise _bad(path, "not a valid glTF file")
    return gltf, blob


def _gltf_buffers(path: Path, gltf, blob) -> list[bytes]:
    """Every buffer's bytes; declared sizes, URIs and data URIs checked before reading."""
    out = []
    for i, buf in enumerate(gltf.buffers or []):
        where = f"buffers[{i}]"
        length = buf.byteLength
        if not isinstance(length, int) or length < 0:
            raise _bad(path, f"{where}.byteLength: must be a non-negative integer")
        if length > MAX_BUFFER_BYTES:
            raise _bad(
                path,
                f"{where}.byteLength: {length} bytes, above the limit of "
                f"{MAX_BUFFER_BYTES // 2**30} GB per buffer",
            )
        uri = buf.uri
        if uri is None:
            if blob is None or i != 0:
                raise _bad(path, f"{where}: no uri and no GLB binary chunk")
            data = blob
        elif uri.startswith("data:"):
            head, sep, payload = uri.partition(",")
            if not sep or not head.endswith(";base64"):
                raise _bad(path, f"{where}.uri: a data URI must be base64")
            if len(payload) > 4 * ((length + 2) // 3) + 4:  # decoded size from the text, first
                raise _bad(path, f"{where}.uri: the data URI holds more than byteLength ({length}) bytes")
            try:
                data = base64.b64decode(payload, validate=True)
            except (binascii.Error, ValueError):
                raise _bad(path, f"{where}.uri: invalid base64 in the data URI") from None
        else:
            target = _beside(path, uri, f"{where}.uri", "buffers")
            size = target.stat().st_size
            if size > MAX_BUFFER_BYTES:
                raise _bad(
                    path,
                    f"{where}.uri: {size / 2**20:.0f} MB, above the limit of "
                    f"{MAX_BUFFER_BYTES // 2**30} GB per buffer",
                )
            data = target.read_bytes()
        if len(data) < length:
            raise _bad(path, f"{where}: holds {len(data)} bytes, byteLength says {length}")
        out.append(data)
    return out


def _beside(path: Path, uri: str, where: str, what: str) -> Path:
    """The file a relative ``uri`` of the asset at ``path`` names: in the asset's folder,
    existing; a URL (never fetched), a path outside the folder or a missing file is refused."""
    parsed = urlparse(uri)
    if parsed.scheme or parsed.netloc:
        raise _bad(
            path,
            f"{where}: {uri[:60]!r} is a URL; {what} are read from the asset's folder only, never fetched",
        )
    folder = path.parent.resolve()
    target = (folder / unquote(uri)).resolve()
    if not target.is_relative_to(folder):
        raise _bad(path, f"{where}: {uri[:60]!r} lies outside the asset's folder")
    if not target.is_file():
        raise _bad(path, f"{where}: no such file: {uri[:60]}")
    return target


class _Accessors:
    """Reads accessors as float64/int64 arrays from checked buffer views."""

    def __init__(self, path: Path, gltf, buffers):
        self.path, self.gltf, self.buffers = path, gltf, buffers

    def read(self, index, what: str) -> np.ndarray:
        gltf, path = self.gltf, self.path
        accessors = gltf.accessors or []
        if not isinstance(index, int) or not 0 <= index < len(accessors):
            raise _bad(path, f"{what}: accessor {index} does not exist")
        acc = accessors[index]
        where = f"accessors[{index}]"
        if acc.sparse is not None:
            raise _bad(path, f"{where}: sparse accessors are not supported")
        dtype = _COMPONENTS.get(acc.componentType)
        width = _WIDTH.get(acc.type)
        if dtype is None or width is None:
            raise _bad(path, f"{where}: unknown componentType {acc.componentType} or type {acc.type}")
        count = acc.count
        if not isinstance(count, int) or count < 0:
            raise _bad(path, f"{where}.count: must be a non-negative integer")
        itemsize = np.dtype(dtype).itemsize
        if acc.bufferView is None:
            return np.zeros((count, width), np.float64)
        views = gltf.bufferViews or []
        if not 0 <= acc.bufferView < len(views):
            raise _bad(path, f"{where}.bufferView: {acc.bufferView} does not exist")
        view = views[acc.bufferView]
        if not 0 <= (view.buffer or 0) < len(self.buffers):
            raise _bad(path, f"bufferViews[{acc.bufferView}].buffer: {view.buffer} does not exist")
        buf = self.buffers[view.buffer or 0]
        element = itemsize * width
        stride = view.byteStride or element
        if stride < element:
            raise _bad(
                path,
                f"bufferViews[{acc.bufferView}].byteStride: {stride} is less than "
                f"an element ({element} bytes)",
            )
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        view_end = (view.byteOffset or 0) + (view.byteLength or 0)
        end = start + (stride * (count - 1) + element if count else 0)
        if view_end > len(buf) or end > view_end:
            raise _bad(path, f"{where}: reads bytes {start}..{end} beyond its buffer view or buffer")
        if start % itemsize:
            raise _bad(path, f"{where}: byte offset {start} is not a multiple of {itemsize}")
        raw = np.ndarray(
            (count, width),
            dtype=np.dtype(dtype).newbyteorder("<"),
            buffer=buf,
            offset=start,
            strides=(stride, itemsize),
        )
        out = raw.astype(np.float64)
        if acc.normalized and dtype is not np.float32:
            info = np.iinfo(dtype)  # type: ignore[type-var]  # an integer dtype here
            out = np.maximum(out / info.max, -1.0)
        return out


def _trs(node) -> np.ndarray:
    """The node's local matrix: ``matrix`` (column-major) or T * R * S."""
    from trimesh import transformations as tf

    if node.matrix is not None:
        m = np.asarray(node.matrix, np.float64)
        if m.shape != (16,):
            raise ValueError("matrix must have 16 numbers")
        return m.reshape(4, 4).T
    t = np.eye(4)
    if node.translation is not None:
        t[:3, 3] = node.translation
    r = np.eye(4)
    if node.rotation is not None:
        x, y, z, w = node.rotation
        r = tf.quaternion_matrix([w, x, y, z])
    s = np.diag(list(node.scale) + [1.0]) if node.scale is not None else np.eye(4)
    return t @ r @ s


def _walk(path: Path, gltf):
    """(node index, world matrix) in depth-first order over the default scene's roots."""
    nodes = gltf.nodes or []
    if len(nodes) > MAX_NODES:
        raise _bad(path, f"nodes: {len(nodes)} nodes, above the limit of {MAX_NODES}")
    scenes_ = gltf.scenes or []
    if scenes_:
        which = gltf.scene if isinstance(gltf.scene, int) else 0
        if not 0 <= which < len(scenes_):
            raise _bad(path, f"scene: {which} does not exist")
        roots = list(scenes_[which].nodes or [])
    else:
        children = {c for n in nodes for c in (n.children or [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    seen = set()
    stack = [(r, np.eye(4)) for r in reversed(roots)]
    while stack:
        i, parent = stack.pop()
        if not isinstance(i, int) or not 0 <= i < len(nodes):
            raise _bad(path, f"nodes: node {i} does not exist")
        if i in seen:
            raise _bad(path, f"nodes[{i}]: reached twice (a cycle or a shared child)")
        seen.add(i)
        try:
            world = parent @ _trs(nodes[i])
        except (ValueError, TypeError):
            raise _bad(path, f"nodes[{i}]: matrix/translation/rotation/scale malformed") from None
        if not np.all(np.isfinite(world)):
            raise _bad(path, f"nodes[{i}]: transform is not finite")
        yield i, world
        for c in reversed(nodes[i].children or []):
            stack.append((c, world))


#: glTF's default sampler (repeat, linear): what both renderers filter with (scenes/textures.py)
_REPEAT, _LINEAR = 10497, (9729, 9987, None)
_IMAGE_SUFFIX = {"image/png": ".png", "image/jpeg": ".jpg"}


def _gltf_image(
    path: Path, gltf, buffers, texture_index, name: str, images: dict, unsupported: set
) -> str | None:
    """The file name of a texture's image, its bytes put in ``images`` (embedded as a data URI
    or a bufferView, or an external file of the asset's folder: never a URL)."""
    from . import limits

    textures = gltf.textures or []
    if not isinstance(texture_index, int) or not 0 <= texture_index < len(textures):
        raise _bad(path, f"textures[{texture_index}] does not exist")
    tex = textures[texture_index]
    where = f"textures[{texture_index}]"
    if tex.sampler is not None and 0 <= tex.sampler < len(gltf.samplers or []):
        smp = gltf.samplers[tex.sampler]
        if (
            (smp.wrapS or _REPEAT) != _REPEAT
            or (smp.wrapT or _REPEAT) != _REPEAT
            or smp.magFilter not in _LINEAR
        ):
            unsupported.add("texture samplers other than repeat / linear (sampled so)")
    images_ = gltf.images or []
    if tex.source is None or not 0 <= tex.source < len(images_):
        raise _bad(path, f"{where}.source: {tex.source} does not exist")
    image = images_[tex.source]
    where = f"images[{tex.source}]"
    if image.bufferView is not None:
        views = gltf.bufferViews or []
        if not 0 <= image.bufferView < len(views):
            raise _bad(path, f"{where}.bufferView: {image.bufferView} does not exist")
        view = views[image.bufferView]
        buf = buffers[view.buffer or 0] if 0 <= (view.buffer or 0) < len(buffers) else b""
        start = view.byteOffset or 0
        data = bytes(buf[start : start + (view.byteLength or 0)])
        suffix = _IMAGE_SUFFIX.get(image.mimeType or "", ".img")
    elif image.uri and image.uri.startswith("data:"):
        head, sep, payload = image.uri.partition(",")
        if not sep or not head.endswith(";base64"):
            raise _bad(path, f"{where}.uri: a data URI must be base64")
        if len(payload) > 4 * (limits.DEFAULT.texture_bytes // 3 + 1) and limits.active():
            raise _bad(
                path, f"{where}.uri: the data URI holds more than {limits.DEFAULT.texture_bytes // 2**20} MB"
            )
        try:
            data = base64.b64decode(payload, validate=True)
        except (binascii.Error, ValueError):
            raise _bad(path, f"{where}.uri: invalid base64 in the data URI") from None
        suffix = _IMAGE_SUFFIX.get(head[5:].split(";")[0], ".img")
    elif image.uri:
        target = _beside(path, image.uri, f"{where}.uri", "images")
        limits.check_texture(target, None, None, f"{path.name}: {where}.uri")
        data = target.read_bytes()
        suffix = target.suffix.lower() or ".img"
    else:
        raise _bad(path, f"{where}: neither a uri nor a bufferView")
    file = f"{name}{suffix}"
    images[file] = data
    return file


def _gltf_material(gltf, index, unsupported: set, textured=None) -> dict:
    """A ``model = "gltf"`` table from a glTF material (spec defaults where it gives none)."""
    if index is None:
        return {"model": "gltf", "base_color": [1.0, 1.0, 1.0], "metallic": 1.0, "roughness": 1.0}
    mat = gltf.materials[index]
    pbr = mat.pbrMetallicRoughness
    base = list(pbr.baseColorFactor) if pbr and pbr.baseColorFactor is not None else [1, 1, 1, 1]
    metallic = pbr.metallicFactor if pbr and pbr.metallicFactor is not None else 1.0
    roughness = pbr.roughnessFactor if pbr and pbr.roughnessFactor is not None else 1.0
    out = {
        "model": "gltf",
        "base_color": _unit_interval(base[:3]),
        "metallic": float(min(max(metallic, 0), 1)),
        "roughness": float(min(max(roughness, 0), 1)),
    }
    if pbr and pbr.baseColorTexture is not None:
        if textured is None:
            unsupported.add("baseColorTexture")
        else:
            if (pbr.baseColorTexture.texCoord or 0) != 0:
                unsupported.add("textures on TEXCOORD_1 (read on TEXCOORD_0)")
            out["base_color_texture"] = textured(pbr.baseColorTexture.index, "base_color")
    if pbr and pbr.metallicRoughnessTexture is not None:
        if textured is None:
            unsupported.add("metallicRoughnessTexture")
        else:
            if (pbr.metallicRoughnessTexture.texCoord or 0) != 0:
                unsupported.add("textures on TEXCOORD_1 (read on TEXCOORD_0)")
            out["metallic_roughness_texture"] = textured(
                pbr.metallicRoughnessTexture.index, "metallic_roughness"
            )
    if len(base) > 3 and base[3] < 1 or (mat.alphaMode or "OPAQUE") != "OPAQUE":
        unsupported.add("alpha (rendered opaque)")
    for name, key in (
        ("normalTexture", "normal maps"),
        ("occlusionTexture", "occlusion maps"),
        ("emissiveTexture", "emissive maps"),
    ):
        if getattr(mat, name, None) is not None:
            unsupported.add(key)
    if mat.emissiveFactor is not None and any(x > 0 for x in mat.emissiveFactor):
        unsupported.add("emission")
    ext = mat.extensions or {}
    if "KHR_materials_ior" in ext:
        ior = ext["KHR_materials_ior"].get("ior", 1.5)
        out["ior"] = float(min(max(ior, 1.0), 100.0)) if ior != 0 else 1.0
    for name in ext:
        if name not in _MATERIAL_EXTENSIONS:
            unsupported.add(name)
    return out


def _gltf_light(spec: dict, world: np.ndarray, notes: list, unsupported: set) -> dict:
    """A scene light from a KHR_lights_punctual light placed by its node (it shines along -Z)."""
    kind = spec.get("type")
    colour = np.asarray(spec.get("color", [1.0, 1.0, 1.0]), np.float64)
    intensity = float(spec.get("intensity", 1.0))
    position = world[:3, 3]
    direction = _unit(world[:3, :3] @ [0.0, 0.0, -1.0])
    if "range" in spec:
        unsupported.add("light range (lights fall off as 1/d^2 without a cut)")
    if kind == "directional":
        return {
            "type": "directional",
            "direction": [float(x) for x in direction],
            "color": _clamp_colour(colour * intensity * SCENE_PER_LUX),
        }
    light = {
        "position": [float(x) for x in position],
        "color": _clamp_colour(colour * intensity * SCENE_PER_CANDELA),
    }
    if kind == "point":
        return {"type": "point", **light}
    if kind == "spot":
        sp = spec.get("spot", {}) or {}
        outer = math.degrees(float(sp.get("outerConeAngle", math.pi / 4)))
        inner = math.degrees(float(sp.get("innerConeAngle", 0.0)))
        outer = min(max(outer, 1e-3), 90.0)
        note = (
            "spot cone: glTF's falloff is smoothstep-like in cos, the scene's linear in angle "
            "(inner -> beam, outer -> cutoff)"
        )
        if note not in notes:
            notes.append(note)
        return {
            "type": "spot",
            **light,
            "target": [float(x) for x in position + direction],
            "cutoff": outer,
            "beam": min(max(inner, 0.0), outer),
        }
    raise ValueError(f"unknown light type {kind!r}")


def _gltf_camera(gltf, index: int, world: np.ndarray) -> dict | None:
    cam = gltf.cameras[index]
    if cam.type != "perspective" or cam.perspective is None:
        return None
    p = cam.perspective
    fov = min(max(math.degrees(float(p.yfov)), 1e-3), 179.0)
    aspect = p.aspectRatio
    if aspect and aspect > 0:
        width = max(1, round(DEFAULT_HEIGHT * float(aspect)))
        resolution = [min(width, 4096), DEFAULT_HEIGHT]
    else:
        resolution = list(DEFAULT_RESOLUTION)
    eye = world[:3, 3]
    forward = _unit(world[:3, :3] @ [0.0, 0.0, -1.0])
    up = _unit(world[:3, :3] @ [0.0, 1.0, 0.0])
    return {
        "eye": [float(x) for x in eye],
        "target": [float(x) for x in eye + forward],
        "up": [float(x) for x in up],
        "fov": fov,
        "resolution": resolution,
    }


def _import_gltf(path: Path) -> Imported:
    gltf, blob = _gltf_document(path)
    imp = Imported(path, "pygltflib", {"materials": {}, "objects": []})
    unsupported: set = set()
    for name in gltf.extensionsRequired or []:
        if name in (
            "KHR_draco_mesh_compression",
            "EXT_meshopt_compression",
            "KHR_texture_basisu",
            "KHR_mesh_quantization",
        ):
            raise _bad(path, f"extensionsRequired: {name} is not supported")
    for name in gltf.extensionsUsed or []:  # nothing silently dropped: every other extension
        if name not in _SUPPORTED_EXTENSIONS:
            unsupported.add(str(name))
    if gltf.animations:
        unsupported.add("animation")
    if gltf.skins:
        unsupported.add("skins")
    nodes = list(_walk(path, gltf))  # the node limit comes before any buffer is read
    buffers = _gltf_buffers(path, gltf, blob)
    acc = _Accessors(path, gltf, buffers)
    lights_spec = ((gltf.extensions or {}).get("KHR_lights_punctual") or {}).get("lights") or []
    camera, lights = None, []
    clip: tuple = (None, None)  # the first camera's znear, zfar
    material_keys: dict = {}
    taken_m: set[str] = set()
    taken_o: set[str] = set()
    for i, world in nodes:
        node = gltf.nodes[i]
        if node.camera is not None and camera is None:
            if not 0 <= node.camera < len(gltf.cameras or []):
                raise _bad(path, f"nodes[{i}].camera: {node.camera} does not exist")
            camera = _gltf_camera(gltf, node.camera, world)
            if camera is None:
                unsupported.add("orthographic camera (default camera used)")
            else:
                perspective = gltf.cameras[node.camera].perspective
                clip = (perspective.znear, perspective.zfar)
        for name in node.extensions or {}:
            if name != "KHR_lights_punctual":
                unsupported.add(str(name))  # EXT_mesh_gpu_instancing, ...
        ext = (node.extensions or {}).get("KHR_lights_punctual")
        if ext is not None:
            li = ext.get("light")
            if not isinstance(li, int) or not 0 <= li < len(lights_spec):
                raise _bad(path, f"nodes[{i}].extensions.KHR_lights_punctual.light: {li} does not exist")
            try:
                lights.append(_gltf_light(lights_spec[li], world, imp.notes, unsupported))
            except (ValueError, TypeError) as exc:
                raise _bad(path, f"KHR_lights_punctual.lights[{li}]: {exc}") from None
        if getattr(node, "weights", None) or node.skin is not None:
            unsupported.add("skins" if node.skin is not None else "morph targets")
        if node.mesh is None:
            continue
        if not 0 <= node.mesh < len(gltf.meshes or []):
            raise _bad(path, f"nodes[{i}].mesh: {node.mesh} does not exist")
        mesh = gltf.meshes[node.mesh]
        for j, prim in enumerate(mesh.primitives or []):
            where = f"meshes[{node.mesh}].primitives[{j}]"
            mode = 4 if prim.mode is None else prim.mode
            if mode not in (4, 5, 6):
                unsupported.add(f"{_MODES.get(mode, f'mode {mode}')} primitives")
                continue
            if prim.targets:
                unsupported.add("morph targets")
            if (prim.extensions or {}).get("KHR_draco_mesh_compression") is not None:
                unsupported.add("KHR_draco_mesh_compression")
                continue
            attrs = prim.attributes
            if attrs is None or attrs.POSITION is None:
                raise _bad(path, f"{where}.attributes.POSITION: required")
            positions = acc.read(attrs.POSITION, f"{where}.attributes.POSITION")
            if positions.shape[1] != 3:
                raise _bad(path, f"{where}.attributes.POSITION: must be VEC3")
            if prim.indices is not None:
                idx = acc.read(prim.indices, f"{where}.indices")
                if idx.shape[1] != 1:
                    raise _bad(path, f"{where}.indices: must be SCALAR")
                idx = idx[:, 0].astype(np.int64)
            else:
                idx = np.arange(len(positions), dtype=np.int64)
            if len(idx) and (idx.min() < 0 or idx.max() >= len(positions)):
                raise _bad(path, f"{where}.indices: an index is beyond the {len(positions)} vertices")
            if mode == 4:
                faces = idx[: len(idx) // 3 * 3].reshape(-1, 3)
            elif mode == 5:  # strip: every other triangle flipped to keep the winding
                k = np.arange(max(len(idx) - 2, 0))
                faces = np.stack([idx[k], idx[k + 1 + k % 2], idx[k + 2 - k % 2]], axis=1)
            else:  # fan
                k = np.arange(1, max(len(idx) - 1, 1))
                faces = np.stack([np.full(len(k), idx[0] if len(idx) else 0), idx[k], idx[k + 1]], axis=1)
            if len(faces) == 0:
                continue
            limits.check_mesh_triangles(len(faces), path.name, f"{path.name}: {where}")
            uvs = None
            if attrs.TEXCOORD_0 is not None:
                uvs = acc.read(attrs.TEXCOORD_0, f"{where}.attributes.TEXCOORD_0")
                if uvs.shape != (len(positions), 2):
                    raise _bad(path, f"{where}.attributes.TEXCOORD_0: must be VEC2 with one per vertex")
            if attrs.NORMAL is not None:
                normals = acc.read(attrs.NORMAL, f"{where}.attributes.NORMAL")
                if normals.shape != positions.shape:
                    raise _bad(path, f"{where}.attributes.NORMAL: must be VEC3 with one per vertex")
            else:
                if uvs is not None:  # the flat copies carry their corner's coordinates
                    uvs = uvs[faces.reshape(-1)]
                positions, normals, faces = _flat(positions, faces)
            if attrs.COLOR_0 is not None:
                acc.read(attrs.COLOR_0, f"{where}.attributes.COLOR_0")
                unsupported.add("vertex colours (not yet)")
            baked = _bake(positions, normals, faces, world)
            if baked is None:
                continue  # a node scaled to nothing has no surface
            if prim.material is not None and not 0 <= prim.material < len(gltf.materials or []):
                raise _bad(path, f"{where}.material: {prim.material} does not exist")
            if prim.material not in material_keys:
                name = gltf.materials[prim.material].name if prim.material is not None else "default"
                key = _key(name or f"material_{prim.material}", taken_m, "material")
                material_keys[prim.material] = key
                imp.data["materials"][key] = _gltf_material(
                    gltf,
                    prim.material,
                    unsupported,
                    lambda t, what, key=key: _gltf_image(
                        path, gltf, buffers, t, f"{key}_{what}", imp.images, unsupported
                    ),
                )
            obj_key = _key(f"{mesh.name or f'mesh{node.mesh}'}_{j}", taken_o, "mesh")
            imp.meshes[obj_key] = baked
            if uvs is not None:
                imp.uvs[obj_key] = uvs
            imp.data["objects"].append(
                {"shape": "mesh", "file": f"{obj_key}.ply", "material": material_keys[prim.material]}
            )
    if camera is not None and _clipped(imp.meshes, camera, *clip):
        unsupported.add(
            "camera znear / zfar (the scene has no clipping planes: what lies outside them is drawn)"
        )
    imp.unsupported = sorted(unsupported)
    return _finish(imp, camera, lights)


def _clipped(meshes: dict, camera: dict, znear, zfar) -> bool:
    """Whether a vertex in the camera's field of view lies nearer than ``znear`` or beyond
    ``zfar`` (glTF's clipping planes, which the scene's camera does not have)."""
    eye = np.asarray(camera["eye"], np.float64)
    right, up, back = _camera_frame(camera)
    tan_y = math.tan(math.radians(camera["fov"]) / 2)
    tan_x = tan_y * camera["resolution"][0] / camera["resolution"][1]
    for positions, _, _ in meshes.values():
        d = np.asarray(positions, np.float64) - eye
        depth, x, y = -(d @ back), d @ right, d @ up
        seen = (depth > 0) & (np.abs(x) <= depth * tan_x) & (np.abs(y) <= depth * tan_y)
        if (seen & (depth < (znear or 0.0))).any() or (zfar and (seen & (depth > zfar)).any()):
            return True
    return False


# --- OBJ + MTL -----------------------------------------------------------------------------------


class _Resolver:
    """The trimesh resolver of an OBJ: MTL files from inside the asset's folder (trailing comments
    cut, :func:`_without_comments`), and for every texture name a 1 x 1 placeholder PNG, so that
    trimesh keeps the faces' texture coordinates while the real image is read by the importer
    (inside the folder, its size checked: :func:`_mtl_texture`), never decoded by trimesh."""

    def __init__(self, path: Path, mtllibs: frozenset = frozenset()):
        self.folder = path.parent.resolve()
        self.file_path, self.file_name = str(path), path.name  # what trimesh reads of a resolver
        self.mtllibs = mtllibs  # the OBJ's mtllib names: anything else asked for is a texture
        self.asked: list[str] = []

    def get(self, name):
        name = str(name).strip()
        if name in self.mtllibs:
            target = (self.folder / name).resolve()
            if not target.is_relative_to(self.folder) or not target.is_file():
                raise FileNotFoundError(name)
            return _without_comments(target.read_bytes())
        self.asked.append(name)
        return _placeholder_png()

    __getitem__ = get  # trimesh reads an mtllib as resolver[name]


_PLACEHOLDER: list = []


def _placeholder_png() -> bytes:
    if not _PLACEHOLDER:
        import io

        from PIL import Image

        buf = io.BytesIO()
        Image.new("RGB", (1, 1), (255, 255, 255)).save(buf, format="PNG")
        _PLACEHOLDER.append(buf.getvalue())
    return _PLACEHOLDER[0]


def _mtl_texture(path: Path, spec: dict, key: str, images: dict, unsupported: set) -> str | None:
    """The file name (beside the converted meshes) of an MTL material's ``map_Kd``, its bytes put
    in ``images``; None without one. The image lies beside the MTL, inside the asset's folder."""
    image = spec.get("image")
    written = image.info.get("file_path") if image is not None else None
    if not written:
        return None
    written = str(written).strip().replace("\\", "/")
    if written.startswith("-"):
        unsupported.add("map_Kd options (-s, -o, -clamp, ...; the texture is not used)")
        return None
    folder = path.parent.resolve()
    target = (Path(spec.get("_mtl_dir", folder)) / written).resolve()
    if not target.is_relative_to(folder):
        raise _bad(path, f"map_Kd {written[:60]!r} lies outside the asset's folder")
    if not target.is_file():
        raise _bad(path, f"map_Kd {written[:60]}: no such file")
    from . import textures

    textures.check(target, f"{path.name}: map_Kd")  # the limits, and that it decodes
    file = f"{key}_base_color{target.suffix.lower() or '.img'}"
    images[file] = target.read_bytes()
    return file


def _all_zero(values) -> bool:
    try:
        return all(float(v) == 0.0 for v in (values if isinstance(values, list) else [values]))
    except (TypeError, ValueError):
        return False


def _mtl_material(spec: dict, unsupported: set) -> dict:
    """``phong`` from an MTL material: illum 2 keeps Ka, Kd, Ks, Ns; 0 and 1 drop what they drop."""

    def rgb(key, default):
        v = spec.get(key, default)
        v = [v] * 3 if isinstance(v, (int, float)) else list(v)[:3]
        return _unit_interval([float(x) for x in (v + v[-1:] * 3)[:3]])

    try:
        illum = int(float((spec.get("illum") or ["2"])[0]))
    except (TypeError, ValueError):
        illum = 2
    kd, ka, ks = rgb("kd", [0.8, 0.8, 0.8]), rgb("ka", [0.0, 0.0, 0.0]), rgb("ks", [0.0, 0.0, 0.0])
    ns = spec.get("ns", 1.0)
    ns = float(ns if isinstance(ns, (int, float)) else ns[0])
    ns = min(max(ns, 0.0), 1e7) if math.isfinite(ns) else 1.0
    if illum == 0:  # colour on, ambient off: the surface shows Kd flat (no light model)
        unsupported.add("illum 0 (constant colour; rendered as diffuse Kd)")
        return {"model": "phong", "kd": kd, "ks": [0.0, 0.0, 0.0], "shininess": 1.0, "ka": ka}
    if illum == 1:  # ambient and diffuse, no specular
        return {"model": "phong", "kd": kd, "ks": [0.0, 0.0, 0.0], "shininess": 1.0, "ka": ka}
    if illum > 2:
        unsupported.add(f"illum {illum} (rendered as illum 2)")
    for key, what in (
        ("d", "d (dissolve)"),
        ("tr", "Tr (transparency)"),
        ("map_ks", "map_Ks"),
        ("map_bump", "bump maps"),
        ("bump", "bump maps"),
        ("map_d", "map_d"),
        ("ke", "Ke (emission)"),
        ("ni", "Ni"),
    ):
        if key in spec:
            if key in ("d", "tr"):
                try:
                    value = float(spec[key][0])
                except (TypeError, ValueError, IndexError):
                    value = None
                if (key == "d" and value == 1.0) or (key == "tr" and value == 0.0):
                    continue  # opaque, as rendered
            if key == "ke" and _all_zero(spec[key]):
                continue  # no emission, as rendered
            unsupported.add(what)
    return {"model": "phong", "kd": kd, "ks": ks, "shininess": ns, "ka": ka}


def _without_comments(mtl: bytes) -> bytes:
    """The MTL with each line's ``# ...`` cut off: trimesh drops a whole line with a trailing
    comment (``Ka 0.63 0.065 0.05 # Red``, as McGuire's Cornell box writes it)."""
    return b"\n".join(line.split(b"#", 1)[0].rstrip() for line in mtl.splitlines())


def _import_obj(path: Path) -> Imported:
    from trimesh.exchange.obj import parse_mtl

    limits.check_mesh_file(path, path.name)
    imp = Imported(path, "trimesh", {"materials": {}, "objects": []})
    unsupported: set = set()
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise _bad(
            path, f"not an OBJ text file: byte 0x{raw[exc.start]:02x} at line {line} is not UTF-8"
        ) from None
    specs: dict = {}
    mtllibs = frozenset(
        parts[1].strip()
        for parts in (line.split(maxsplit=1) for line in text.splitlines())
        if len(parts) == 2 and parts[0] == "mtllib"
    )
    for text_line in text.splitlines():
        parts = text_line.split(maxsplit=1)
        if len(parts) == 2 and parts[0] == "mtllib":
            mtl = (path.parent / parts[1].strip()).resolve()
            if not mtl.is_relative_to(path.parent.resolve()):
                raise _bad(path, f"mtllib {parts[1].strip()!r} lies outside the asset's folder")
            if not mtl.is_file():
                unsupported.add(f"missing mtllib {parts[1].strip()}")
                continue
            found = parse_mtl(_without_comments(mtl.read_bytes()), resolver=_Resolver(path))  # textures
            for spec in found.values():
                spec["_mtl_dir"] = mtl.parent
            specs.update(found)
    groups = _obj_groups(path, "\nvn " in "\n" + text, _for_trimesh(text), mtllibs)
    taken_o: set[str] = set()
    keys: dict = {}
    for name, faces_pos, normals_at, uvs in groups:
        positions, faces = faces_pos
        if len(faces) == 0:
            continue
        used, faces = np.unique(faces, return_inverse=True)  # this group's vertices only
        faces = faces.reshape(-1, 3)
        positions = positions[used]
        normals_at = None if normals_at is None else normals_at[used]
        uvs = None if uvs is None else uvs[used]
        if normals_at is None:
            from .meshes import smooth_normals

            normals = smooth_normals(positions, faces)
        else:
            normals = normals_at
        limits.check_mesh_triangles(len(faces), path.name, path.name)
        if name not in keys:
            key = _key(name or "default", set(imp.data["materials"]), "material")
            keys[name] = key
            spec = specs.get(name)
            if spec is None:
                imp.data["materials"][key] = {"model": "phong", "kd": [0.8, 0.8, 0.8]}
                if name:
                    unsupported.add(f"material {name} not in the MTL (grey)")
            else:
                imp.data["materials"][key] = _mtl_material(spec, unsupported)
                texture = _mtl_texture(path, spec, key, imp.images, unsupported)
                if texture is not None and uvs is None:
                    unsupported.add("map_Kd on faces without vt (rendered untextured)")
                elif texture is not None:
                    imp.data["materials"][key]["base_color_texture"] = texture
        obj_key = _key(f"{path.stem}_{name or 'default'}", taken_o, "mesh")
        imp.meshes[obj_key] = (positions, normals, faces)
        if uvs is not None and "base_color_texture" in imp.data["materials"][keys[name]]:
            # OBJ's vt has v running up the image; the scene's (glTF's) v runs down its rows
            imp.uvs[obj_key] = np.stack([uvs[:, 0], 1.0 - uvs[:, 1]], axis=1)
        imp.data["objects"].append({"shape": "mesh", "file": f"{obj_key}.ply", "material": keys[name]})
    imp.unsupported = sorted(unsupported)
    return _finish(imp, None, [])


def _for_trimesh(text: str) -> str | None:
    """The OBJ text rewritten around two trimesh (5.2) bugs, or None when neither applies.

    * A tab after the keyword (``v<TAB>1.00 0.00 -1.04``, legal OBJ) makes trimesh skip the
      line: tabs in ``v``/``vt``/``vn``/``f`` lines become spaces.
    * OBJ counts a relative index (``f -4 -3 -2 -1``) back from the vertices read *so far*;
      trimesh counts back from the end of the file, so each such face would take the file's
      last vertices: relative indices are made absolute.

    McGuire's Cornell box has both (read as is, it became eight copies of its light)."""
    if "\t" not in text and not re.search(r"^\s*f\s.*(?:\s|/)-\d", text, re.MULTILINE):
        return None
    counts = {"v": 0, "vt": 0, "vn": 0}
    kinds = ("v", "vt", "vn")
    lines = text.splitlines()
    for n, line in enumerate(lines):
        head = line.split(maxsplit=1)
        if not head or head[0] not in ("v", "vt", "vn", "f"):
            continue
        if head[0] != "f":
            counts[head[0]] += 1
            lines[n] = " ".join(line.split())
            continue
        corners = []
        for corner in line.split()[1:]:
            parts = corner.split("/")
            for k, part in enumerate(parts[:3]):
                if part.startswith("-") and part[1:].isdigit():
                    parts[k] = str(counts[kinds[k]] + 1 + int(part))
            corners.append("/".join(parts))
        lines[n] = "f " + " ".join(corners)
    return "\n".join(lines) + "\n"


def _obj_groups(path: Path, has_normals: bool, text: str | None = None, mtllibs: frozenset = frozenset()):
    """(material name, (positions, faces), normals or None, (V, 2) vt or None) per ``usemtl``
    group, via trimesh
    (``text``: the file's text to read instead, its MTL still resolved beside ``path``)."""
    import io

    import trimesh

    try:
        if text is None:
            source: dict = {"file_obj": str(path)}
        else:
            source = {"file_obj": io.BytesIO(text.encode("utf-8")), "file_type": "obj"}
        with warnings.catch_warnings():  # trimesh's texture code warns on a 1 x 1 image
            warnings.simplefilter("ignore", RuntimeWarning)
            loaded = trimesh.load(
                **source,
                resolver=_Resolver(path, mtllibs),
                force="scene",
                process=False,
                group_material=True,
                maintain_order=True,
            )
    except Exception as exc:
        raise _bad(path, f"cannot read the OBJ: {type(exc).__name__}: {exc}") from None
    out = []
    for geom_name, geom in loaded.geometry.items():
        if not isinstance(geom, trimesh.Trimesh):
            continue
        mat = getattr(getattr(geom, "visual", None), "material", None)
        name = getattr(mat, "name", None) or geom.metadata.get("name") or ""
        positions = np.asarray(geom.vertices, np.float64)
        faces = np.asarray(geom.faces, np.int64)
        normals = None
        if has_normals:  # the file's own (maintain_order keeps them per vertex)
            normals = np.asarray(geom.vertex_normals, np.float64)
        uv = getattr(geom.visual, "uv", None)  # kept where the material has a map_Kd
        if uv is not None:
            uv = np.asarray(uv, np.float64)
            if uv.shape != (len(positions), 2) or not np.isfinite(uv).all():
                raise _bad(path, f"usemtl {name}: texture coordinates (vt) malformed or not finite")
        out.append((name, (positions, faces), normals, uv))
    return out


# --- entry points ---------------------------------------------------------------------------------


#: An asset whose file, with the ``.bin`` files beside it, holds more than this many bytes is
#: read in a child process with a time and memory budget (``scenes.budget``; docs/limits.md).
CHILD_BYTES = 4 * 2**20
#: That child's time budget (``LIGHTCHECK_MESH_BUDGET_S``, as for mesh files) and address space
#: (this much plus 16 bytes per byte of the asset).
BUDGET_MEMORY = 2 * 2**30


def _asset_bytes(path: Path) -> int:
    total = path.stat().st_size
    if path.suffix.lower() == ".gltf":
        with contextlib.suppress(OSError):
            total += sum(
                e.stat().st_size
                for e in os.scandir(path.parent)
                if e.name.lower().endswith(".bin") and e.is_file()
            )
    return total


def import_asset(path, strict: bool = False) -> Imported:
    """Read the asset at ``path``; ``strict`` refuses (SceneError) what would be ignored.

    A large asset (above :data:`CHILD_BYTES`) is read in a child process with a budget, so a
    hostile one cannot hold this process deaf to Ctrl-C or take all the memory."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{path}: no such file")
    size = _asset_bytes(path)
    if size <= CHILD_BYTES:
        return _import_here(path, strict)
    from . import budget, meshcheck

    try:
        return budget.call(
            sys.modules[__name__],
            "_import_here",
            (path, strict),
            seconds=budget.env_seconds(meshcheck.BUDGET_ENV, meshcheck.BUDGET_S),
            memory=BUDGET_MEMORY + 16 * size,
            what="reading it",
            allow=(limits.active() is None, limits.outside_allowed()),
        )
    except budget.BudgetError as exc:
        raise _bad(path, str(exc)) from None


def _import_here(path: Path, strict: bool) -> Imported:
    try:
        imp = _import_gltf(path) if path.suffix.lower() in (".gltf", ".glb") else _import_obj(path)
    except SceneError:
        raise
    except (
        ValueError,
        TypeError,
        KeyError,
        IndexError,
        AttributeError,
        OverflowError,
        MemoryError,
        OSError,
    ) as exc:
        raise _bad(path, f"malformed asset: {type(exc).__name__}: {str(exc)[:120]}") from None
    if strict and imp.unsupported:
        raise _bad(path, "--strict: not supported: " + ", ".join(imp.unsupported))
    return imp


def write_meshes(imp: Imported, folder: Path) -> None:
    """Each mesh as binary ``NAME.ply`` (float32 positions and normals) in ``folder``."""
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    from . import tempfiles

    for name, (p, n, f) in imp.meshes.items():
        mesh = trimesh.Trimesh(
            vertices=np.asarray(p, np.float32),
            faces=np.asarray(f, np.int64),
            vertex_normals=np.asarray(n, np.float32),
            process=False,
        )
        uvs = imp.uvs.get(name)
        if uvs is not None:  # as u, v properties, glTF's convention as stored (Mitsuba reads them)
            mesh.vertex_attributes["u"] = np.asarray(uvs[:, 0], np.float32)
            mesh.vertex_attributes["v"] = np.asarray(uvs[:, 1], np.float32)
        data = trimesh.exchange.ply.export_ply(
            mesh, encoding="binary", vertex_normal=True, include_attributes=uvs is not None
        )
        target = folder / f"{name}.ply"
        with tempfiles.writing(target) as tmp:
            Path(tmp).write_bytes(data)
    for name, image in imp.images.items():
        with tempfiles.writing(folder / name) as tmp:
            Path(tmp).write_bytes(image)


def cached_folder(path: Path) -> Path:
    """Where an asset loaded as a scene keeps its converted meshes: one folder per content."""
    digest = hashlib.sha256()
    digest.update(IMPORT_VERSION.encode())
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(2**20), b""):
            digest.update(chunk)
    return cachedir.cache_root() / "imports" / digest.hexdigest()[:24]


#: Bump when the importer's output changes (it keys the converted meshes' cache).
IMPORT_VERSION = "3"


#: Set (to anything but "", "0", "false", "no") to refuse what an import would ignore, as
#: ``--strict`` does.
STRICT_ENV = "LIGHTCHECK_STRICT_IMPORT"
_reported: set = set()


def strict() -> bool:
    return limits.env_flag(STRICT_ENV)


def strictly(on: bool = True):
    """``with strictly(args.strict):`` refuse what imports would ignore, for the block."""
    return limits.env_flag_set(STRICT_ENV, on)


def prefix(path: Path) -> str:
    """How an asset's material keys are prefixed inside a TOML scene (``duck-Material``)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", Path(path).stem) + "-"


def converted(path) -> tuple[Imported, Path]:
    """The asset imported, and the cache folder holding its meshes as .ply (written once per
    content)."""
    path = Path(path)
    imp = import_asset(path, strict=strict())
    folder = cached_folder(path).resolve()
    if not (
        all((folder / f"{name}.ply").is_file() for name in imp.meshes)
        and all((folder / name).is_file() for name in imp.images)
    ):
        write_meshes(imp, folder)
    return imp, folder


def announce(imp: Imported, embedded: bool = False) -> None:
    """The asset's one stderr line, once per process (printed once its scene is valid).

    ``embedded``: the asset is a mesh object of a TOML scene, which brings its own camera and
    lights: the line then only lists what of the asset's meshes and materials is ignored (and
    is left out when nothing is)."""
    key = imp.source.resolve()
    if key in _reported or (embedded and not imp.unsupported):
        return
    _reported.add(key)
    if embedded:
        print(
            f"{imp.source.name}: imported with {imp.importer}; not supported (ignored): "
            + ", ".join(imp.unsupported),
            file=sys.stderr,
        )
    else:
        print(imp.summary_line(), file=sys.stderr)
