"""The scene file format (docs/scene-format.md; its versions: docs/format-versions.md) as pydantic models.

Every model forbids unknown keys and is frozen: a loaded scene is a value.
Lengths are scene units, angles degrees, colours linear RGB.

Types are strict (pydantic's strict mode): a number must be written as a
number (``fov = "32"`` is refused), a boolean as ``true``/``false``
(``shadows = "yes"`` and ``[true, false, 0]`` as a vector are refused), an
integer as an integer (``detail = 1e6`` is refused); an integer where a float
is expected is fine. Only TOML arrays are accepted as tuples. Every number
must be finite and within ``MAX_MAGNITUDE`` (the renderers compute in
float32), integers fit an int32, and the values a renderer divides by are
bounded away from zero (see README "Limits and ranges").
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Optional, Union, get_args

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Strict,
    Tag,
    field_validator,
    model_validator,
)

#: Every number of a scene lies in [-MAX_MAGNITUDE, MAX_MAGNITUDE]: float32 holds 3.4e38,
#: so a renderer can still add and scale such values (a light 1e20 away squares to inf
#: and its 1/d^2 to 0, which the renderers handle; 1e300 would already be inf in float32).
MAX_MAGNITUDE = 1e30
#: The shortest vector that counts as a direction (it is normalized in float32).
MIN_LENGTH = 1e-6
#: The smallest angle (degrees) of a field of view or spot cone: float32's cos(1e-3 deg)
#: is still below 1.
MIN_ANGLE = 1e-3
#: Colours (light colours, ambient) at most this: the renderers multiply them by 1/r^2,
#: 1/d^2 and the specular normalization.
MAX_COLOUR = 1e9
MAX_SHININESS = 1e7
#: An area light's radius in [MIN_RADIUS, MAX_RADIUS]: its radiance is C / r^2.
MIN_RADIUS, MAX_RADIUS = 1e-6, 1e6
INT32_MAX = 2**31 - 1

#: A TOML array of three numbers (tuples take arrays; their items stay strict).
Vec3 = Annotated[tuple[float, float, float], Strict(False)]
Vec4 = Annotated[tuple[float, float, float, float], Strict(False)]
Shading = Literal["flat", "gouraud", "phong"]
Int32 = Annotated[int, Field(ge=1, le=INT32_MAX)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)

    @field_validator("*", mode="after")
    @classmethod
    def _magnitude(cls, v):
        """Every float, alone or in a tuple, within +-MAX_MAGNITUDE."""
        items = v if isinstance(v, tuple) else (v,)
        flat = [x for item in items for x in (item if isinstance(item, tuple) else (item,))]
        if any(isinstance(x, float) and abs(x) > MAX_MAGNITUDE for x in flat):
            raise ValueError(f"numbers must be within +-{MAX_MAGNITUDE:g}")
        return v


def _finite(v: tuple[float, ...]) -> tuple[float, ...]:
    if not all(math.isfinite(x) for x in v):
        raise ValueError("must be finite numbers")
    return v


def _nonzero(v: tuple[float, ...]) -> tuple[float, ...]:
    if math.hypot(*v) < MIN_LENGTH:
        raise ValueError(f"must not be the zero vector (length >= {MIN_LENGTH:g})")
    return v


def _colour(v: tuple[float, ...]) -> tuple[float, ...]:
    _finite(v)
    if any(x < 0 or x > MAX_COLOUR for x in v):
        raise ValueError(f"colour components must be in [0, {MAX_COLOUR:g}]")
    return v


def _reflectance(v: tuple[float, ...]) -> tuple[float, ...]:
    _finite(v)
    if any(x < 0 or x > 1 for x in v):
        raise ValueError("each component must be in [0, 1]")
    return v


class Camera(_Model):
    eye: Vec3
    target: Vec3
    up: Vec3 = (0.0, 1.0, 0.0)
    fov: float = Field(ge=MIN_ANGLE, lt=180, description="vertical field of view, degrees")
    resolution: Annotated[tuple[Int32, Int32], Strict(False)]
    spp: Int32 = 16

    _f = field_validator("eye", "target", "up")(_finite)

    @field_validator("resolution")
    @classmethod
    def _positive(cls, v):
        if v[0] < 1 or v[1] < 1:
            raise ValueError("width and height must be >= 1")
        return v

    @model_validator(mode="after")
    def _frame(self):
        d = [t - e for t, e in zip(self.target, self.eye)]
        if math.hypot(*d) < MIN_LENGTH * max(1.0, *map(abs, self.eye)):
            raise ValueError("target: must differ from eye")
        if math.hypot(*self.up) < MIN_LENGTH:
            raise ValueError(f"up: must not be the zero vector (length >= {MIN_LENGTH:g})")
        cross = (
            d[1] * self.up[2] - d[2] * self.up[1],
            d[2] * self.up[0] - d[0] * self.up[2],
            d[0] * self.up[1] - d[1] * self.up[0],
        )
        if math.hypot(*cross) <= 1e-9 * math.hypot(*d) * math.hypot(*self.up):
            raise ValueError("up: must not be parallel to the view direction")
        return self


class Ambient(_Model):
    color: Vec3 = (0.0, 0.0, 0.0)

    _c = field_validator("color")(_colour)


class Material(_Model):
    model: Literal["phong", "blinn-phong"] = "phong"
    kd: Vec3
    ks: Vec3 = (0.0, 0.0, 0.0)
    shininess: float = Field(default=1.0, ge=0, le=MAX_SHININESS)
    ka: Optional[Vec3] = None
    #: an sRGB image file (relative to the scene's folder) multiplied with kd, as a ``gltf``
    #: material's with base_color (scenes/textures.py; an MTL's map_Kd, docs/import.md)
    base_color_texture: Optional[str] = Field(default=None, min_length=1)

    _r = field_validator("kd", "ks", "ka")(lambda v: v if v is None else _reflectance(v))

    @field_validator("shininess")
    @classmethod
    def _finite_shininess(cls, v):
        if not math.isfinite(v):
            raise ValueError("must be finite")
        return v

    @property
    def ambient_reflectance(self) -> Vec3:
        """``ka``, or ``kd`` where the file leaves it out."""
        return self.ka if self.ka is not None else self.kd

    @property
    def has_specular(self) -> bool:
        return any(x > 0 for x in self.ks)

    @property
    def albedo_exceeds_one(self) -> bool:
        """kd + ks > 1 in some channel: the normalized lobes then reflect more than they receive."""
        return any(d + s > 1.0 for d, s in zip(self.kd, self.ks))


#: A gltf material's alpha = roughness^2 is clamped to at least this in every renderer:
#: roughness 0 (a mirror) stays finite. It is Filament's MIN_PERCEPTUAL_ROUGHNESS 0.045
#: squared; D then peaks at 1/(pi alpha^2) = 7.8e4 (a delta light lights a small, very bright
#: highlight, not a point), and the mapped Blinn-Phong shininess 2/alpha^2 - 2 is at most 4.9e5.
MIN_ALPHA = 0.045**2
#: A gltf material's ior in [1, MAX_IOR] (f0 = ((ior-1)/(ior+1))^2: 0 at 1, 0.96 at 100).
MAX_IOR = 100.0


def gltf_alpha(roughness: float) -> float:
    """alpha = r^2 (glTF's perceptual roughness r), clamped to at least :data:`MIN_ALPHA`."""
    return max(float(roughness) ** 2, MIN_ALPHA)


def blinn_phong_shininess(alpha: float) -> float:
    """The Blinn-Phong exponent equivalent to a GGX/Beckmann alpha: s = 2/alpha^2 - 2
    (Walter et al. 2007), clamped at 0 (alpha = 1 gives the uniform lobe)."""
    return max(2.0 / (alpha * alpha) - 2.0, 0.0)


class GltfMaterial(_Model):
    """``model = "gltf"``: the glTF 2.0 metallic-roughness BRDF (DESIGN.md, docs/physics.md).

    It also knows the lecture's model it maps to (:meth:`classic`, the ``brdf = "blinn-phong"``
    approximation): ``kd``, ``ks``, ``shininess``, ``ka`` read through that mapping, so code
    written for Phong materials (the classic local model, GLSL, ``check``) sees the mapped one.
    """

    model: Literal["gltf"]
    base_color: Vec3
    metallic: float = Field(default=0.0, ge=0, le=1)
    roughness: float = Field(default=0.5, ge=0, le=1, description="perceptual, alpha = r^2")
    ior: float = Field(default=1.5, ge=1, le=MAX_IOR)
    #: an sRGB image file (relative to the scene's folder), multiplied with base_color
    #: (scenes/textures.py); only on objects whose mesh has texture coordinates
    base_color_texture: Optional[str] = Field(default=None, min_length=1)

    _r = field_validator("base_color")(_reflectance)

    @property
    def alpha(self) -> float:
        """alpha = roughness^2, clamped to at least :data:`MIN_ALPHA`."""
        return gltf_alpha(self.roughness)

    @property
    def f0_dielectric(self) -> float:
        """f0d = ((ior - 1)/(ior + 1))^2 (0.04 at ior 1.5)."""
        return ((self.ior - 1.0) / (self.ior + 1.0)) ** 2

    @property
    def f0(self) -> Vec3:
        """Schlick's f0 = lerp(f0d, base_color, metallic), per channel."""
        f0d, m = self.f0_dielectric, self.metallic
        r, g, b = (f0d + (c - f0d) * m for c in self.base_color)
        return (r, g, b)

    @property
    def diffuse_color(self) -> Vec3:
        """c_diff = base (1 - metallic) (1 - f0d): the diffuse reflectance at normal incidence."""
        scale = (1.0 - self.metallic) * (1.0 - self.f0_dielectric)
        r, g, b = (c * scale for c in self.base_color)
        return (r, g, b)

    def classic(self, roughness_as_alpha: bool = False) -> Material:
        """The lecture's material this maps to: Kd = c_diff, Ks = f0, Ka = Kd, Blinn-Phong with
        s = 2/alpha^2 - 2; ``roughness_as_alpha`` is the loaders' mistake s = 2/r^2 - 2."""
        a = max(self.roughness, MIN_ALPHA) if roughness_as_alpha else self.alpha
        return Material(
            model="blinn-phong",
            kd=self.diffuse_color,
            ks=self.f0,
            shininess=blinn_phong_shininess(a),
            ka=self.diffuse_color,
        )

    # read through the mapping (see the class docstring)
    @property
    def kd(self) -> Vec3:
        return self.diffuse_color

    @property
    def ks(self) -> Vec3:
        return self.f0

    @property
    def ka(self) -> Vec3:
        return self.diffuse_color

    @property
    def shininess(self) -> float:
        return blinn_phong_shininess(self.alpha)

    @property
    def ambient_reflectance(self) -> Vec3:
        return self.diffuse_color

    @property
    def has_specular(self) -> bool:
        return any(x > 0 for x in self.f0)

    @property
    def albedo_exceeds_one(self) -> bool:
        return False  # the mapping gives kd + ks <= 1 by construction


def _material_tag(data) -> str:
    model = data.get("model", "phong") if isinstance(data, dict) else getattr(data, "model", "phong")
    return "gltf" if model == "gltf" else "phong"


#: A ``[materials.NAME]`` table: the lecture's Phong / Blinn-Phong, or ``gltf``.
AnyMaterial = Annotated[
    Union[Annotated[Material, Tag("phong")], Annotated[GltfMaterial, Tag("gltf")]],
    Discriminator(_material_tag),
]
#: The tags pydantic puts into an error's location after a material's name.
MATERIAL_TAGS = ("phong", "gltf")


class Object(_Model):
    shape: Literal["sphere", "cube", "plane", "cylinder", "torus", "pawn", "mesh"]
    detail: Optional[Int32] = None
    file: Optional[str] = None
    material: str
    shading: Optional[Shading] = None
    translate: Optional[Vec3] = None
    rotate: Optional[Vec4] = None
    scale: Optional[Vec3] = None
    matrix: Optional[Annotated[tuple[Vec4, ...], Strict(False)]] = None
    #: "scene.toml: objects[0]", set by the loader: where errors found later (a mesh) point to
    _where: Optional[str] = PrivateAttr(default=None)

    _f = field_validator("translate", "scale")(lambda v: v if v is None else _finite(v))

    @field_validator("rotate")
    @classmethod
    def _axis(cls, v):
        if v is not None:
            _finite(v)
            _nonzero(v[:3])
        return v

    @field_validator("matrix")
    @classmethod
    def _affine(cls, v):
        if v is None:
            return v
        if len(v) != 4:
            raise ValueError("must be 4 rows of 4 numbers")
        for row in v:
            _finite(row)
            if any(abs(x) > MAX_MAGNITUDE for x in row):
                raise ValueError(f"numbers must be within +-{MAX_MAGNITUDE:g}")
        if tuple(v[3]) != (0.0, 0.0, 0.0, 1.0):
            raise ValueError("last row must be [0, 0, 0, 1] (affine transforms only)")
        return v

    @model_validator(mode="after")
    def _rules(self):
        if self.shape == "mesh" and self.file is None:
            raise ValueError('file: required with shape = "mesh"')
        if self.shape != "mesh" and self.file is not None:
            raise ValueError('file: only allowed with shape = "mesh"')
        if self.file is not None and not self.file.lower().endswith((".ply", ".obj")):
            raise ValueError("file: must be a .ply or .obj mesh, or a .gltf/.glb asset")
        if self.detail is not None and self.shape not in ("plane", "cube", "mesh") and self.detail < 3:
            raise ValueError("detail: must be >= 3 for this shape")
        if self.matrix is not None and any(x is not None for x in (self.translate, self.rotate, self.scale)):
            raise ValueError("matrix: give either matrix or translate/rotate/scale, not both")
        return self


class _Light(_Model):
    color: Vec3 = (1.0, 1.0, 1.0)

    _c = field_validator("color")(_colour)


class DirectionalLight(_Light):
    type: Literal["directional"]
    direction: Vec3 = Field(description="the direction the light travels")

    _d = field_validator("direction")(lambda v: _nonzero(_finite(v)))


class PointLight(_Light):
    type: Literal["point"]
    position: Vec3

    _p = field_validator("position")(_finite)


class SpotLight(_Light):
    type: Literal["spot"]
    position: Vec3
    target: Vec3
    cutoff: float = Field(description="half-angle where the light ends, degrees")
    beam: Optional[float] = Field(default=None, description="half-angle of full intensity")

    _p = field_validator("position", "target")(_finite)

    @field_validator("cutoff")
    @classmethod
    def _cutoff(cls, v):
        if not (MIN_ANGLE <= v <= 90):
            raise ValueError(f"must be in (0, 90] (at least {MIN_ANGLE:g} degrees)")
        return v

    @model_validator(mode="after")
    def _beam(self):
        d = [t - p for t, p in zip(self.target, self.position)]
        if math.hypot(*d) < MIN_LENGTH * max(1.0, *map(abs, self.position)):
            raise ValueError("target: must differ from position")
        if self.beam is not None and not (0 <= self.beam <= self.cutoff):
            raise ValueError("beam: must be in [0, cutoff]")
        return self

    @property
    def beam_width(self) -> float:
        """Half-angle of full intensity: ``beam``, default 0.75 * cutoff (as Mitsuba)."""
        return self.beam if self.beam is not None else 0.75 * self.cutoff


class AreaLight(_Light):
    type: Literal["area"]
    position: Vec3
    radius: float = Field(ge=MIN_RADIUS, le=MAX_RADIUS, description="scene units")

    _p = field_validator("position")(_finite)


Light = Annotated[Union[DirectionalLight, PointLight, SpotLight, AreaLight], Field(discriminator="type")]


class Effects(_Model):
    shadows: bool = True
    indirect: bool = False
    max_depth: Int32 = 8


class Local(_Model):
    """``[local]``: a preset, then per-key overrides (None = the preset's value).

    Format 2 keys (``localmodel/config.py`` says what each means). A format 1
    file's table is translated on loading (:func:`_local_v1_to_v2`).
    """

    preset: Literal["classic", "physical", "naive"] = "classic"
    shading: Optional[Shading] = None
    specular: Optional[Literal["classic", "normalized"]] = None
    attenuation: Optional[Literal["none", "inverse-square"]] = None
    spot: Optional[Literal["hard", "smooth"]] = None
    clamp: Optional[bool] = None
    ambient: Optional[Literal["constant", "albedo"]] = None
    one_sided: Optional[bool] = None
    shadows: Optional[bool] = None
    normal_matrix: Optional[Literal["inverse-transpose", "model"]] = None
    renormalize_vertex: Optional[bool] = None
    renormalize_fragment: Optional[bool] = None
    interpolate: Optional[Literal["normal", "all"]] = None
    spaces: Optional[Literal["world", "mixed"]] = None
    microfacet: Optional[
        Literal["gltf", "blinn-phong", "gltf-blinn-phong-lobe", "gltf-no-fresnel", "gltf-no-masking"]
    ] = None
    roughness_as_alpha: Optional[bool] = None


#: The presets a ``[local]`` table (and ``--preset``) may name: localmodel.config.PRESETS's keys.
PRESET_NAMES = get_args(Local.model_fields["preset"].annotation)

#: The scene format this code writes and reads natively (docs/scene-format.md, "Format versions").
FORMAT: Literal[2] = 2
#: Keys of ``[local]`` that format 1 did not have.
_LOCAL_V2_ONLY = (
    "ambient",
    "one_sided",
    "renormalize_vertex",
    "renormalize_fragment",
    "spaces",
    "microfacet",
    "roughness_as_alpha",
)
#: What format 1's ``classic`` preset meant beyond format 2's (it bundled four of the mistakes).
_CLASSIC_V1 = {
    "normal_matrix": "model",
    "renormalize_fragment": False,
    "interpolate": "all",
    "one_sided": True,
}


def format1_changes(local: dict) -> dict:
    """What format 1 makes of a ``[local]`` table beyond what format 2 would: the format 2
    keys (and values) :func:`_local_v1_to_v2` adds or renames, ``{}`` where both mean the same."""
    out = {"renormalize_fragment": local["renormalize"]} if "renormalize" in local else {}
    if local.get("preset", "classic") == "classic":
        out.update({k: v for k, v in _CLASSIC_V1.items() if k not in local and k not in out})
    return out


def _toml_value(value) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else f'"{value}"'


#: How :func:`format1_notice` names each format 1 behaviour (key, value) -> words.
_FORMAT1_WORDS = {
    ("normal_matrix", "model"): "normals transformed by M",
    ("renormalize_fragment", False): "no renormalization after interpolation",
    ("renormalize_fragment", True): "renormalization after interpolation",
    ("interpolate", "all"): "L and V normalized per vertex",
    ("one_sided", True): "the one-sided test",
}


def format1_notice(local: dict) -> str:
    """The one line a format 1 file gets on loading: the old behaviour it brings and how to move."""
    changes = format1_changes(local)
    if not changes:
        return (
            "format = 1: its [local] table means the same in format 2; to move, write "
            "format = 2 (docs/format-versions.md)"
        )
    words = ", ".join(_FORMAT1_WORDS[k, v] for k, v in changes.items())
    keys = ", ".join(f"{k} = {_toml_value(v)}" for k, v in changes.items())
    return (
        f"format = 1: read with format 1's meaning ({words}); to move with the same "
        f"meaning, write format = 2 and under [local] {keys} (docs/format-versions.md)"
    )


def _local_v1_to_v2(local: dict) -> dict:
    """A format 1 ``[local]`` table in format 2 keys, with the same meaning.

    Format 1's ``renormalize`` is format 2's ``renormalize_fragment`` (the vertex stage always
    renormalized); its ``classic`` preset is format 2's ``classic`` plus the model matrix for
    normals, no fragment renormalization, L and V normalized per vertex and the one-sided test.
    """
    for key in _LOCAL_V2_ONLY:
        if key in local:
            raise ValueError(f"local.{key}: a format 2 key; add format = 2 at the top of the file")
    out = {k: v for k, v in local.items() if k != "renormalize"}
    out.update(format1_changes(local))
    return out


class Reference(_Model):
    spp: Optional[Int32] = None


class ExpectAt(_Model):
    """``[expect.WxH]``: the thresholds of a render at W x H pixels (docs/pytest-plugin.md)."""

    ssim: Optional[float] = Field(default=None, ge=-1, le=1)
    flip: Optional[float] = Field(default=None, ge=0, le=1)


#: The name of a per-resolution ``[expect]`` table: ``48x36``.
SIZE_KEY = r"^[1-9][0-9]*x[1-9][0-9]*$"


def _size_tables_in_schema(schema: dict) -> None:
    """The JSON Schema of ``[expect]`` says the ``WxH`` tables are allowed (``patternProperties``)."""
    sizes = schema.get("properties", {}).get("sizes", {})
    if "additionalProperties" in sizes:
        schema["patternProperties"] = {SIZE_KEY: sizes["additionalProperties"]}


class Expect(ExpectAt):
    """``[expect]``: the thresholds at the file's resolution, and ``[expect.WxH]`` tables for a
    render at another size (``--lightcheck-max-width``, ``--resolution``): a table's keys
    replace the file's at that size, keys it leaves out keep the file's (:meth:`at`)."""

    model_config = ConfigDict(json_schema_extra=_size_tables_in_schema)
    sizes: dict[str, ExpectAt] = Field(
        default_factory=dict,
        description=("thresholds at other resolutions; written as [expect.WxH] tables, e.g. [expect.48x36]"),
    )

    @model_validator(mode="before")
    @classmethod
    def _size_tables(cls, data):
        """``[expect.48x36]`` tables are gathered into ``sizes``."""
        if not isinstance(data, dict):
            return data
        import re

        found = {k: v for k, v in data.items() if isinstance(k, str) and re.match(SIZE_KEY, k)}
        if not found:
            return data
        rest = {k: v for k, v in data.items() if k not in found}
        sizes = rest.get("sizes", {})
        return {**rest, "sizes": {**sizes, **found} if isinstance(sizes, dict) else sizes}

    def at(self, resolution) -> ExpectAt:
        """The thresholds of a render at ``resolution`` (W, H): its ``[expect.WxH]`` table's
        keys, the others from ``[expect]``."""
        w, h = (int(v) for v in resolution)
        table = self.sizes.get(f"{w}x{h}")
        if table is None:
            return ExpectAt(ssim=self.ssim, flip=self.flip)
        return ExpectAt(
            ssim=self.ssim if table.ssim is None else table.ssim,
            flip=self.flip if table.flip is None else table.flip,
        )


class Glsl(_Model):
    """``[glsl]``: the user's own shaders for the GLSL renderer (docs/glsl.md).

    Paths are relative to the scene file; both stages are given together.
    """

    vertex: str = Field(description="vertex shader file (GLSL 3.30 core)")
    fragment: str = Field(description="fragment shader file (GLSL 3.30 core)")


class Scene(_Model):
    #: scene format version: the current one (``FORMAT``) when absent; a loaded scene is
    #: always in format 2 terms (:attr:`written_format` is what its file said)
    format: Literal[1, 2] = FORMAT
    title: str
    description: str = ""
    camera: Camera
    ambient: Ambient = Ambient()
    materials: dict[str, AnyMaterial] = Field(min_length=1)
    objects: list[Object] = Field(min_length=1)
    lights: list[Light] = Field(default_factory=list)
    effects: Effects = Effects()
    local: Local = Local()
    reference: Reference = Reference()
    expect: Expect = Expect()
    glsl: Optional[Glsl] = None
    #: the file name the loader read it from (for error lines)
    _source: str = PrivateAttr(default="<scene>")
    #: the format its ``[local]`` table was written in (1: read with format 1's meaning)
    _written_format: int = PrivateAttr(default=FORMAT)
    #: the folders its files must stay under (set when loaded from a file; docs/limits.md)
    _roots: Optional[tuple] = PrivateAttr(default=None)
    #: the assets it was imported from (``importers.Origin``; docs/import.md)
    _origins: tuple = PrivateAttr(default=())

    @model_validator(mode="before")
    @classmethod
    def _format_versions(cls, data):
        """Format 1 tables are translated to format 2 with their meaning kept (see ``FORMAT``)."""
        if not isinstance(data, dict):
            return data
        version = data.get("format", FORMAT)
        if type(version) is not int or version not in (1, 2):  # 1.0, true, "2" are not versions
            raise ValueError(
                f"format: unknown scene format {version!r} (this lightcheck reads 1 and {FORMAT})"
            )
        local = data.get("local", {})
        if not isinstance(local, dict):
            return data
        if version == 2 and "renormalize" in local:
            raise ValueError(
                "local.renormalize: format 2 splits it into renormalize_vertex and "
                "renormalize_fragment; the old key meant renormalize_fragment"
            )
        if version == 1:
            data = {**data, "format": FORMAT, "local": _local_v1_to_v2(local)}
        return data

    @model_validator(mode="after")
    def _references(self):
        for i, obj in enumerate(self.objects):
            if obj.material not in self.materials:
                known = ", ".join(sorted(self.materials))
                raise ValueError(
                    f"objects[{i}].material: unknown material {obj.material!r} (defined: {known})"
                )
        return self

    @property
    def written_format(self) -> int:
        """The format the file's ``[local]`` table means (1 or 2; ``scene.format`` is always 2)."""
        return self._written_format

    @property
    def origins(self) -> tuple:
        """The assets (glTF, OBJ) this scene was imported from, one ``importers.Origin`` each:
        the scene itself when loaded from an asset, or each asset a mesh object names."""
        return self._origins

    @property
    def version_label(self) -> str:
        """``"format 2, classic preset"``: what every output that names a scene says of it."""
        return f"format {self._written_format}, {self.local.preset} preset"

    @property
    def expected(self) -> ExpectAt:
        """The thresholds at the camera's resolution: ``[expect]``, with the keys of its
        ``[expect.WxH]`` table for this size (what every check reads)."""
        return self.expect.at(self.camera.resolution)

    def as_written(self, written_format: int) -> "Scene":
        """This scene marked as read with format ``written_format``'s meaning."""
        out = self.model_copy()
        out._written_format = written_format
        return out

    def material_of(self, obj: Object) -> Material | GltfMaterial:
        return self.materials[obj.material]

    def has_gltf(self) -> bool:
        """Some object's material is a ``gltf`` one."""
        return any(self.material_of(o).model == "gltf" for o in self.objects)

    def light_types(self) -> set[str]:
        return {light.type for light in self.lights}

    @property
    def has_ambient(self) -> bool:
        """Is there ambient light (any channel of ``ambient.color`` above zero)?"""
        return any(c > 0 for c in self.ambient.color)
