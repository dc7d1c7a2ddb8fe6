"""The scene file format v1 (``shared/SCENE-FORMAT.md``) as pydantic models.

Every model forbids unknown keys and is frozen: a loaded scene is a value.
Lengths are scene units, angles degrees, colours linear RGB.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Optional, Union, get_args

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Vec3 = tuple[float, float, float]
Shading = Literal["flat", "gouraud", "phong"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _finite(v: tuple[float, ...]) -> tuple[float, ...]:
    if not all(math.isfinite(x) for x in v):
        raise ValueError("must be finite numbers")
    return v


def _nonzero(v: tuple[float, ...]) -> tuple[float, ...]:
    if all(x == 0.0 for x in v):
        raise ValueError("must not be the zero vector")
    return v


def _colour(v: tuple[float, ...]) -> tuple[float, ...]:
    _finite(v)
    if any(x < 0 for x in v):
        raise ValueError("colour components must be >= 0")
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
    fov: float = Field(gt=0, lt=180, description="vertical field of view, degrees")
    resolution: tuple[int, int]
    spp: int = Field(default=16, ge=1)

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
        if all(x == 0 for x in d):
            raise ValueError("target: must differ from eye")
        cross = (d[1] * self.up[2] - d[2] * self.up[1],
                 d[2] * self.up[0] - d[0] * self.up[2],
                 d[0] * self.up[1] - d[1] * self.up[0])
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
    shininess: float = Field(default=1.0, ge=0)
    ka: Optional[Vec3] = None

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


class Object(_Model):
    shape: Literal["sphere", "cube", "plane", "cylinder", "torus", "pawn", "mesh"]
    detail: Optional[int] = Field(default=None, ge=1)
    file: Optional[str] = None
    material: str
    shading: Optional[Shading] = None
    translate: Optional[Vec3] = None
    rotate: Optional[tuple[float, float, float, float]] = None
    scale: Optional[Vec3] = None
    matrix: Optional[tuple[tuple[float, float, float, float], ...]] = None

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
        if tuple(v[3]) != (0.0, 0.0, 0.0, 1.0):
            raise ValueError("last row must be [0, 0, 0, 1] (affine transforms only)")
        return v

    @model_validator(mode="after")
    def _rules(self):
        if self.shape == "mesh" and self.file is None:
            raise ValueError("file: required with shape = \"mesh\"")
        if self.shape != "mesh" and self.file is not None:
            raise ValueError("file: only allowed with shape = \"mesh\"")
        if self.file is not None and not self.file.lower().endswith((".ply", ".obj")):
            raise ValueError("file: must be a .ply or .obj file")
        if self.detail is not None and self.shape not in ("plane", "cube", "mesh") and self.detail < 3:
            raise ValueError("detail: must be >= 3 for this shape")
        if self.matrix is not None and any(
                x is not None for x in (self.translate, self.rotate, self.scale)):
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
        if not (0 < v <= 90):
            raise ValueError("must be in (0, 90]")
        return v

    @model_validator(mode="after")
    def _beam(self):
        if self.position == self.target:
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
    radius: float = Field(gt=0)

    _p = field_validator("position")(_finite)


Light = Annotated[Union[DirectionalLight, PointLight, SpotLight, AreaLight],
                  Field(discriminator="type")]


class Effects(_Model):
    shadows: bool = True
    indirect: bool = False
    max_depth: int = Field(default=8, ge=1)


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


#: The presets a ``[local]`` table (and ``--preset``) may name: localmodel.config.PRESETS's keys.
PRESET_NAMES = get_args(Local.model_fields["preset"].annotation)

#: The scene format this code writes and reads natively (docs/scene-format.md, "Format versions").
FORMAT = 2
#: Keys of ``[local]`` that format 1 did not have.
_LOCAL_V2_ONLY = ("ambient", "one_sided", "renormalize_vertex", "renormalize_fragment", "spaces")
#: What format 1's ``classic`` preset meant beyond format 2's (it bundled four of the mistakes).
_CLASSIC_V1 = {"normal_matrix": "model", "renormalize_fragment": False, "interpolate": "all",
               "one_sided": True}


def _local_v1_to_v2(local: dict) -> dict:
    """A format 1 ``[local]`` table in format 2 keys, with the same meaning.

    Format 1's ``renormalize`` is format 2's ``renormalize_fragment`` (the vertex stage always
    renormalized); its ``classic`` preset is format 2's ``classic`` plus the model matrix for
    normals, no fragment renormalization, L and V normalized per vertex and the one-sided test.
    """
    for key in _LOCAL_V2_ONLY:
        if key in local:
            raise ValueError(f"local.{key}: a format 2 key; add format = 2 at the top of the file")
    out = dict(local)
    if "renormalize" in out:
        out["renormalize_fragment"] = out.pop("renormalize")
    if out.get("preset", "classic") == "classic":
        for key, value in _CLASSIC_V1.items():
            out.setdefault(key, value)
    return out


class Reference(_Model):
    spp: Optional[int] = Field(default=None, ge=1)


class Expect(_Model):
    ssim: Optional[float] = Field(default=None, ge=-1, le=1)
    flip: Optional[float] = Field(default=None, ge=0, le=1)


class Scene(_Model):
    #: scene format version: 1 when absent; a loaded scene is always in format 2 terms
    format: Literal[1, 2] = 1
    title: str
    description: str = ""
    camera: Camera
    ambient: Ambient = Ambient()
    materials: dict[str, Material] = Field(min_length=1)
    objects: list[Object] = Field(min_length=1)
    lights: list[Light] = Field(default_factory=list)
    effects: Effects = Effects()
    local: Local = Local()
    reference: Reference = Reference()
    expect: Expect = Expect()

    @model_validator(mode="before")
    @classmethod
    def _format_versions(cls, data):
        """Format 1 tables are translated to format 2 with their meaning kept (see ``FORMAT``)."""
        if not isinstance(data, dict):
            return data
        version = data.get("format", 1)
        if version not in (1, 2) or isinstance(version, bool):
            raise ValueError(f"format: unknown scene format {version!r} (this lightcheck reads 1 "
                             f"and {FORMAT})")
        local = data.get("local", {})
        if not isinstance(local, dict):
            return data
        if version == 2 and "renormalize" in local:
            raise ValueError("local.renormalize: format 2 splits it into renormalize_vertex and "
                             "renormalize_fragment; the old key meant renormalize_fragment")
        if version == 1:
            data = {**data, "format": FORMAT, "local": _local_v1_to_v2(local)}
        return data

    @model_validator(mode="after")
    def _references(self):
        for i, obj in enumerate(self.objects):
            if obj.material not in self.materials:
                known = ", ".join(sorted(self.materials))
                raise ValueError(f"objects[{i}].material: unknown material "
                                 f"{obj.material!r} (defined: {known})")
        return self

    def material_of(self, obj: Object) -> Material:
        return self.materials[obj.material]

    def light_types(self) -> set[str]:
        return {light.type for light in self.lights}
