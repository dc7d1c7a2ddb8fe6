"""The lab's controls, read as data from the scene schema and the local model's config space.

Nothing here lists keys by hand: the material, light, ambient and camera
controls are the fields of the pydantic models (``scenes.schema``) with their
types and bounds, the ``[local]`` switches are the fields of
:class:`lightcheck.localmodel.LocalConfig` (grouped as ``APPROXIMATIONS`` and
``MISTAKES``) with the values the ``Local`` table allows, shown at the value
the scene's preset and keys resolve to. Each control's ``key`` is its scene
key path, as ``scenes.with_overrides`` takes it (``materials.gloss.shininess``,
``lights.0.color``, ``local.shading``).
"""

from __future__ import annotations

import math
import types
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from lightcheck import localmodel
from lightcheck.localmodel import config as local_config
from lightcheck.scenes import schema

#: Light fields that are not controls: the tag that says which kind of light it is.
_LIGHT_SKIP = {"type"}
#: Camera fields the lab does not offer (its frame size and samples are the lab's own; the
#: eye moves by the orbit control).
_CAMERA_SKIP = {"resolution", "spp", "up"}
#: A number with no upper bound gets a slider up to this many times its value (at least
#: ``SLIDER_FLOOR``); the number box beside it takes any value the schema allows.
SLIDER_SPAN, SLIDER_FLOOR = 4.0, 100.0


def _unwrap(annotation) -> tuple[Any, bool]:
    """(the type inside Optional / Annotated, whether None is allowed)."""
    optional = False
    while True:
        origin = get_origin(annotation)
        if origin is Annotated:
            annotation = get_args(annotation)[0]
        elif origin in (Union, types.UnionType):
            args = [a for a in get_args(annotation) if a is not type(None)]
            optional = optional or len(args) < len(get_args(annotation))
            if len(args) != 1:
                return annotation, optional
            annotation = args[0]
        else:
            return annotation, optional


def _bounds(field) -> tuple[float | None, float | None]:
    lo = hi = None
    for m in field.metadata:
        for name in ("ge", "gt"):
            if getattr(m, name, None) is not None:
                lo = float(getattr(m, name))
        for name in ("le", "lt"):
            if getattr(m, name, None) is not None:
                hi = float(getattr(m, name))
    return lo, hi


def _control(key: str, field, value, label: str | None = None) -> dict | None:
    """One control for a pydantic field at ``value``; None for a field the lab cannot offer."""
    kind, _ = _unwrap(field.annotation)
    out: dict = {
        "key": key,
        "label": label or key.rsplit(".", 1)[-1],
        "value": value,
        "help": field.description or "",
    }
    if get_origin(kind) is Literal:
        return {**out, "kind": "select", "options": list(get_args(kind))}
    if kind is bool:
        return {**out, "kind": "bool"}
    if kind is float:
        lo, hi = _bounds(field)
        span_hi = (
            hi if hi is not None and hi <= 360 else max(SLIDER_SPAN * abs(float(value or 0)), SLIDER_FLOOR)
        )
        if hi is not None:
            span_hi = min(span_hi, hi)
        span_lo = lo if lo is not None else (0.0 if float(value or 0) >= 0 else -span_hi)
        return {**out, "kind": "number", "min": span_lo, "max": span_hi, "step": _step(span_hi - span_lo)}
    if get_origin(kind) is tuple and len(get_args(kind)) == 3:
        return {**out, "kind": "vec3"}
    return None


def _step(span: float) -> float:
    """A slider step of about a thousandth of the span, a power of ten."""
    return 10.0 ** math.floor(math.log10(span / 1000)) if span > 0 else 0.01


def _model_controls(prefix: str, model, skip=()) -> list[dict]:
    out = []
    for name, field in type(model).model_fields.items():
        if name in skip:
            continue
        value = getattr(model, name)
        if name == "ka" and value is None:  # ka left out means kd (Material.ambient_reflectance)
            value = model.ambient_reflectance
        if name == "beam" and value is None:
            value = model.beam_width
        c = _control(f"{prefix}.{name}", field, list(value) if isinstance(value, tuple) else value)
        if c is not None:
            out.append(c)
    return out


def local_controls(scene) -> list[dict]:
    """The preset, then every ``[local]`` switch at the value the scene resolves it to, each
    marked ``approximation`` or ``mistake`` (``localmodel.config``)."""
    resolved = localmodel.resolve(scene.local)
    fields = schema.Local.model_fields
    preset = _control("local.preset", fields["preset"], scene.local.preset)
    out = [dict(preset, group="preset")] if preset else []
    for name in local_config.OVERRIDABLE:
        c = _control(f"local.{name}", fields[name], getattr(resolved, name))
        if c is None:
            continue
        group = (
            "approximation"
            if name in local_config.APPROXIMATIONS
            else "mistake"
            if name in local_config.MISTAKES
            else "extension"
        )
        c["group"] = group
        c["set"] = getattr(scene.local, name) is not None  # the file sets it (else: the preset's)
        out.append(c)
    return out


def controls(scene) -> dict:
    """Every control of ``scene``, in sections: ``materials`` (per material), ``lights`` (per
    light), ``ambient``, ``camera``, ``local``."""
    return {
        "materials": {name: _model_controls(f"materials.{name}", m) for name, m in scene.materials.items()},
        "lights": [
            {"type": light.type, "controls": _model_controls(f"lights.{i}", light, _LIGHT_SKIP)}
            for i, light in enumerate(scene.lights)
        ],
        "ambient": _model_controls("ambient", scene.ambient),
        "camera": _model_controls("camera", scene.camera, _CAMERA_SKIP),
        "local": local_controls(scene),
    }


def values(scene) -> dict:
    """Every control's key -> its current value (what the page updates after a change)."""
    out = {}
    c = controls(scene)
    groups = [
        *c["materials"].values(),
        *(l["controls"] for l in c["lights"]),
        c["ambient"],
        c["camera"],
        c["local"],
    ]
    for group in groups:
        for control in group:
            out[control["key"]] = control["value"]
    return out
