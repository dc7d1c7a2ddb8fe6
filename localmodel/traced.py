"""What the local model traces for a scene: a small frozen spec, decided once per scene and config.

Dr.Jit traces Python: every ``if`` on these fields decides which operations
enter the kernel. So only what the scene calls for is traced: no specular
code without a specular material, no Blinn-Phong code without a Blinn-Phong
material, no ambient without an ambient colour, one pipeline per shading mode
present, repeated squaring when every shininess is a whole number, a few
distinct materials selected per object rather than gathered. The arrays the
kernels gather from are elsewhere (``arrays.SceneArrays``); this spec holds
plain Python values only. Its values (colours, shininesses, positions) enter a
kernel as parameters (``numerics.param``), never as literals: a new value reuses
the compiled kernel, only a new structure compiles one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from lightcheck.scenes import geometry

from . import lights as light_models
from .config import LocalConfig
from .numerics import MAX_SQUARING_EXPONENT

#: Up to this many distinct materials are selected among rather than gathered.
MAX_SELECTED_MATERIALS = 4
#: The squarings of a whole-number shininess: the fewest of these that cover the scene's
#: largest (buckets, so that a slider's new value rarely needs another kernel).
SQUARING_BITS = (8, MAX_SQUARING_EXPONENT.bit_length())


@dataclass(frozen=True)
class MaterialConstants:
    """One material's parameters as plain values (the fields of ``illumination.SurfaceMaterial``)."""

    kd: tuple
    ks: tuple
    ka: tuple
    shininess: float
    blinn: bool
    model: str
    #: its row in the albedo tables (``arrays.SceneArrays.albedo_tables``; 0 without specular)
    albedo_row: int = 0
    # -- a gltf material rendered with its own BRDF (microfacet.py); neutral otherwise
    gltf: bool = False
    base: tuple = (0.0, 0.0, 0.0)
    metallic: float = 0.0
    alpha: float = 1.0
    f0d: float = 0.0
    #: its alpha's index into the microfacet tables (``arrays.SceneArrays.gltf_tables``)
    gltf_row: int = 0

    @classmethod
    def of(cls, material, config: LocalConfig | None = None) -> MaterialConstants:
        """The constants of a scene material; a ``gltf`` one is either its own BRDF
        (``config.microfacet`` "gltf", the default, or a variant of it) or the Blinn-Phong it
        maps to (``"blinn-phong"``)."""
        if material.model == "gltf":
            if config is not None and config.microfacet == "blinn-phong":
                return cls.of(material.classic(config.roughness_as_alpha))
            c_diff = tuple(material.diffuse_color)
            return cls(
                c_diff,
                (0.0, 0.0, 0.0),
                c_diff,
                0.0,
                False,
                "gltf",
                gltf=True,
                base=tuple(material.base_color),
                metallic=float(material.metallic),
                alpha=float(material.alpha),
                f0d=float(material.f0_dielectric),
            )
        return cls(
            tuple(material.kd),
            tuple(material.ks),
            tuple(material.ambient_reflectance),
            float(material.shininess),
            material.model == "blinn-phong",
            material.model,
        )

    @property
    def has_specular(self) -> bool:
        """A Phong or Blinn-Phong specular lobe (a gltf material's is its own BRDF's)."""
        return not self.gltf and any(k > 0 for k in self.ks)


@dataclass(frozen=True)
class Traced:
    """The switches a scene's kernels are traced with (all plain Python values)."""

    config: LocalConfig
    eye: tuple[float, float, float]
    ambient: tuple[float, float, float]  # Ia
    lights: tuple[light_models.Light, ...]  # bound to ``config`` (lights.from_scene)
    models: frozenset  # specular models present: {"phong", "blinn-phong"}
    has_specular: bool
    has_ambient: bool
    #: every specular shininess is a whole number below 2^shininess_bits: x^s by repeated
    #: squaring (``numerics.safe_pow``); 0: exp2(s log2 x) per pixel
    shininess_bits: int
    shadings: tuple  # shading mode of each object
    #: each distinct material (its albedo row set), in order of first use
    distinct_materials: tuple[MaterialConstants, ...]
    #: the distinct specular (model, shininess) pairs: one albedo table row each
    albedo_keys: tuple
    #: some material is rendered with the glTF BRDF (microfacet.py) / some is not
    gltf: bool = False
    classic_materials: bool = True
    #: the distinct alphas of those: one (A, B) pair of microfacet tables each
    gltf_alphas: tuple = ()
    #: the distinct base-colour textures' paths (() without any: no texture code is traced)
    textures: tuple = ()

    @property
    def shading_modes(self) -> set:
        return set(self.shadings)

    @property
    def materials_as_constants(self) -> bool:
        """Few distinct materials: select among their values (kernel parameters) rather than
        gather per object."""
        return len(self.distinct_materials) <= MAX_SELECTED_MATERIALS

    @property
    def uses_albedo(self) -> bool:
        """The ambient term is the environment's albedo Ia*(Kd + Ks*A(s, N.V))."""
        return self.has_ambient and self.config.ambient == "albedo"

    def material_fields(self) -> dict[str, bool]:
        """Which ``SurfaceMaterial`` fields the traced terms read."""
        spec = self.has_specular
        fields = {
            "kd": True,
            "ks": spec,
            "ka": self.has_ambient and self.config.ambient == "constant",
            "shininess": spec,
            "blinn": len(self.models) == 2,
            "albedo_row": self.uses_albedo and spec and len(self.albedo_keys) > 1,
        }
        if self.gltf:
            fields.update(
                {
                    "kd": self.classic_materials,
                    "base": True,
                    "metallic": True,
                    "alpha": True,
                    "f0d": True,
                    "gltf": self.classic_materials,
                    "gltf_row": self.uses_albedo and len(self.gltf_alphas) > 1,
                }
            )
        return fields


def squaring_bits(values: set) -> int:
    """The squarings (``SQUARING_BITS``) that raise to every one of ``values`` if all are whole
    numbers in 0..MAX_SQUARING_EXPONENT; else (or no values) 0."""
    if not values or not all(float(v).is_integer() and 0 <= v <= MAX_SQUARING_EXPONENT for v in values):
        return 0
    top = int(max(values)).bit_length()
    return next(bits for bits in SQUARING_BITS if top <= bits)


def of(scene, config: LocalConfig) -> Traced:
    """The spec of ``scene`` rendered with ``config``."""
    mats = [MaterialConstants.of(scene.material_of(o), config) for o in scene.objects]
    constants = list(dict.fromkeys(mats))
    albedo_keys = tuple(dict.fromkeys((m.model, m.shininess) for m in constants if m.has_specular))
    row = {key: i for i, key in enumerate(albedo_keys)}
    alphas = tuple(dict.fromkeys(m.alpha for m in constants if m.gltf))
    distinct = tuple(
        replace(
            m, albedo_row=row.get((m.model, m.shininess), 0), gltf_row=alphas.index(m.alpha) if m.gltf else 0
        )
        for m in constants
    )
    extra: dict[str, Any] = {}
    if alphas:  # only a scene with gltf materials sets these (the others' spec is unchanged)
        extra = {"gltf": True, "classic_materials": any(not m.gltf for m in mats), "gltf_alphas": alphas}
    textures = tuple(
        dict.fromkeys(
            t for t in (geometry.texture_of(scene.material_of(o)) for o in scene.objects) if t is not None
        )
    )
    if textures:
        extra["textures"] = textures
    return Traced(
        config=config,
        eye=tuple(scene.camera.eye),
        ambient=tuple(scene.ambient.color),
        lights=tuple(light_models.from_scene(light, config) for light in scene.lights),
        models=frozenset(m.model for m in mats if m.has_specular),
        has_specular=any(m.has_specular for m in mats),
        has_ambient=scene.has_ambient,
        shininess_bits=squaring_bits({m.shininess for m in mats if m.has_specular}),
        shadings=tuple(o.shading or config.shading for o in scene.objects),
        distinct_materials=distinct,
        albedo_keys=albedo_keys,
        **extra,
    )
