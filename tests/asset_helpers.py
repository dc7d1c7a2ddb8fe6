"""glTF documents the tests write themselves: hand-written JSON around numpy buffers.

``Doc`` collects buffer views and accessors into one buffer, then saves it as
``.gltf`` with a data URI, ``.gltf`` with an external ``.bin``, or ``.glb``
(through pygltflib, the importer's own library, so the container is right).
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np

COMPONENT = {
    np.dtype(np.int8): 5120,
    np.dtype(np.uint8): 5121,
    np.dtype(np.int16): 5122,
    np.dtype(np.uint16): 5123,
    np.dtype(np.uint32): 5125,
    np.dtype(np.float32): 5126,
}
TYPE = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}


class Doc:
    def __init__(self):
        self.blob = bytearray()
        self.json = {
            "asset": {"version": "2.0"},
            "buffers": [],
            "bufferViews": [],
            "accessors": [],
            "meshes": [],
            "nodes": [],
            "scenes": [{"nodes": []}],
            "scene": 0,
        }

    def _align(self):
        while len(self.blob) % 4:
            self.blob.append(0)

    def view(self, data: bytes, stride: int | None = None) -> int:
        self._align()
        view = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if stride:
            view["byteStride"] = stride
        self.blob += data
        self.json["bufferViews"].append(view)
        return len(self.json["bufferViews"]) - 1

    def accessor(self, array, normalized=False, view=None, offset=0, count=None) -> int:
        array = np.asarray(array)
        width = 1 if array.ndim == 1 else array.shape[1]
        if view is None:
            view = self.view(np.ascontiguousarray(array).tobytes())
        acc = {
            "bufferView": view,
            "componentType": COMPONENT[array.dtype],
            "type": TYPE[width],
            "count": int(len(array) if count is None else count),
        }
        if offset:
            acc["byteOffset"] = offset
        if normalized:
            acc["normalized"] = True
        if array.dtype == np.float32 and width == 3 and array.ndim == 2:
            acc["min"] = array.min(axis=0).tolist()
            acc["max"] = array.max(axis=0).tolist()
        self.json["accessors"].append(acc)
        return len(self.json["accessors"]) - 1

    def interleaved(self, positions, normals, pad: int = 0) -> tuple[int, int]:
        """POSITION and NORMAL in one view, stride 24 + pad bytes."""
        p, n = np.asarray(positions, np.float32), np.asarray(normals, np.float32)
        stride = 24 + pad
        rows = np.zeros((len(p), stride), np.uint8)
        rows[:, :12] = p.view(np.uint8).reshape(len(p), 12)
        rows[:, 12:24] = n.view(np.uint8).reshape(len(p), 12)
        view = self.view(rows.tobytes(), stride=stride)
        pa = self.accessor(p, view=view)
        na = self.accessor(n, view=view, offset=12)
        return pa, na

    def mesh(self, attributes: dict, indices=None, material=None, mode=None, name=None) -> int:
        prim = {"attributes": attributes}
        if indices is not None:
            prim["indices"] = indices
        if material is not None:
            prim["material"] = material
        if mode is not None:
            prim["mode"] = mode
        mesh = {"primitives": [prim]}
        if name:
            mesh["name"] = name
        self.json["meshes"].append(mesh)
        return len(self.json["meshes"]) - 1

    def node(self, root=True, **fields) -> int:
        self.json["nodes"].append(fields)
        index = len(self.json["nodes"]) - 1
        if root:
            self.json["scenes"][0]["nodes"].append(index)
        return index

    def save(self, path, how: str = "data") -> Path:
        """``how``: "data" (a data URI), "bin" (an external .bin beside it) or "glb"."""
        path = Path(path)
        self._align()
        doc = json.loads(json.dumps(self.json))
        doc["buffers"] = [{"byteLength": len(self.blob)}]
        if how == "data":
            doc["buffers"][0]["uri"] = (
                "data:application/octet-stream;base64," + base64.b64encode(bytes(self.blob)).decode()
            )
        elif how == "bin":
            (path.parent / f"{path.stem}.bin").write_bytes(bytes(self.blob))
            doc["buffers"][0]["uri"] = f"{path.stem}.bin"
        if how == "glb":
            import pygltflib

            gltf = pygltflib.GLTF2().from_dict(doc)
            gltf.set_binary_blob(bytes(self.blob))
            gltf.save_binary(str(path))
        else:
            path.write_text(json.dumps(doc))
        return path


def cube_arrays():
    """A unit cube centred at 0 with per-face vertices (24), outward normals, CCW faces."""
    import trimesh

    box = trimesh.creation.box()
    tri = box.vertices[box.faces].reshape(-1, 3)
    faces = np.arange(len(tri)).reshape(-1, 3)
    normals = np.repeat(box.face_normals, 3, axis=0)
    return tri.astype(np.float32), normals.astype(np.float32), faces


def triangle():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    n = np.array([[0, 0, 1]] * 3, np.float32)
    return p, n, np.array([[0, 1, 2]])


def textured_quad(
    path,
    png: bytes,
    *,
    material: dict,
    slot: str,
    lights: list[tuple[dict, dict]],
    repeat: float = 1.0,
    how: str = "data",
) -> Path:
    """A quad facing +z (x, y in [-1, 1]) with TEXCOORD_0 over [0, ``repeat``] (v = 0 at the
    top), its one ``material`` with the image ``png`` as ``pbrMetallicRoughness[slot]``, the
    image "view" (a bufferView: saved as ``.glb``), "data" (a data URI) or "file" (``albedo.png``
    beside ``path``); ``lights``: (KHR_lights_punctual light, its node's fields) each; the
    camera 2.6 in front of the quad, yfov 0.9. Saved as ``path`` (with ``.glb`` for "view")."""
    doc = Doc()
    p = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    n = np.array([[0, 0, 1]] * 4, np.float32)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32) * np.float32(repeat)
    attrs = {"POSITION": doc.accessor(p), "NORMAL": doc.accessor(n), "TEXCOORD_0": doc.accessor(uv)}
    ia = doc.accessor(np.array([0, 1, 2, 0, 2, 3], np.uint16))
    if how == "view":
        image: dict = {"bufferView": doc.view(png), "mimeType": "image/png"}
    elif how == "data":
        image = {"uri": "data:image/png;base64," + base64.b64encode(png).decode()}
    else:
        (Path(path).parent / "albedo.png").write_bytes(png)
        image = {"uri": "albedo.png"}
    doc.json["images"] = [image]
    doc.json["textures"] = [{"source": 0}]
    material = json.loads(json.dumps(material))
    material["pbrMetallicRoughness"][slot] = {"index": 0}
    doc.json["materials"] = [material]
    doc.mesh(attrs, indices=ia, material=0)
    doc.node(mesh=0)
    doc.json["extensions"] = {"KHR_lights_punctual": {"lights": [light for light, _ in lights]}}
    for index, (_, node) in enumerate(lights):
        doc.node(**node, extensions={"KHR_lights_punctual": {"light": index}})
    doc.json["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.01}}]
    doc.node(camera=0, translation=[0.0, 0.0, 2.6])
    path = Path(path)
    return doc.save(path.with_suffix(".glb") if how == "view" else path, "glb" if how == "view" else "data")
