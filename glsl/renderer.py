"""Rendering a scene with GLSL shaders on OpenGL: ``Renderer(scene).render()``.

Per frame:

1. for each of t x t sub-pixel passes, draw every object (depth test on) into a float32
   framebuffer q times the image's resolution, its projection shifted by the pass's
   sub-pixel offset;
2. box-filter each pass down (every output pixel the mean of its q x q block) and add it,
   weighted 1/t^2, to a float32 accumulator of the image's size.

The pixel is then the mean of a k x k grid of samples, k = q t >= sqrt(spp): the same
box-filtered coverage Mitsuba's box filter converges to. q is as large as the memory cap
allows (q^2 W H <= MAX_SUPERSAMPLED_PIXELS), t = ceil(k / q) (t = 1 in most scenes).
Float32 targets keep HDR values unclipped.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from lightcheck.scenes import geometry
from lightcheck.scenes.errors import SceneError

from . import camera, interface, program
from .config import GlslConfig, from_scene
from .context import context
from .interface import ShaderFiles

#: The supersampled framebuffer holds at most this many pixels (RGBA32F: 16 bytes each).
MAX_SUPERSAMPLED_PIXELS = 4096 * 4096
BUILTIN = {  # shading -> (vertex, geometry, fragment) files in shaders/
    "flat": ("flat.vert", "flat.geom", "flat.frag"),
    "gouraud": ("gouraud.vert", None, "gouraud.frag"),
    "phong": ("phong.vert", None, "phong.frag"),
}


def supersampling(spp: int, width: int, height: int) -> tuple[int, int]:
    """(q, t): framebuffer factor q and passes t per axis, with (q t)^2 >= spp."""
    k = max(1, math.ceil(math.sqrt(spp) - 1e-9))
    q = max(1, min(k, math.isqrt(MAX_SUPERSAMPLED_PIXELS // (width * height))))
    return q, math.ceil(k / q)


def shader_files(shaders, scene) -> ShaderFiles | None:
    """The user's shader files: the ``shaders`` argument, else the scene's ``[glsl]`` table."""
    if shaders is None:
        if getattr(scene, "glsl", None) is None:
            return None
        return ShaderFiles(Path(scene.glsl.vertex), Path(scene.glsl.fragment))
    if isinstance(shaders, ShaderFiles):
        return shaders
    if isinstance(shaders, dict):
        return ShaderFiles(Path(shaders["vertex"]), Path(shaders["fragment"]))
    vertex, fragment = shaders
    return ShaderFiles(Path(vertex), Path(fragment))


class Renderer:
    """A scene set up for OpenGL: buffers uploaded, programs linked, framebuffers made.

    ``render()`` draws one frame and returns linear float32 RGB (H, W, 3), row 0 at the
    top (as the local model and Mitsuba). Construction is set-up, not part of a frame.
    ``shaders``: the user's (vertex, fragment) files (default: the scene's ``[glsl]``,
    else the built-in flat / Gouraud / Phong shaders per object).
    """

    def __init__(self, scene, *, shaders=None, config: GlslConfig | None = None):
        import moderngl

        for key, material in scene.materials.items():  # not sampled here yet (docs/glsl.md)
            tex_key = geometry.texture_key(material)
            if tex_key is not None and any(o.material == key for o in scene.objects):
                raise SceneError(
                    f"{scene._source or 'scene'}: materials.{key}.{tex_key}: "
                    "the GLSL renderer does not sample textures yet (the local model "
                    "and the reference do)"
                )
        self.scene = scene
        self.config = config or from_scene(scene)
        self.spp = self.config.spp or scene.camera.spp
        self.width, self.height = scene.camera.resolution
        self.q, self.t = supersampling(self.spp, self.width, self.height)
        self.ctx = ctx = context()
        self.files = shader_files(shaders, scene)

        self.shadings = [obj.shading or self.config.shading for obj in scene.objects]
        self.programs = self._programs()
        self.objects = [self._upload(i, obj) for i, obj in enumerate(scene.objects)]

        world = np.concatenate(
            [
                geometry.transform_points(geometry.object_mesh(o).positions, geometry.model_matrix(o))
                for o in scene.objects
            ]
        )
        cam = scene.camera
        self.view = camera.look_at(cam.eye, cam.target, cam.up)
        self.near, self.far = camera.clip_planes(cam.eye, world)
        self.projection = camera.perspective(cam.fov, self.width / self.height, self.near, self.far)
        frame = {
            "view": self.view,
            "eye": cam.eye,
            "ambient_color": scene.ambient.color,
            **interface.light_values(scene),
        }
        for prog in set(self.programs.values()):
            interface.write(prog, frame)

        size = (self.width * self.q, self.height * self.q)
        self.supersampled = ctx.texture(size, 4, dtype="f4")
        self.supersampled.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.depth = ctx.depth_renderbuffer(size)
        self.scene_fbo = ctx.framebuffer([self.supersampled], self.depth)
        self.accumulator = ctx.renderbuffer((self.width, self.height), 4, dtype="f4")
        self.image_fbo = ctx.framebuffer([self.accumulator])
        self.box_filter = self._builtin(("box_filter.vert", None, "box_filter.frag"))
        self.box_filter_vao = ctx.vertex_array(self.box_filter, [])
        self.box_filter["supersampled"] = 0
        self.box_filter["factor"] = self.q
        self.box_filter["weight"] = 1.0 / (self.q * self.q * self.t * self.t)

    # -- set-up ---------------------------------------------------------------------------

    def _builtin(self, names, defines=None):
        vert, geom, frag = (
            None if n is None else program.assemble(program.BUILTIN_DIR / n, defines) for n in names
        )
        return program.link(self.ctx, vert, frag, geom)

    def _max_lights(self) -> int:
        counts = [len(v) for v in interface.light_arrays(self.scene).values()]
        return max([1, *counts])

    def _programs(self) -> dict:
        """shading (or "user") -> linked program."""
        if self.files is not None:
            vert, frag = program.assemble(self.files.vertex), program.assemble(self.files.fragment)
            program.trial_link(vert, frag)  # a runaway driver is stopped there, not here
            prog = program.link(self.ctx, vert, frag)
            interface.check_program(prog, self.files, self.scene)
            return {"user": prog}
        defines = {**self.config.defines(), "MAX_LIGHTS": self._max_lights()}
        return {s: self._builtin(BUILTIN[s], defines) for s in sorted(set(self.shadings))}

    def _program_of(self, index: int):
        return self.programs["user" if self.files is not None else self.shadings[index]]

    def _upload(self, index: int, obj) -> dict:
        mesh = geometry.object_mesh(obj)
        buffers = {
            "position": self.ctx.buffer(np.ascontiguousarray(mesh.positions, "f4")),
            "normal": self.ctx.buffer(np.ascontiguousarray(mesh.normals, "f4")),
        }
        faces = self.ctx.buffer(np.ascontiguousarray(mesh.faces, "u4"))
        prog = self._program_of(index)
        vao = self._vertex_array(prog, buffers, faces)
        return {
            "values": interface.object_values(self.scene, obj, self.config.microfacet),
            "buffers": buffers,
            "faces": faces,
            "vao": vao,
            "program": prog,
        }

    def _vertex_array(self, prog, buffers, faces):
        present = set(prog)
        content = [(buffers[name], "3f", name) for name in interface.ATTRIBUTES if name in present]
        return self.ctx.vertex_array(prog, content, index_buffer=faces, index_element_size=4)

    # -- one frame ------------------------------------------------------------------------

    def _offsets(self):
        """Sub-pixel shifts (in output pixels) of the t x t passes."""
        k = self.q * self.t
        steps = [(a + 0.5) / k - 0.5 / self.q for a in range(self.t)]
        return [(dx, dy) for dy in steps for dx in steps]

    def _draw_objects(self, projection):
        import moderngl

        ctx = self.ctx
        self.scene_fbo.use()
        self.scene_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
        ctx.enable(moderngl.DEPTH_TEST)
        for prog in set(self.programs.values()):
            interface.write(prog, {"projection": projection})
        for item in self.objects:
            interface.write(item["program"], item["values"])
            item["vao"].render(moderngl.TRIANGLES)

    def draw(self) -> None:
        """Draw one frame into the accumulator (returns at once; ``ctx.finish()`` waits)."""
        import moderngl

        ctx = self.ctx
        self.image_fbo.use()
        self.image_fbo.clear(0.0, 0.0, 0.0, 0.0)
        for dx, dy in self._offsets():
            shift = camera.subpixel_shift(dx, dy, self.width, self.height)
            self._draw_objects(shift @ self.projection)
            self.image_fbo.use()
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE
            self.supersampled.use(location=0)
            self.box_filter_vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.disable(moderngl.BLEND)

    def frame(self) -> None:
        """Draw one frame and wait for it (``ctx.finish()``): what a timing measures."""
        self.draw()
        self.ctx.finish()

    def render(self) -> np.ndarray:
        self.draw()
        data = self.image_fbo.read(components=4, dtype="f4")
        image = np.frombuffer(data, np.float32).reshape(self.height, self.width, 4)
        return np.ascontiguousarray(image[::-1, :, :3])

    # -- edges ----------------------------------------------------------------------------

    def object_ids(self) -> np.ndarray:
        """(qH, qW) int: 1 + the object index at each supersample, 0 for the background."""
        import moderngl

        if not hasattr(self, "_ids"):
            self._ids = self._builtin(("phong.vert", None, "ids.frag"))
            self._ids_vaos = [self._vertex_array(self._ids, o["buffers"], o["faces"]) for o in self.objects]
        self.scene_fbo.use()
        self.scene_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.ctx.enable(moderngl.DEPTH_TEST)
        interface.write(self._ids, {"projection": self.projection, "view": self.view})
        for index, (item, vao) in enumerate(zip(self.objects, self._ids_vaos)):
            interface.write(self._ids, {"model": item["values"]["model"]})
            self._ids["object_id"] = float(index + 1)
            vao.render(moderngl.TRIANGLES)
        data = self.scene_fbo.read(components=4, dtype="f4")
        ids = np.frombuffer(data, np.float32).reshape(self.height * self.q, self.width * self.q, 4)
        return np.rint(ids[::-1, :, 0]).astype(np.int32)

    def silhouette_band(self) -> np.ndarray:
        """(H, W) bool: pixels whose 3x3 neighbourhood sees more than one object (or an
        object and the background) in any supersample: silhouettes and occlusion edges."""
        return silhouette_band(self.object_ids(), self.q)

    def interior(self) -> tuple[np.ndarray, np.ndarray]:
        """(interior, band): covered pixels away from the silhouette band, and the band."""
        ids = self.object_ids()
        band = silhouette_band(ids, self.q)
        h, w = self.height, self.width
        covered = ids.reshape(h, self.q, w, self.q).min(axis=(1, 3)) > 0
        return covered & ~band, band

    def describe(self) -> dict:
        info = self.ctx.info
        return {
            "gl_renderer": info.get("GL_RENDERER"),
            "gl_version": info.get("GL_VERSION"),
            "supersampling": self.q,
            "passes": self.t * self.t,
            "shaders": str(self.files) if self.files else "built-in",
        }


def silhouette_band(ids: np.ndarray, q: int) -> np.ndarray:
    """Pixels (blocks of q x q ids) whose 3x3 neighbourhood of blocks holds more than one id."""
    h, w = ids.shape[0] // q, ids.shape[1] // q
    blocks = ids[: h * q, : w * q].reshape(h, q, w, q)
    lo = np.pad(blocks.min(axis=(1, 3)), 1, mode="edge")
    hi = np.pad(blocks.max(axis=(1, 3)), 1, mode="edge")
    window = [
        (slice(1 + dy, 1 + dy + h), slice(1 + dx, 1 + dx + w)) for dy in (-1, 0, 1) for dx in (-1, 0, 1)
    ]
    nlo = np.min([lo[s] for s in window], axis=0)
    nhi = np.max([hi[s] for s in window], axis=0)
    return nlo != nhi


def render(scene, *, shaders=None, config: GlslConfig | None = None) -> np.ndarray:
    """Render ``scene`` with GLSL; linear float32 RGB (H, W, 3)."""
    return Renderer(scene, shaders=shaders, config=config).render()


def check_shaders(scene, *, shaders=None) -> bool:
    """Compile and link the scene's ``[glsl]`` shaders (or ``shaders``) and hold them to the
    interface, without rendering (``lightcheck check``). Raises :class:`ShaderError` (one line,
    ``file:line: reason``) or ``GlslSetupError`` (no OpenGL); False if there are none to check."""
    files = shader_files(shaders, scene)
    if files is None:
        return False
    ctx = context()
    prog = program.link(ctx, program.assemble(files.vertex), program.assemble(files.fragment))
    try:
        interface.check_program(prog, files, scene)
    finally:
        prog.release()
    return True
