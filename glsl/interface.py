"""The uniform interface every shader program sees (docs/glsl.md), and the rules it is held to.

Per frame: ``view``, ``projection``, ``eye``, ``ambient_color`` and the lights, one array
per light type with a count (an ``area`` light is a point light at its centre, as in the
local model). Per object: ``model``, ``normal_matrix`` and the ``material_*`` uniforms.
Attributes: ``position`` and ``normal`` (object space). Output: one ``vec3`` or ``vec4``
(linear RGB; alpha is ignored).

The rules (checked when a program is linked, each failure one line):

1. every active uniform is one of the interface's, with the interface's type;
2. every active attribute is ``position`` or ``normal``, and ``position`` is used;
3. ``model``, ``view`` and ``projection`` are used (else the geometry cannot be placed);
4. for each light type the scene has, the shader reads that type's light uniforms, and
   its arrays hold at least the scene's number of those lights;
5. the fragment shader declares exactly one ``out vec3`` or ``out vec4`` (checked in its
   source, comments removed).

A uniform the shader declares but does not use is fine (the driver drops it).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lightcheck.scenes import geometry

from .program import ShaderError, read_shader

# OpenGL type enums (moderngl's ``Uniform.gl_type``)
INT, FLOAT, VEC3, MAT3, MAT4 = 0x1404, 0x1406, 0x8B51, 0x8B5B, 0x8B5C
_TYPE_NAMES = {INT: "int", FLOAT: "float", VEC3: "vec3", MAT3: "mat3", MAT4: "mat4"}

FRAME_UNIFORMS = {"view": MAT4, "projection": MAT4, "eye": VEC3, "ambient_color": VEC3}
OBJECT_UNIFORMS = {
    "model": MAT4,
    "normal_matrix": MAT3,
    "material_ka": VEC3,
    "material_kd": VEC3,
    "material_ks": VEC3,
    "material_shininess": FLOAT,
    "material_model": INT,
    "material_base_color": VEC3,
    "material_metallic": FLOAT,
    "material_alpha": FLOAT,
    "material_f0d": FLOAT,
}
LIGHT_UNIFORMS = {
    "directional": {"direction": VEC3, "color": VEC3},
    "point": {"position": VEC3, "color": VEC3},
    "spot": {"position": VEC3, "direction": VEC3, "cutoff": FLOAT, "beam": FLOAT, "color": VEC3},
}
ATTRIBUTES = ("position", "normal")
PLACEMENT = ("model", "view", "projection")


def light_uniforms() -> dict[str, int]:
    out = {}
    for kind, fields in LIGHT_UNIFORMS.items():
        out[f"{kind}_light_count"] = INT
        out.update({f"{kind}_light_{name}": t for name, t in fields.items()})
    return out


INTERFACE = {**FRAME_UNIFORMS, **OBJECT_UNIFORMS, **light_uniforms()}


# --- values -------------------------------------------------------------------------------


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def light_arrays(scene) -> dict[str, list]:
    """Per light type, the list of each light's fields (world space; angles in radians)."""
    arrays = {kind: [] for kind in LIGHT_UNIFORMS}
    for light in scene.lights:
        if light.type == "directional":
            arrays["directional"].append({"direction": _unit(light.direction), "color": light.color})
        elif light.type in ("point", "area"):  # area: a point at its centre
            arrays["point"].append({"position": light.position, "color": light.color})
        else:
            axis = _unit(np.subtract(light.target, light.position))
            arrays["spot"].append(
                {
                    "position": light.position,
                    "direction": axis,
                    "cutoff": math.radians(light.cutoff),
                    "beam": math.radians(light.beam_width),
                    "color": light.color,
                }
            )
    return arrays


def inverse_transpose(m: np.ndarray) -> np.ndarray:
    """(A^T)^-1 of the 3x3 part A of ``m`` in float64; for a singular A, sign(det) * cof(A)
    (the same direction wherever it exists, see scenes.geometry.normal_matrix)."""
    a = np.asarray(m, np.float64)[:3, :3]
    det = np.linalg.det(a)
    if abs(det) > 1e-300 and np.isfinite(det):
        return np.linalg.inv(a).T
    return geometry.normal_matrix(m)


def object_values(scene, obj, microfacet: str = "blinn-phong") -> dict:
    """The per-object uniforms. A gltf material sets material_base_color, _metallic, _alpha
    (r^2, clamped) and _f0d, and Ka, Kd, Ks, s of its Blinn-Phong mapping
    (``GltfMaterial.classic``) with material_model 1, or with ``microfacet = "gltf"``
    material_model 2 (the glTF BRDF; Ka = Kd = c_diff). A Phong material sets
    material_base_color = Kd, metallic 0, alpha 1, f0d 0 (a diffuse glTF material)."""
    m = geometry.model_matrix(obj)
    material = scene.material_of(obj)
    if material.model == "gltf":
        gltf = {
            "material_base_color": material.base_color,
            "material_metallic": material.metallic,
            "material_alpha": material.alpha,
            "material_f0d": material.f0_dielectric,
        }
        own = microfacet == "gltf"
        material = material.classic()
    else:
        gltf = {
            "material_base_color": material.kd,
            "material_metallic": 0.0,
            "material_alpha": 1.0,
            "material_f0d": 0.0,
        }
        own = False
    values = {
        "model": m,
        "normal_matrix": inverse_transpose(m),
        "material_ka": material.ambient_reflectance,
        "material_kd": material.kd,
        "material_ks": material.ks,
        "material_shininess": material.shininess,
        "material_model": 1 if material.model == "blinn-phong" else 0,
        **gltf,
    }
    if own:
        values["material_model"] = 2
    return values


def _bytes(value, gl_type: int, length: int) -> bytes:
    """``value`` packed for glUniform*v (matrices column-major); arrays padded with zeros."""
    if gl_type == INT:
        return np.asarray(value, np.int32).reshape(-1).tobytes()
    if gl_type in (MAT3, MAT4):
        return np.asarray(value, np.float64).T.astype(np.float32).tobytes()
    size = 3 if gl_type == VEC3 else 1
    flat = np.zeros(size * length, np.float32)
    data = np.asarray(value, np.float64).reshape(-1)[: size * length]
    flat[: data.size] = data
    return flat.tobytes()


def write(program, values: dict) -> None:
    """Set each active uniform of ``program`` that ``values`` names."""
    for name, value in values.items():
        member = _uniform(program, name)
        if member is not None:
            member.write(_bytes(value, member.gl_type, member.array_length))


def light_values(scene) -> dict:
    out = {}
    for kind, lights in light_arrays(scene).items():
        out[f"{kind}_light_count"] = len(lights)
        for name in LIGHT_UNIFORMS[kind]:
            out[f"{kind}_light_{name}"] = [light[name] for light in lights]
    return out


# --- the rules ----------------------------------------------------------------------------


def _uniform(program, name):
    import moderngl

    try:
        member = program[name]
    except KeyError:
        return None
    return member if isinstance(member, moderngl.Uniform) else None


def _members(program):
    import moderngl

    uniforms, attributes = {}, []
    for name in program:
        member = program[name]
        if isinstance(member, moderngl.Uniform):
            uniforms[name] = member
        elif isinstance(member, moderngl.Attribute):
            attributes.append(name)
    return uniforms, attributes


@dataclass(frozen=True)
class ShaderFiles:
    vertex: Path
    fragment: Path

    def __str__(self):
        return f"{self.vertex} + {self.fragment}"


def check_program(program, files: ShaderFiles, scene) -> None:
    """Hold a user's linked program to the interface's rules (module docstring)."""
    check_output(files.fragment)
    uniforms, attributes = _members(program)
    for name, member in uniforms.items():
        base = name.removesuffix("[0]")
        if base not in INTERFACE:
            near = sorted((n for n in INTERFACE if n in base), key=len)[-1:] or difflib.get_close_matches(
                base, list(INTERFACE), n=1, cutoff=0.5
            )
            hint = f" (did you mean `{near[0]}`?)" if near else ""
            raise ShaderError(
                f"{files}: uniform `{base}` is not one lightcheck sets{hint}; "
                "see docs/glsl.md for the interface"
            )
        if member.gl_type != INTERFACE[base]:
            raise ShaderError(f"{files}: uniform `{base}` must be {_TYPE_NAMES[INTERFACE[base]]}")
    for name in attributes:
        if name not in ATTRIBUTES:
            raise ShaderError(
                f"{files.vertex}: attribute `{name}` is not one lightcheck "
                "provides (position, normal: vec3, object space)"
            )
    if "position" not in attributes:
        raise ShaderError(f"{files.vertex}: the vertex shader does not use `in vec3 position`")
    missing = [n for n in PLACEMENT if n not in uniforms]
    if missing:
        raise ShaderError(
            f"{files.vertex}: the shaders do not use `{missing[0]}` "
            "(model, view and projection place the geometry)"
        )
    for kind, lights in light_arrays(scene).items():
        if not lights:
            continue
        used = [n for n in uniforms if n.startswith(f"{kind}_light_") and n != f"{kind}_light_count"]
        if not used:
            raise ShaderError(
                f"{files}: the scene has {len(lights)} {kind} light(s) but the "
                f"shaders read no `{kind}_light_*` uniform"
            )
        shortest = min(uniforms[n].array_length for n in used)
        if shortest < len(lights):
            raise ShaderError(
                f"{files}: the scene has {len(lights)} {kind} lights but the "
                f"shaders read only {shortest} of them (array size or index)"
            )


_COMMENTS = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
# ``^[ \t]*``, not ``^\s*``: under re.M a ``\s*`` at every line start ran over all the blank
# lines that follow it (40,000 blank lines took 37 s); the declaration's own gaps may break lines
_OUT = re.compile(r"^[ \t]*(?:layout\s*\([^)]*\)\s*)?out\s+(\w+)\s+(\w+)\s*;", re.M)


def check_output(fragment: Path) -> None:
    """The fragment shader declares exactly one colour output, ``out vec3`` or ``out vec4``."""
    text = _COMMENTS.sub("", read_shader(fragment))
    outs = _OUT.findall(text)
    if len(outs) != 1:
        found = ", ".join(f"{t} {n}" for t, n in outs) or "none"
        raise ShaderError(
            f"{fragment}: the fragment shader must declare exactly one "
            f"`out vec3` or `out vec4` colour (found: {found})"
        )
    if outs[0][0] not in ("vec3", "vec4"):
        raise ShaderError(
            f"{fragment}: the colour output `{outs[0][1]}` must be vec3 or vec4, not {outs[0][0]}"
        )
