"""The scene format as a JSON Schema, for editors: ``lightcheck schema`` prints it.

Generated from the pydantic models (:mod:`.schema`) with
``Scene.model_json_schema()``: the types, ranges, defaults and required keys are
the loader's own. Added here, not in the models:

- a ``description`` on every key that has none in the models (:data:`DESCRIPTIONS`);
- format 1's ``local.renormalize`` (the loader translates it, so the schema must take it);
- the schema's ``$schema`` and ``title``;
- draft-07 spelling (:func:`_draft7`): the TOML extensions' validator (Taplo, used by Even
  Better TOML) knows drafts 4 to 7, not 2020-12's ``prefixItems`` and ``$defs``.

What JSON Schema cannot say (a spot's ``beam`` at most its ``cutoff``, an
object's ``material`` naming a table of ``[materials]``, a mesh file that exists)
stays the loader's: ``lightcheck check`` says it with the line and column.

The package ships a copy, ``scene.schema.json`` beside this file (:data:`SHIPPED`), for
editors to point at; ``tests/test_json_schema.py`` fails when it differs from the
generated one (write it again with ``lightcheck schema > scenes/scene.schema.json``).
"""

from __future__ import annotations

import json
from pathlib import Path

#: The copy shipped in the package (``#:schema`` comments and editor settings point at it).
SHIPPED = Path(__file__).with_name("scene.schema.json")

#: ``Model.key`` -> description, for keys whose field has none.
DESCRIPTIONS = {
    "Scene.format": "scene format version: 2 (the current one, the default) or 1 (docs/format-versions.md)",
    "Scene.title": "the scene's name in reports",
    "Scene.description": "a sentence shown in reports",
    "Scene.camera": "the pinhole camera both renderers share",
    "Scene.ambient": "the global ambient light Ia",
    "Scene.materials": "materials by name; objects refer to them by name",
    "Scene.objects": "the shapes, each with a material",
    "Scene.lights": "directional, point, spot and area lights",
    "Scene.effects": "what the reference simulates",
    "Scene.local": "the local model: a preset, then per-key overrides",
    "Scene.reference": "the Mitsuba reference",
    "Scene.expect": "regression thresholds over the covered pixels",
    "Scene.glsl": "the user's own GLSL shaders (docs/glsl.md)",
    "Ambient.color": "linear RGB, each >= 0",
    "Camera.eye": "where the camera stands, [x, y, z]",
    "Camera.target": "the point it looks at, [x, y, z]; must differ from eye",
    "Camera.up": "the up direction, not parallel to the view direction",
    "Camera.resolution": "[width, height] in pixels",
    "Camera.spp": "pixel samples, the same for both renderers",
    "Material.model": "the specular lobe: phong or blinn-phong",
    "Material.kd": "diffuse reflectance, linear RGB, each in [0, 1]",
    "Material.ks": "specular reflectance, linear RGB, each in [0, 1]",
    "Material.shininess": "the specular exponent, >= 0",
    "Material.ka": "ambient reflectance, each in [0, 1] (default: kd)",
    "Material.base_color_texture": "an sRGB image (relative to the scene's folder) multiplied with "
    "kd (an MTL's map_Kd); the mesh needs texture coordinates",
    "GltfMaterial.model": "gltf: the glTF 2.0 metallic-roughness BRDF (docs/scene-format.md)",
    "GltfMaterial.base_color": "linear RGB, each in [0, 1]: the diffuse colour, or a metal's f0",
    "GltfMaterial.metallic": "in [0, 1]: 0 a dielectric, 1 a metal",
    "GltfMaterial.ior": "index of refraction, in [1, 100]; the dielectric's f0 = ((ior-1)/(ior+1))^2",
    "GltfMaterial.base_color_texture": "an sRGB image (relative to the scene's folder) multiplied with "
    "base_color; the mesh needs texture coordinates",
    "Object.shape": "a built-in shape, or mesh (with file)",
    "Object.detail": "tessellation: segments around (>= 3 for round shapes)",
    "Object.file": "a .ply or .obj file, relative to the scene file; only with shape = mesh",
    "Object.material": "the name of a table under [materials]",
    "Object.shading": "flat, gouraud or phong (default: [local].shading)",
    "Object.translate": "[x, y, z]; M = translate * rotate * scale",
    "Object.rotate": "[x, y, z, degrees]: an axis and an angle",
    "Object.scale": "[x, y, z] (write [s, s, s] for a uniform scale)",
    "Object.matrix": "4 rows of 4 numbers, the last [0, 0, 0, 1]; instead of translate/rotate/scale",
    "_Light.color": "linear RGB intensity, each >= 0",
    "_Light.type": "the kind of light",
    "PointLight.position": "[x, y, z]",
    "SpotLight.position": "[x, y, z]",
    "SpotLight.target": "the point the spot aims at; must differ from position",
    "AreaLight.position": "the centre of the spherical emitter",
    "Effects.shadows": "the reference casts shadow rays",
    "Effects.indirect": "the reference path-traces indirect light",
    "Effects.max_depth": "path depth when indirect = true",
    "Local.preset": "classic, physical or naive (docs/physics.md)",
    "Local.shading": "flat, gouraud or phong",
    "Local.specular": "classic or energy-normalized lobes",
    "Local.attenuation": "none or inverse-square falloff",
    "Local.spot": "a hard or smooth spot edge",
    "Local.clamp": "clamp the shaded colour to [0, 1]",
    "Local.ambient": "the ambient term: constant Ka*Ia or albedo-weighted",
    "Local.one_sided": "light only the side a normal faces",
    "Local.shadows": "local shadow rays (an extension of the lecture)",
    "Local.normal_matrix": "transform normals by the inverse transpose or the model matrix",
    "Local.renormalize_vertex": "renormalize interpolated vectors per vertex",
    "Local.renormalize_fragment": "renormalize interpolated vectors per fragment",
    "Local.interpolate": "interpolate the normal only, or L and V too",
    "Local.spaces": "light in world space, or mix spaces (a mistake, format 2)",
    "Local.renormalize": "format 1 only: renormalize_fragment",
    "Local.microfacet": "gltf materials: their own BRDF (gltf), one term replaced, or the Blinn-Phong mapping",
    "Local.roughness_as_alpha": "gltf materials, a mistake: the mapping takes the roughness r for alpha",
    "Reference.spp": "the reference's samples per pixel (default: chosen from the effects)",
    "Expect.ssim": "SSIM over the covered pixels, at least (in [-1, 1])",
    "Expect.flip": "mean LDR-FLIP over the covered pixels, at most (in [0, 1])",
    "ExpectAt.ssim": "SSIM over the covered pixels at this size, at least (in [-1, 1])",
    "ExpectAt.flip": "mean LDR-FLIP over the covered pixels at this size, at most (in [0, 1])",
}


def _describe(name: str, model_schema: dict) -> None:
    for key, prop in model_schema.get("properties", {}).items():
        if "description" in prop:
            continue
        text = DESCRIPTIONS.get(f"{name}.{key}")
        if text is None and name.endswith("Light"):
            text = DESCRIPTIONS.get(f"_Light.{key}")
        if text is not None:
            prop["description"] = text


def _draft7(node):
    """pydantic's 2020-12 schema in draft-07 words: ``prefixItems`` -> ``items`` (an array,
    with ``additionalItems: false``), ``$defs`` -> ``definitions``, ``const`` -> ``enum``."""
    if isinstance(node, list):
        return [_draft7(x) for x in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for key, value in node.items():
        if key == "prefixItems":
            out["items"] = _draft7(value)
            out["additionalItems"] = False
        elif key == "$defs":
            out["definitions"] = _draft7(value)
        elif key == "$ref" and isinstance(value, str):
            out["$ref"] = value.replace("#/$defs/", "#/definitions/")
        elif key == "const":
            out["enum"] = [value]
        else:
            out[key] = _draft7(value)
    return out


def scene_schema() -> dict:
    """The JSON Schema (draft-07) of a scene file."""
    from .schema import Scene

    schema = Scene.model_json_schema()
    defs = schema.get("$defs", {})
    local = defs.get("Local", {}).get("properties")
    if local is not None and "renormalize" not in local:
        local["renormalize"] = {"type": "boolean", "title": "Renormalize"}
    _describe("Scene", schema)
    for name, model_schema in defs.items():
        _describe(name, model_schema)
    head = {
        "$schema": "http://json-schema.org/draft-07/schema#",
        "title": "lightcheck scene file",
        "description": "One scene for the local model and the Mitsuba reference (docs/scene-format.md).",
    }
    schema.pop("title", None)
    schema.pop("description", None)
    return _draft7({**head, **schema})


def schema_text() -> str:
    """:func:`scene_schema` as the shipped file's text (sorted keys, two-space indent)."""
    return json.dumps(scene_schema(), indent=2, sort_keys=True) + "\n"
