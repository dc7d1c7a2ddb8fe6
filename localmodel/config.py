"""How the local model renders: the ``[local]`` table resolved against its preset.

``classic`` is the lecture's model, every approximation on; ``physical`` is
the configuration that equals the Mitsuba reference wherever the reference
simulates nothing the local model lacks (docs/physics.md, "The presets").
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Literal

Shading = Literal["flat", "gouraud", "phong"]


@dataclass(frozen=True)
class LocalConfig:
    shading: Shading = "phong"
    specular: Literal["classic", "normalized"] = "normalized"
    attenuation: Literal["none", "inverse-square"] = "inverse-square"
    spot: Literal["hard", "smooth"] = "smooth"
    clamp: bool = False
    renormalize: bool = True
    normal_matrix: Literal["inverse-transpose", "model"] = "inverse-transpose"
    interpolate: Literal["normal", "all"] = "normal"
    shadows: bool = False
    #: Ambient reflectance: ``ka`` (classic Ka*Ia), or ``kd+ks`` (what an unoccluded
    #: surface reflects of a uniform environment of radiance Ia). Set by the preset.
    ambient: Literal["ka", "kd+ks"] = "kd+ks"


PRESETS: dict[str, LocalConfig] = {
    "physical": LocalConfig(),
    "classic": LocalConfig(shading="gouraud", specular="classic", attenuation="none",
                           spot="hard", clamp=True, renormalize=False, normal_matrix="model",
                           interpolate="all", shadows=False, ambient="ka"),
}

#: The keys a scene's ``[local]`` table (or ``--set local.KEY=...``) may override.
OVERRIDABLE = tuple(f.name for f in fields(LocalConfig) if f.name != "ambient")


def resolve(local) -> LocalConfig:
    """The config of a scene's ``[local]`` table: its preset, then the keys it sets."""
    overrides = {k: getattr(local, k) for k in OVERRIDABLE if getattr(local, k) is not None}
    return replace(PRESETS[local.preset], **overrides)
