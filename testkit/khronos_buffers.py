"""The binary buffer of Khronos' DirectionalLight sample, rebuilt from its published JSON.

The stored copies of KhronosGroup/glTF-Sample-Assets hold text only, so
``Models/DirectionalLight/glTF/DirectionalLight.gltf`` (tests/fixtures/khronos, unchanged) comes
without its 450 528-byte ``DirectionalLight.bin``. This writes one that fills the JSON's
accessors exactly as declared: each of the three spheres' POSITION and NORMAL (5374 float VEC3),
the one u16 index list they share (31 800), at the byte offsets and lengths of the seven buffer
views. The sphere is our own: a UV sphere (poles on +-Y, 100 segments, 54 rings: 5302 vertices,
10 600 triangles, counter-clockwise seen from outside), each half axis scaled to the accessors'
``min``/``max`` (they differ in the fifth digit: 0.0723142 to 0.0723479), normals radial; the 72
vertices the indices never reach are copies of the north pole. Not the author's tessellation.

    python -m testkit.khronos_buffers tests/fixtures/khronos/DirectionalLight.gltf

writes ``DirectionalLight.bin`` beside it (the tests write it into their own temporary folder;
it is not committed, tests/fixtures/khronos/README.md).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

SEGMENTS = 100  # around the Y axis
RINGS = 54  # pole to pole: 53 rings of vertices between the poles, one of them the equator


def uv_sphere(segments: int = SEGMENTS, rings: int = RINGS) -> tuple[np.ndarray, np.ndarray]:
    """Unit positions (north pole, the rings from north to south, south pole) and the triangles,
    counter-clockwise seen from outside."""
    theta = np.pi * np.arange(1, rings) / rings
    phi = 2 * np.pi * np.arange(segments) / segments
    ring = np.stack(
        [
            np.sin(theta)[:, None] * np.cos(phi)[None, :],
            np.broadcast_to(np.cos(theta)[:, None], (rings - 1, segments)),
            np.sin(theta)[:, None] * np.sin(phi)[None, :],
        ],
        axis=-1,
    ).reshape(-1, 3)
    positions = np.concatenate([[[0.0, 1.0, 0.0]], ring, [[0.0, -1.0, 0.0]]])
    south = len(positions) - 1
    j = np.arange(segments)
    k = (j + 1) % segments
    tris = [np.stack([np.zeros_like(j), 1 + k, 1 + j], axis=1)]  # the north cap
    for r in range(rings - 2):  # the bands between ring r and ring r + 1
        a, b = 1 + r * segments, 1 + (r + 1) * segments
        tris.append(np.stack([a + j, a + k, b + j], axis=1))
        tris.append(np.stack([a + k, b + k, b + j], axis=1))
    last = 1 + (rings - 2) * segments
    tris.append(np.stack([np.full_like(j, south), last + j, last + k], axis=1))  # the south cap
    return positions, np.concatenate(tris)


def _check_outward(positions: np.ndarray, faces: np.ndarray) -> None:
    p = positions[faces]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    if not (np.einsum("ij,ij->i", normal, p.mean(axis=1)) > 0).all():
        raise AssertionError("the sphere's triangles do not all face outwards")


def _scaled(unit: np.ndarray, low: list[float], high: list[float]) -> np.ndarray:
    """Each half axis scaled to its bound, so that the float32 min/max are the accessor's."""
    scale = np.where(unit > 0, np.asarray(high, dtype=np.float64), -np.asarray(low, dtype=np.float64))
    out = (unit * scale).astype(np.float32)
    if not (
        np.array_equal(out.min(axis=0), np.float32(low)) and np.array_equal(out.max(axis=0), np.float32(high))
    ):
        raise AssertionError("the positions' min/max are not the accessor's")
    return out


def directional_light_bin(gltf: Path) -> bytes:
    """The buffer for DirectionalLight.gltf, read from the file's own accessors and views."""
    doc = json.loads(Path(gltf).read_text())
    (buffer,) = doc["buffers"]
    unit, faces = uv_sphere()
    _check_outward(unit, faces)
    blob = bytearray(buffer["byteLength"])
    for mesh in doc["meshes"]:
        (prim,) = mesh["primitives"]
        for semantic, index in [*prim["attributes"].items(), ("indices", prim["indices"])]:
            accessor = doc["accessors"][index]
            count = accessor["count"]
            if semantic == "indices":
                if accessor["componentType"] != 5123 or count != faces.size:
                    raise AssertionError(f"accessor {index}: not {faces.size} u16 indices")
                data = faces.astype(np.uint16).tobytes()
            else:
                if accessor["componentType"] != 5126 or accessor["type"] != "VEC3" or count < len(unit):
                    raise AssertionError(f"accessor {index}: not a float VEC3 of >= {len(unit)}")
                padded = np.concatenate([unit, np.repeat(unit[:1], count - len(unit), axis=0)])
                if semantic == "POSITION":
                    values = _scaled(padded, accessor["min"], accessor["max"])
                elif semantic == "NORMAL":
                    values = (padded / np.linalg.norm(padded, axis=1, keepdims=True)).astype(np.float32)
                else:
                    raise AssertionError(f"accessor {index}: {semantic} is not rebuilt")
                data = values.astype("<f4").tobytes()
            view = doc["bufferViews"][accessor["bufferView"]]
            start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
            if view["byteLength"] != len(data) or start + len(data) > len(blob):
                raise AssertionError(f"accessor {index}: {len(data)} bytes do not fill its view")
            blob[start : start + len(data)] = data
    return bytes(blob)


def main(argv: list[str]) -> int:
    (gltf,) = (Path(a) for a in argv)
    doc = json.loads(gltf.read_text())
    out = gltf.with_name(doc["buffers"][0]["uri"])
    out.write_bytes(directional_light_bin(gltf))
    print(f"wrote {out} ({out.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
