"""Light sources of the local model: where the light comes from and how strong it is there.

Convention: ``L`` is the unit vector from the shaded point *towards* the light.
A light is bound to the config once (:func:`from_scene`: a small frozen
dataclass, its parameters computed at creation, as pbrt-v4's lights are) and
has one method, ``incidence(p, fallback) -> Incidence(to_light, weight)``,
where ``weight`` = attenuation * spot falloff is a scalar factor on the
light's colour C (so the light delivers ``weight * C``). Distances are scene
units, angles degrees in the scene file. Its values enter the kernels as parameters
(``numerics.param``): moving a light reuses the compiled kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import drjit as dr
import mitsuba as mi
import numpy as np

from .numerics import TINY_SQUARED, param


def inverse_square(distance: mi.Float) -> mi.Float:
    """Attenuation 1/d^2 of a point source (d in scene units).

    0 where d^2 overflows float32 (a light 1e20 away); +inf where the light sits
    on the point (d < 1e-19: d^2 is below float32's normal range, and Dr.Jit's
    kernels flush it to 0), which ``illumination.shade`` drops, as the
    reference drops Mitsuba's infinite 1/d^2 there (no finite value is right).
    """
    return dr.rcp(dr.square(distance))


@dataclass(frozen=True)
class SpotFalloff:
    """A spot's angular profile, its angles converted once (float32 radians and cosines).

    ``smooth`` (Mitsuba's ``spot``): 1 inside the beam, linear in angle to 0 at the cutoff,

        f = 1                                      if cos(theta) >= cos(beam)
          = (cutoff - theta) / (cutoff - beam)      if cos(cutoff) < cos(theta) < cos(beam)
          = 0                                      otherwise;

    hard (the classic cone): f = 1 where theta < cutoff, else 0. theta is the
    angle between the spot's axis and the direction light -> point; with
    beam == cutoff the ramp has zero width and the profile is the hard cone.

    ``gltf`` (KHR_lights_punctual's reference profile, beam = innerConeAngle, cutoff =
    outerConeAngle as imported, docs/import.md): smoothstep-like in cos(theta),

        f = t^2,   t = clamp((cos(theta) - cos(cutoff)) / (cos(beam) - cos(cutoff)), 0, 1).
    """

    cutoff: float  # radians (float32 value)
    beam: float  # radians (float32 value)
    cos_cutoff: float
    cos_beam: float
    smooth: bool
    gltf: bool = False

    @classmethod
    def of(cls, cutoff_deg: float, beam_deg: float, smooth: bool = True, gltf: bool = False) -> SpotFalloff:
        cutoff = float(np.float32(math.radians(cutoff_deg)))
        beam = float(np.float32(math.radians(beam_deg)))
        cos_cutoff, cos_beam = float(np.cos(np.float32(cutoff))), float(np.cos(np.float32(beam)))
        ramp = cutoff - beam > 0
        return cls(
            cutoff, beam, cos_cutoff, cos_beam, smooth and ramp, gltf and ramp and cos_beam > cos_cutoff
        )

    def __call__(self, cos_theta: mi.Float) -> mi.Float:
        cos_cutoff = param(mi.Float, self.cos_cutoff)
        if self.gltf:
            inv_span = param(mi.Float, 1.0 / (self.cos_beam - self.cos_cutoff))
            t = dr.clip((cos_theta - cos_cutoff) * inv_span, 0.0, 1.0)
            return t * t
        if not self.smooth:
            return dr.select(cos_theta > cos_cutoff, 1.0, 0.0)
        cutoff, inv_width = param(mi.Float, self.cutoff), param(mi.Float, 1.0 / (self.cutoff - self.beam))
        ramp = (cutoff - dr.acos(dr.clip(cos_theta, -1.0, 1.0))) * inv_width
        inside = dr.select(cos_theta >= param(mi.Float, self.cos_beam), 1.0, ramp)
        return dr.select(cos_theta > cos_cutoff, inside, 0.0)


def smooth_spot_falloff(cos_theta: mi.Float, cutoff_deg: float, beam_deg: float) -> mi.Float:
    """Mitsuba's ``spot`` profile (:class:`SpotFalloff`, smooth) for angles in degrees."""
    return SpotFalloff.of(cutoff_deg, beam_deg)(cos_theta)


def hard_spot_falloff(cos_theta: mi.Float, cutoff_deg: float) -> mi.Float:
    """The classic hard cone: 1 where theta < cutoff, else 0."""
    return SpotFalloff.of(cutoff_deg, cutoff_deg, smooth=False)(cos_theta)


class Incidence(NamedTuple):
    """What one light delivers at the shaded points."""

    to_light: mi.Vector3f  # L: unit, from the point towards the light
    weight: mi.Float  # attenuation * spot falloff, a factor on the light's colour C


class ToLight(NamedTuple):
    """The way from the shaded points to a point light."""

    direction: mi.Vector3f  # unit
    distance: mi.Float  # scene units


@dataclass(frozen=True)
class DirectionalLight:
    """Light travelling along a fixed direction from infinitely far: L = -direction/|direction|, weight 1."""

    color: tuple[float, float, float]
    to_light: tuple[float, float, float]  # L, computed once in float64

    def incidence(self, p: mi.Point3f, fallback: mi.Vector3f) -> Incidence:
        return Incidence(
            dr.zeros(mi.Vector3f, dr.width(p)) + param(mi.Vector3f, self.to_light), mi.Float(1.0)
        )


@dataclass(frozen=True)
class PointLight:
    """Isotropic point at ``position``: L = (x_l - p)/|x_l - p|, weight 1/d^2 (``attenuate``) or 1."""

    color: tuple[float, float, float]
    position: tuple[float, float, float]
    attenuate: bool
    #: k = 1 / max(1, max|x_l|): d is scaled by k before squaring (see :meth:`towards`)
    scale: float

    def towards(self, p: mi.Point3f, fallback: mi.Vector3f) -> ToLight:
        """Unit direction and distance to the light; the direction is ``fallback`` where d ~ 0.

        d = x_l - p is first scaled by the constant k, so |k d|^2 stays in
        float32's range for lights as far as 1e20 (where d^2 itself
        overflows) and a single rsqrt normalizes it.
        """
        u = (param(mi.Vector3f, self.position) - p) * param(mi.Float, self.scale)
        n2 = dr.squared_norm(u)
        inv = dr.rsqrt(n2)
        distance = n2 * inv * param(mi.Float, 1.0 / self.scale)
        return ToLight(dr.select(n2 > TINY_SQUARED, u * inv, fallback), distance)

    def incidence(self, p: mi.Point3f, fallback: mi.Vector3f) -> Incidence:
        to_light, distance = self.towards(p, fallback)
        return Incidence(to_light, inverse_square(distance) if self.attenuate else mi.Float(1.0))


@dataclass(frozen=True)
class SpotLight(PointLight):
    """A point light limited to a cone around the unit ``axis`` (from the light towards its target)."""

    axis: tuple[float, float, float]
    falloff: SpotFalloff

    def incidence(self, p: mi.Point3f, fallback: mi.Vector3f) -> Incidence:
        to_light, weight = PointLight.incidence(self, p, fallback)
        cos_theta = dr.dot(-to_light, param(mi.Vector3f, self.axis))
        return Incidence(to_light, weight * self.falloff(cos_theta))


Light = DirectionalLight | PointLight | SpotLight


def _vec3(v) -> tuple[float, float, float]:
    """Three Python floats (a light's constants are plain values, traced as literals)."""
    x, y, z = (float(c) for c in v)
    return x, y, z


def from_scene(light, config) -> Light:
    """The local model's light for a scene light under ``config`` (attenuation and spot switches),
    its parameters computed once; an ``area`` light becomes a point at its centre."""
    color = _vec3(light.color)
    if light.type == "directional":
        d = np.asarray(light.direction, dtype=np.float64)
        return DirectionalLight(color, _vec3(-d / np.linalg.norm(d)))
    position = _vec3(light.position)
    point = dict(
        color=color,
        position=position,
        attenuate=config.attenuation == "inverse-square",
        scale=1.0 / max(1.0, float(np.max(np.abs(position)))),
    )
    if light.type in ("point", "area"):
        return PointLight(**point)
    axis = np.asarray(light.target, np.float64) - np.asarray(position, np.float64)
    return SpotLight(
        **point,
        axis=_vec3(axis / np.linalg.norm(axis)),
        falloff=SpotFalloff.of(
            light.cutoff, light.beam_width, smooth=config.spot == "smooth", gltf=config.spot == "gltf"
        ),
    )
