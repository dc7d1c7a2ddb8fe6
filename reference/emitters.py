"""The scene's lights as Mitsuba emitters, per the physics contract (docs/physics.md).

A local-model light of colour C delivers C * cos(theta) (times 1/d^2) into
``Kd * max(N.L, 0)``; a Lambertian BRDF Kd/pi reflects that only if the
emitter delivers pi*C. Colours are ``rgb`` (never ``spectrum``: in RGB
variants a uniform spectrum 1 becomes (1.20, 0.95, 0.91)).
"""

from __future__ import annotations

import math

import numpy as np


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(x) for x in value]}


def _scaled(color, factor: float) -> dict:
    return _rgb([factor * c for c in color])


def _up_for(direction) -> list[float]:
    """Any up vector not parallel to ``direction`` (the spot profile is symmetric about its axis)."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    return [0.0, 1.0, 0.0] if abs(d[1]) < 0.9 else [1.0, 0.0, 0.0]


def emitter_dict(light) -> dict:
    """The Mitsuba emitter (or emitting shape, for ``area``) standing for one scene light."""
    import mitsuba as mi

    if light.type == "directional":
        return {
            "type": "directional",
            "direction": list(light.direction),
            "irradiance": _scaled(light.color, math.pi),
        }
    if light.type == "point":
        return {"type": "point", "position": list(light.position), "intensity": _scaled(light.color, math.pi)}
    if light.type == "spot":
        axis = np.subtract(light.target, light.position)
        return {
            "type": "spot",
            "to_world": mi.ScalarTransform4f().look_at(
                origin=list(light.position), target=list(light.target), up=_up_for(axis)
            ),
            "cutoff_angle": float(light.cutoff),
            "beam_width": float(light.beam_width),
            "intensity": _scaled(light.color, math.pi),
        }
    # area: a sphere of radius r and radiance C / r^2, whose intensity pi r^2 L equals pi C
    return {
        "type": "sphere",
        "center": list(light.position),
        "radius": float(light.radius),
        "emitter": {"type": "area", "radiance": _scaled(light.color, 1.0 / light.radius**2)},
    }


def ambient_dict(color) -> dict:
    """The ambient light Ia as a ``constant`` environment of radiance Ia (hidden from the camera)."""
    return {"type": "constant", "radiance": _rgb(color)}


def emitters(scene) -> dict:
    """All emitters of ``scene``, keyed for ``mi.load_dict``."""
    out = {f"light_{i:03d}": emitter_dict(light) for i, light in enumerate(scene.lights)}
    if scene.has_ambient:
        out["ambient"] = ambient_dict(scene.ambient.color)
    return out
