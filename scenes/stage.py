"""The stage both renderers stand on: camera, film, sampler and world-space meshes.

``reference`` adds emitters, BSDFs and its integrator to it; ``localmodel``
adds its own integrator and uses the meshes only for visibility. Both then
share pixel sample positions and silhouettes exactly.
"""

from __future__ import annotations

import numpy as np

from . import geometry
from .schema import Scene


def object_key(index: int) -> str:
    """Dictionary key of object ``index`` (zero-padded: Mitsuba sorts shapes by key)."""
    return f"obj_{index:04d}"


def sensor_dict(scene: Scene, spp: int | None = None, seed: int = 0, sampler: str = "independent") -> dict:
    """A ``perspective`` sensor (vertical fov), ``hdrfilm`` with a box filter, and a sampler.

    Both renderers use the ``independent`` sampler with the same seed, so
    their pixel sample positions are identical; a Monte Carlo reference may
    ask for a low-discrepancy one (``multijitter``) to converge faster.
    """
    import mitsuba as mi

    cam = scene.camera
    width, height = cam.resolution
    return {
        "type": "perspective",
        "fov": cam.fov,
        "fov_axis": "y",
        "near_clip": 1e-3,
        "far_clip": 1e7,
        "to_world": mi.ScalarTransform4f().look_at(
            origin=list(cam.eye), target=list(cam.target), up=list(cam.up)
        ),
        "film": {
            "type": "hdrfilm",
            "width": width,
            "height": height,
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
            "component_format": "float32",
        },
        "sampler": {"type": sampler, "sample_count": spp or cam.spp, "seed": seed},
    }


def world_mesh(scene: Scene, index: int, bsdf=None):
    """Object ``index`` as a Mitsuba mesh in world space: positions M p, unit normals N n."""
    import mitsuba as mi

    obj = scene.objects[index]
    data = geometry.object_mesh(obj)
    m = geometry.model_matrix(obj)
    positions = geometry.transform_points(data.positions, m).astype(np.float32)
    normals = geometry.transform_normals(data.normals, m).astype(np.float32)
    uvs = geometry.object_texcoords(scene, index)  # only for a textured material
    props = mi.Properties()
    if bsdf is not None:
        props["bsdf"] = bsdf
    mesh = mi.Mesh(
        object_key(index),
        len(positions),
        len(data.faces),
        props=props,
        has_vertex_normals=True,
        has_vertex_texcoords=uvs is not None,
    )
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(positions.ravel())
    params["vertex_normals"] = mi.Float(normals.ravel())
    if uvs is not None:
        params["vertex_texcoords"] = mi.Float(uvs.astype(np.float32).ravel())
    params["faces"] = mi.UInt32(data.faces.astype(np.uint32).ravel())
    params.update()
    return mesh


def scene_dict(
    scene: Scene,
    spp: int | None = None,
    bsdfs: list | None = None,
    extra: dict | None = None,
    sampler: str = "independent",
) -> dict:
    """The stage as a ``mi.load_dict`` dictionary; ``extra`` adds emitters and an integrator."""
    d = {"type": "scene", "sensor": sensor_dict(scene, spp, sampler=sampler)}
    for i in range(len(scene.objects)):
        d[object_key(i)] = world_mesh(scene, i, None if bsdfs is None else bsdfs[i])
    d.update(extra or {})
    return d


def load(
    scene: Scene,
    spp: int | None = None,
    bsdfs: list | None = None,
    extra: dict | None = None,
    sampler: str = "independent",
):
    """The stage as a ``mi.Scene``."""
    import mitsuba as mi

    return mi.load_dict(scene_dict(scene, spp, bsdfs, extra, sampler))


#: Covered pixels are found with this many samples per pixel, on a regular
#: ``COVERAGE_GRID x COVERAGE_GRID`` grid at the centres of the pixel's cells
#: (Mitsuba's ``stratified`` sampler without jitter), as 16x MSAA coverage.
COVERAGE_GRID = 4


def covered_mask(scene: Scene, stage=None) -> np.ndarray:
    """``(H, W)`` bool: the pixels where the camera sees geometry (the *covered* pixels).

    A pixel is covered when at least one of the ``4 x 4`` points of a regular
    grid inside it (the centres of its 16 cells, :data:`COVERAGE_GRID`) hits a
    surface of the stage; found with Mitsuba's ``aov`` integrator (``depth``,
    box filter: a pixel's mean depth is > 0 exactly when one of its samples
    hit). *Partial coverage:* an edge pixel counts as covered as soon as one
    grid point lands on the object, about 1/16 of its area or more; a thinner
    sliver can fall between the points and count as background (both
    renderers' values there are at most that sliver's light). The mask is a
    property of the stage alone, so it is the same for the local model and
    the reference (their cameras and meshes are the stage's), and it does not
    depend on any seed. ``stage``: an already loaded stage of ``scene`` (its
    meshes are used; the sensor is this function's own).
    """
    import mitsuba as mi

    stage = stage if stage is not None else load(scene)
    spp = COVERAGE_GRID * COVERAGE_GRID
    sensor = sensor_dict(scene, spp=spp, sampler="stratified")
    sensor["sampler"]["jitter"] = False
    aov = mi.load_dict({"type": "aov", "aovs": "dd.y:depth"})
    depth = np.array(mi.render(stage, integrator=aov, sensor=mi.load_dict(sensor), spp=spp, seed=0))
    return depth[..., 0] > 0
