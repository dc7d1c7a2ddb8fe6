"""The scene file format v1 (docs/scene-format.md) as pydantic models.

Every model forbids unknown keys and is frozen: a loaded scene is a value.
Lengths are scene units, angles degrees, colours linear RGB.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Optional, Union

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
    """``[local]``: a preset, then per-key overrides (None = the preset's value)."""
    preset: Literal["classic", "physical"] = "classic"
    shading: Optional[Shading] = None
    specular: Optional[Literal["classic", "normalized"]] = None
    attenuation: Optional[Literal["none", "inverse-square"]] = None
    spot: Optional[Literal["hard", "smooth"]] = None
    clamp: Optional[bool] = None
    renormalize: Optional[bool] = None
    normal_matrix: Optional[Literal["inverse-transpose", "model"]] = None
    interpolate: Optional[Literal["normal", "all"]] = None
    shadows: Optional[bool] = None


class Reference(_Model):
    spp: Optional[int] = Field(default=None, ge=1)


class Expect(_Model):
    ssim: Optional[float] = Field(default=None, ge=-1, le=1)
    flip: Optional[float] = Field(default=None, ge=0, le=1)


class Glsl(_Model):
    """``[glsl]``: the user's own shaders for the GLSL renderer (docs/glsl.md).

    Paths are relative to the scene file; both stages are given together.
    """
    vertex: str = Field(description="vertex shader file (GLSL 3.30 core)")
    fragment: str = Field(description="fragment shader file (GLSL 3.30 core)")


class Scene(_Model):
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
    glsl: Optional[Glsl] = None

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
