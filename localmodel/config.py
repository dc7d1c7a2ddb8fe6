"""How the local model renders: the ``[local]`` table resolved against its preset.

Three presets (docs/physics.md, "The presets"):

- ``physical``: equals the Mitsuba reference wherever the reference simulates
  nothing the local model lacks (normalized specular with its cosine, 1/d^2,
  Mitsuba's spot falloff, HDR, Phong shading, the environment's albedo
  Ia*(Kd + Ks*A(s, N.V)) as ambient, one-sided surfaces);
- ``classic``: the lecture as taught, implemented correctly -- every
  *approximation* of the lecture on, none of its *mistakes*;
- ``naive``: ``classic`` plus every mistake the lecture warns about.

The fields fall in two groups: approximations (choices the lecture makes on
purpose, measured against ``physical``) and mistakes (bugs the lecture warns
against, measured against ``classic``). :data:`APPROXIMATIONS` and
:data:`MISTAKES` name them.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Literal

Shading = Literal["flat", "gouraud", "phong"]


@dataclass(frozen=True)
class LocalConfig:
    # -- approximations (classic value / physical value) -------------------------------
    #: default pipeline for objects that set none: "gouraud" (classic) / "phong"
    shading: Shading = "phong"
    #: "classic" Ks*lobe / "normalized" Ks*norm(s)*lobe*max(N.L, 0)
    specular: Literal["classic", "normalized"] = "normalized"
    #: point and spot lights: "none" / "inverse-square" 1/d^2
    attenuation: Literal["none", "inverse-square"] = "inverse-square"
    #: "hard" cone / "smooth" Mitsuba's linear falloff between beam and cutoff; "gltf" the
    #: KHR_lights_punctual profile (t^2 in cos, lights.SpotFalloff): the ladder's rung for spots
    #: imported from glTF (not a [local] value: the reference renders Mitsuba's profile)
    spot: Literal["hard", "smooth", "gltf"] = "smooth"
    #: output clipped to [0, 1] / HDR
    clamp: bool = False
    #: "constant" Ka*Ia / "albedo" Ia*(Kd + Ks*A(s, N.V)) (see albedo.py)
    ambient: Literal["constant", "albedo"] = "albedo"
    #: True: a point seen from behind its shading normal (N.V <= 0) reflects no light
    #: (the reference's BSDFs; the ambient term too when it is the albedo one);
    #: False: the lecture's shaders, which have no such test
    one_sided: bool = True
    #: ``gltf`` materials: "gltf" the glTF BRDF itself (microfacet.py) / "blinn-phong" the
    #: documented mapping to the lecture's model (``GltfMaterial.classic``: Kd, Ks = f0,
    #: Blinn-Phong with s = 2/alpha^2 - 2, Ka = Kd); the glTF BRDF with one term dropped
    #: (the ladder's microfacet rungs, microfacet.VARIANTS): "gltf-blinn-phong-lobe" (D the
    #: normalized Blinn-Phong lobe), "gltf-no-fresnel" (F = f0), "gltf-no-masking"
    #: (Vis = 1/(4 N.L N.V))
    microfacet: Literal[
        "gltf", "blinn-phong", "gltf-blinn-phong-lobe", "gltf-no-fresnel", "gltf-no-masking"
    ] = "gltf"
    #: local shadow rays (an extension; neither preset has them)
    shadows: bool = False
    # -- mistakes (correct value / naive value) --------------------------------------
    #: "inverse-transpose" (A^T)^-1 / "model" A
    normal_matrix: Literal["inverse-transpose", "model"] = "inverse-transpose"
    #: normalize N after the normal matrix (vertex stage) / skip
    renormalize_vertex: bool = True
    #: normalize the interpolated N (and, with interpolate = "all", L and V) per pixel / skip
    renormalize_fragment: bool = True
    #: Phong shading: "normal" interpolates N and the affine x_light - P, eye - P (exact) /
    #: "all" normalizes L and V per vertex, then interpolates them
    interpolate: Literal["normal", "all"] = "normal"
    #: "world" all vectors in world space / "mixed" object-space N lit with world-space L, V
    spaces: Literal["world", "mixed"] = "world"
    #: ``gltf`` materials mapped to Blinn-Phong: s = 2/alpha^2 - 2 with alpha = r^2 / the
    #: loaders' mix-up s = 2/r^2 - 2 (perceptual roughness taken for alpha)
    roughness_as_alpha: bool = False


#: The approximation fields and the mistake fields of :class:`LocalConfig`.
APPROXIMATIONS = ("shading", "specular", "attenuation", "spot", "clamp", "ambient", "one_sided", "microfacet")
MISTAKES = (
    "normal_matrix",
    "renormalize_vertex",
    "renormalize_fragment",
    "interpolate",
    "spaces",
    "roughness_as_alpha",
)

_CLASSIC = LocalConfig(
    shading="gouraud",
    specular="classic",
    attenuation="none",
    spot="hard",
    clamp=True,
    ambient="constant",
    one_sided=False,
    microfacet="blinn-phong",
)

PRESETS: dict[str, LocalConfig] = {
    "physical": LocalConfig(),
    "classic": _CLASSIC,
    "naive": replace(
        _CLASSIC,
        normal_matrix="model",
        renormalize_vertex=False,
        renormalize_fragment=False,
        interpolate="all",
        spaces="mixed",
        roughness_as_alpha=True,
    ),
}

#: The keys a scene's ``[local]`` table (or ``--set local.KEY=...``) may override.
OVERRIDABLE = tuple(f.name for f in fields(LocalConfig))


def resolve(local) -> LocalConfig:
    """The config of a scene's ``[local]`` table: its preset, then the keys it sets."""
    overrides = {k: getattr(local, k) for k in OVERRIDABLE if getattr(local, k, None) is not None}
    return replace(PRESETS[local.preset], **overrides)
