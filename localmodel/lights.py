"""Light sources of the local model: where the light comes from and how strong it is there.

Convention: ``L`` is the unit vector from the shaded point *towards* the light.
Each light returns ``(L, weight)`` where ``weight`` = attenuation * spot
falloff, a scalar factor on the light's colour C (so the light delivers
``weight * C``). Distances are scene units, angles degrees in the scene file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from .numerics import TINY_SQUARED


def inverse_square(distance):
    """Attenuation 1/d^2 of a point source (d in scene units).

    0 where d^2 overflows float32 (a light 1e20 away); +inf where the light sits
    on the point (d < 1e-19: d^2 is below float32's normal range, and Dr.Jit's
    kernels flush it to 0), which ``illumination.shade`` drops, as the
    reference drops Mitsuba's infinite 1/d^2 there (no finite value is right).
    """
    return dr.rcp(dr.square(distance))


def smooth_spot_falloff(cos_theta, cutoff_deg: float, beam_deg: float):
    """Mitsuba's ``spot`` profile: 1 inside the beam, linear in angle to 0 at the cutoff.

        f = 1                                      if cos(theta) >= cos(beam)
          = (cutoff - theta) / (cutoff - beam)      if cos(cutoff) < cos(theta) < cos(beam)
          = 0                                      otherwise

    theta is the angle between the spot's axis and the direction light -> point.
    With beam == cutoff the ramp has zero width and the profile is the hard cone.
    """
    cutoff = float(np.float32(math.radians(cutoff_deg)))
    beam = float(np.float32(math.radians(beam_deg)))
    cos_cutoff = float(np.cos(np.float32(cutoff)))
    cos_beam = float(np.cos(np.float32(beam)))
    if cutoff - beam <= 0:
        return hard_spot_falloff(cos_theta, cutoff_deg)
    ramp = (cutoff - dr.acos(dr.clip(cos_theta, -1.0, 1.0))) * (1.0 / (cutoff - beam))
    inside = dr.select(cos_theta >= cos_beam, 1.0, ramp)
    return dr.select(cos_theta > cos_cutoff, inside, 0.0)


def hard_spot_falloff(cos_theta, cutoff_deg: float):
    """The classic hard cone: 1 where theta < cutoff, else 0."""
    cos_cutoff = float(np.cos(np.float32(math.radians(cutoff_deg))))
    return dr.select(cos_theta > cos_cutoff, 1.0, 0.0)


@dataclass(frozen=True)
class DirectionalLight:
    """Light travelling along ``direction`` from infinitely far: L = -direction/|direction|, weight 1."""
    direction: tuple[float, float, float]
    color: tuple[float, float, float]

    def incidence(self, p, fallback, config):
        d = np.asarray(self.direction, dtype=np.float64)
        to_light = -d / np.linalg.norm(d)
        return dr.zeros(mi.Vector3f, dr.width(p)) + mi.Vector3f(to_light), mi.Float(1.0)


@dataclass(frozen=True)
class PointLight:
    """Isotropic point at ``position``: L = (x_l - p)/|x_l - p|, weight 1/d^2 or 1 (``attenuation``)."""
    position: tuple[float, float, float]
    color: tuple[float, float, float]

    def _vector(self, p, fallback):
        """(L, d): unit direction and distance to the light; L = ``fallback`` where d ~ 0.

        d = x_l - p is first scaled by the constant k = 1 / max(1, max|x_l|),
        so |k d|^2 stays in float32's range for lights as far as 1e20 (where
        d^2 itself overflows) and a single rsqrt normalizes it.
        """
        k = 1.0 / max(1.0, float(np.max(np.abs(self.position))))
        u = (mi.Vector3f(self.position) - p) * k
        n2 = dr.squared_norm(u)
        inv = dr.rsqrt(n2)
        return dr.select(n2 > TINY_SQUARED, u * inv, fallback), n2 * inv * (1.0 / k)

    def incidence(self, p, fallback, config):
        to_light, distance = self._vector(p, fallback)
        weight = inverse_square(distance) if config.attenuation == "inverse-square" else mi.Float(1.0)
        return to_light, weight


@dataclass(frozen=True)
class SpotLight(PointLight):
    """A point light limited to a cone around the axis ``target - position``."""
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cutoff: float = 30.0
    beam: float = 22.5

    def incidence(self, p, fallback, config):
        to_light, weight = PointLight.incidence(self, p, fallback, config)
        axis = np.asarray(self.target, np.float64) - np.asarray(self.position, np.float64)
        axis = mi.Vector3f(axis / np.linalg.norm(axis))
        cos_theta = dr.dot(-to_light, axis)
        if config.spot == "smooth":
            falloff = smooth_spot_falloff(cos_theta, self.cutoff, self.beam)
        else:
            falloff = hard_spot_falloff(cos_theta, self.cutoff)
        return to_light, weight * falloff


def from_scene(light):
    """The local model's light for a scene light; an ``area`` light becomes a point at its centre."""
    if light.type == "directional":
        return DirectionalLight(light.direction, light.color)
    if light.type in ("point", "area"):
        return PointLight(light.position, light.color)
    return SpotLight(light.position, light.color, light.target, light.cutoff, light.beam_width)
