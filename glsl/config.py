"""How the built-in shaders render: the lecture's switches that make sense in a shader.

``classic`` is the lecture as taught, implemented correctly (docs/physics.md, the physics
contract): un-normalized specular without the cosine, no attenuation, hard spot cone,
clamped to [0, 1], ambient Ka*Ia, no one-sided test. The correct maths the slides
insist on (normals through (M^T)^-1, renormalized after the transform and after
interpolation, L and V from the interpolated P) is not a switch: the built-in shaders
always do it. ``physical`` has the local model's physical switches, but its ambient is
still Ka*Ia (the environment's albedo term is not built in).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

Shading = Literal["flat", "gouraud", "phong"]


@dataclass(frozen=True)
class GlslConfig:
    shading: Shading = "gouraud"  # for objects that set none
    specular: Literal["classic", "normalized"] = "classic"
    attenuation: Literal["none", "inverse-square"] = "none"
    spot: Literal["hard", "smooth"] = "hard"
    clamp: bool = True
    one_sided: bool = False
    #: gltf materials: "blinn-phong" their mapping (GltfMaterial.classic) / "gltf" the glTF
    #: BRDF itself (lighting.glsl's gltf_direct, material_model 2)
    microfacet: Literal["gltf", "blinn-phong"] = "blinn-phong"
    spp: int | None = None  # None: the scene's camera.spp

    def defines(self) -> dict[str, int]:
        """The ``#define`` switches of lighting.glsl."""
        return {
            "NORMALIZED_SPECULAR": self.specular == "normalized",
            "INVERSE_SQUARE": self.attenuation == "inverse-square",
            "SMOOTH_SPOT": self.spot == "smooth",
            "CLAMP": self.clamp,
            "ONE_SIDED": self.one_sided,
        }


PRESETS: dict[str, GlslConfig] = {
    "classic": GlslConfig(),
    "physical": GlslConfig(
        shading="phong",
        specular="normalized",
        attenuation="inverse-square",
        spot="smooth",
        clamp=False,
        one_sided=True,
        microfacet="gltf",
    ),
}

#: ``[local]`` keys the built-in shaders follow; the others are the lecture's mistakes and
#: shadow rays, which they do not have.
FOLLOWED = ("shading", "specular", "attenuation", "spot", "clamp", "one_sided", "microfacet")
#: ``microfacet`` values the built-in shaders render (the ladder's one-term variants are not)
MICROFACET = ("gltf", "blinn-phong")
#: The value of each other ``[local]`` key that the built-in shaders render.
BUILT_IN = {
    "normal_matrix": "inverse-transpose",
    "renormalize_vertex": True,
    "renormalize_fragment": True,
    "interpolate": "normal",
    "spaces": "world",
    "ambient": "constant",
    "shadows": False,
    "roughness_as_alpha": False,
}


def from_scene(scene, **changes) -> GlslConfig:
    """The config for ``scene``: its ``[local]`` preset, then the keys the shaders follow."""
    local = scene.local
    overrides = {k: getattr(local, k) for k in FOLLOWED if getattr(local, k) is not None}
    if overrides.get("microfacet") not in (None, *MICROFACET):
        del overrides["microfacet"]  # a one-term variant: listed by unsupported()
    base = PRESETS.get(local.preset, PRESETS["classic"])  # naive: classic without its mistakes
    return replace(base, **{**overrides, **changes})


def unsupported(scene) -> list[str]:
    """What in ``scene`` the built-in shaders render differently from the local model, one
    phrase each (empty: they render the same picture)."""
    out = []
    local = scene.local
    for key, value in BUILT_IN.items():
        if getattr(local, key) is not None and getattr(local, key) != value:
            out.append(f"local.{key} = {getattr(local, key)!r} (the built-in shaders use {value!r})")
    if local.preset == "naive":
        out.append("the naive preset's mistakes (the built-in shaders do the maths right)")
    if local.microfacet not in (None, *MICROFACET):
        out.append(f"local.microfacet = {local.microfacet!r} (built in: 'gltf' or 'blinn-phong')")
    if local.preset == "physical" and local.ambient is None and scene.has_ambient:
        out.append("the physical preset's ambient term (built in: Ka*Ia)")
    return out
