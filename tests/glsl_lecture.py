"""A test-only GLSL implementation of the lecture's three pipelines on a real rasterizer.

moderngl on a headless EGL context (Mesa llvmpipe here, a GPU's driver elsewhere). It is
written from the lecture, not from ``localmodel``: the same object-space meshes and model
matrices, normals through the inverse transpose (NumPy), a projection from the scene's
camera (vertical fov), lights and materials as uniforms, and

- flat: one normal per face (the object-space face normal through the normal matrix), lit
  once per face at its centroid in the vertex shader (every corner of the face gets it);
- Gouraud: lighting in the vertex shader, colours interpolated;
- Phong: the vertex shader passes N, x_light - P and eye - P; the fragment shader
  renormalizes N, normalizes L and V, and lights.

The lecture's equation, for the ``classic`` preset: I = clamp(Ka*Ia + sum_j spot_j C_j
(Kd max(N.L, 0) + [N.L > 0] Ks lobe)), no attenuation, a hard spot cone, no one-sided test.
Antialiasing: rendered at ``k`` times the resolution and box-filtered down (the film's box
filter over the pixel). The real GLSL renderer is the ``glsl`` package's; this file only
checks the Dr.Jit ``classic`` preset against an independent implementation.
"""

from __future__ import annotations

import math

import numpy as np

from lightcheck.scenes import geometry

MAX_LIGHTS = 4

LIGHTING = """
uniform vec3 eye;
uniform vec3 ia;
uniform vec3 ka; uniform vec3 kd; uniform vec3 ks; uniform float shininess; uniform int blinn;
uniform int n_lights;
uniform int light_type[4];      // 0 directional, 1 point, 2 spot
uniform vec3 light_vec[4];      // directional: the direction the light travels; else position
uniform vec3 light_color[4];
uniform vec3 spot_axis[4];
uniform float spot_cos_cutoff[4];

vec3 light_at(int j, vec3 p, vec3 n, vec3 l, vec3 v) {
    float nl = dot(n, l);
    vec3 c = kd * max(nl, 0.0);
    float x;
    if (blinn == 1) x = dot(n, normalize(l + v));
    else            x = dot(-l + 2.0 * nl * n, v);
    if (nl > 0.0) c += ks * pow(max(x, 0.0), shininess);
    float w = 1.0;
    if (light_type[j] == 2 && dot(-l, spot_axis[j]) <= spot_cos_cutoff[j]) w = 0.0;
    return c * light_color[j] * w;
}

vec3 to_light(int j, vec3 p) {
    return light_type[j] == 0 ? -light_vec[j] : light_vec[j] - p;
}

vec3 shade(vec3 p, vec3 n, vec3 v) {     // n, v unit; L from p
    vec3 c = ka * ia;
    for (int j = 0; j < n_lights; ++j) c += light_at(j, p, n, normalize(to_light(j, p)), v);
    return clamp(c, 0.0, 1.0);
}
"""

VERTEX = (
    """
#version 330
uniform mat4 model; uniform mat3 normal_matrix; uniform mat4 view_projection;
uniform int mode;                  // 0 flat, 1 gouraud, 2 phong
in vec3 in_position; in vec3 in_normal; in vec3 in_face_normal; in vec3 in_centroid;
out vec3 color; out vec3 n_world; out vec3 to_eye; out vec3 p_world;
"""
    + LIGHTING
    + """
void main() {
    vec3 p = (model * vec4(in_position, 1.0)).xyz;
    gl_Position = view_projection * vec4(p, 1.0);
    vec3 n = normalize(normal_matrix * in_normal);        // renormalize after the transform
    color = vec3(0.0);
    if (mode == 0) {
        vec3 c = (model * vec4(in_centroid, 1.0)).xyz;
        vec3 nf = normalize(normal_matrix * in_face_normal);
        color = shade(c, nf, normalize(eye - c));
    } else if (mode == 1) {
        color = shade(p, n, normalize(eye - p));
    }
    n_world = n; to_eye = eye - p; p_world = p;
}
"""
)

FRAGMENT = (
    """
#version 330
uniform int mode;
in vec3 color; in vec3 n_world; in vec3 to_eye; in vec3 p_world;
out vec4 frag;
"""
    + LIGHTING
    + """
void main() {
    if (mode == 2) {
        // the lecture: interpolate N, eye - P (and x_light - P, affine in P like p_world),
        // normalize per fragment
        frag = vec4(shade(p_world, normalize(n_world), normalize(to_eye)), 1.0);
    } else {
        frag = vec4(color, 1.0);
    }
}
"""
)


def look_at(eye, target, up) -> np.ndarray:
    f = np.asarray(target, np.float64) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg, aspect, near, far) -> np.ndarray:
    t = 1.0 / math.tan(math.radians(fov_y_deg) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = t / aspect, t
    m[2, 2], m[2, 3] = (far + near) / (near - far), 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def _gl(m: np.ndarray) -> bytes:
    """A row-major NumPy matrix as GLSL's column-major bytes."""
    return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()


def render(scene, shading: str, k: int = 4):
    """The scene through the lecture's ``shading`` pipeline: (image (H, W, 3), object id (H, W)).

    The object id is -1 where a pixel is not entirely covered by one object.
    """
    import moderngl

    w, h = scene.camera.resolution
    mode = {"flat": 0, "gouraud": 1, "phong": 2}[shading]
    ctx = moderngl.create_standalone_context(backend="egl")
    try:
        prog = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
        color = ctx.texture((w * k, h * k), 4, dtype="f4")
        ids = ctx.texture((w * k, h * k), 1, dtype="f4")
        depth = ctx.depth_renderbuffer((w * k, h * k))
        id_prog = ctx.program(
            vertex_shader="#version 330\nuniform mat4 model; uniform mat4 view_projection;"
            "in vec3 in_position; void main() { gl_Position = view_projection *"
            " model * vec4(in_position, 1.0); }",
            fragment_shader="#version 330\nuniform float id; out vec4 f; void main() { f = vec4(id); }",
        )
        eye = np.asarray(scene.camera.eye, np.float64)
        view = look_at(
            eye, np.asarray(scene.camera.target, np.float64), np.asarray(scene.camera.up, np.float64)
        )
        vp = perspective(scene.camera.fov, w / h, 0.01, 100.0) @ view
        prog["eye"].value = tuple(eye)
        prog["ia"].value = tuple(scene.ambient.color)
        prog["mode"].value = mode
        _set_lights(prog, scene.lights)
        ctx.enable(moderngl.DEPTH_TEST)
        results = []
        for target, program in ((color, prog), (ids, id_prog)):
            fbo = ctx.framebuffer(color_attachments=[target], depth_attachment=depth)
            fbo.use()
            fbo.clear(
                -1.0 if target is ids else 0.0,
                -1.0 if target is ids else 0.0,
                -1.0 if target is ids else 0.0,
                0.0,
                depth=1.0,
            )
            program["view_projection"].write(_gl(vp))
            for i, obj in enumerate(scene.objects):
                _draw(ctx, program, scene, i, obj, target is ids)
            raw = np.frombuffer(target.read(), np.float32).reshape(h * k, w * k, -1)[::-1]
            results.append(raw)
        image = results[0][..., :3].reshape(h, k, w, k, 3).mean(axis=(1, 3))
        id_full = results[1][..., 0].reshape(h, k, w, k)
        same = (id_full == id_full[:, :1, :, :1]).all(axis=(1, 3))
        obj_id = np.where(same, id_full[:, 0, :, 0], -1).astype(int)
        return image.astype(np.float64), obj_id
    finally:
        ctx.release()


def _set_lights(prog, lights):
    if len(lights) > MAX_LIGHTS:
        raise ValueError(f"the test shader takes at most {MAX_LIGHTS} lights")
    types, vecs, colors, axes, cuts = [], [], [], [], []
    for light in lights:
        kind = {"directional": 0, "point": 1, "area": 1, "spot": 2}[light.type]
        types.append(kind)
        if kind == 0:
            d = np.asarray(light.direction, np.float64)
            vecs.append(tuple(d / np.linalg.norm(d)))
        else:
            vecs.append(tuple(light.position))
        colors.append(tuple(light.color))
        if kind == 2:
            a = np.subtract(light.target, light.position)
            axes.append(tuple(a / np.linalg.norm(a)))
            cuts.append(math.cos(math.radians(light.cutoff)))
        else:
            axes.append((0.0, 0.0, 1.0))
            cuts.append(-2.0)
    pad = MAX_LIGHTS - len(lights)
    prog["n_lights"].value = len(lights)
    prog["light_type"].value = types + [0] * pad
    prog["light_vec"].value = vecs + [(0.0, 0.0, 1.0)] * pad
    prog["light_color"].value = colors + [(0.0, 0.0, 0.0)] * pad
    prog["spot_axis"].value = axes + [(0.0, 0.0, 1.0)] * pad
    prog["spot_cos_cutoff"].value = cuts + [-2.0] * pad


def _draw(ctx, prog, scene, index, obj, ids_only):
    mesh = geometry.object_mesh(obj)
    m = geometry.model_matrix(obj)
    faces = mesh.faces.astype(np.int64)
    p = mesh.positions.astype(np.float64)
    corners = p[faces]  # (F, 3, 3)
    face_n = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    face_n /= np.maximum(np.linalg.norm(face_n, axis=1, keepdims=True), 1e-30)
    centroid = corners.mean(axis=1)
    data = np.concatenate(
        [
            corners.reshape(-1, 3),
            mesh.normals.astype(np.float64)[faces].reshape(-1, 3),
            np.repeat(face_n, 3, axis=0),
            np.repeat(centroid, 3, axis=0),
        ],
        axis=1,
    ).astype(np.float32)
    prog["model"].write(_gl(m))
    if ids_only:
        prog["id"].value = float(index)
        vbo = ctx.buffer(np.ascontiguousarray(data[:, :3]).tobytes())
        vao = ctx.vertex_array(prog, [(vbo, "3f", "in_position")])
    else:
        prog["normal_matrix"].write(_gl(np.linalg.inv(m[:3, :3]).T))
        mat = scene.material_of(obj)
        prog["ka"].value = tuple(mat.ambient_reflectance)
        prog["kd"].value = tuple(mat.kd)
        prog["ks"].value = tuple(mat.ks)
        prog["shininess"].value = float(mat.shininess)
        prog["blinn"].value = int(mat.model == "blinn-phong")
        vbo = ctx.buffer(data.tobytes())
        vao = ctx.vertex_array(
            prog, [(vbo, "3f 3f 3f 3f", "in_position", "in_normal", "in_face_normal", "in_centroid")]
        )
    vao.render()
    vao.release()
    vbo.release()
