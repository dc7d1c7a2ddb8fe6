"""Deliberate bugs in the local model, to prove the scene suite catches real regressions.

Each fault replaces one function of ``localmodel`` with the wrong version a
student (or a refactoring) would write. They are applied by monkeypatching
module attributes, which the local model looks up each time it traces a
kernel; Dr.Jit then compiles a new kernel for the changed code.

| fault | the bug |
| --- | --- |
| ``reflect_sign``       | R = L - 2(N.L)N instead of 2(N.L)N - L: the Phong highlight points away |
| ``n_dot_l_sign``       | N.L with the wrong sign: lit where the surface faces away from the light |
| ``lost_normalization`` | (s+2)/2 and (s+8)/8 dropped from the normalized specular |
| ``model_normal_matrix``| normals transformed by M instead of (M^T)^-1 |
| ``no_inverse_square``  | the 1/d^2 falloff of point and spot lights dropped |
"""

from __future__ import annotations

import contextlib

import drjit as dr
import mitsuba as mi


def _reflect_wrong_sign(l, n):
    return l - 2.0 * dr.dot(n, l) * n


def _direct_wrong_sign(material, n, l, v, frame):
    from lightcheck.localmodel import illumination

    n_dot_l = -dr.dot(n, l)
    result = material.kd * dr.maximum(n_dot_l, 0.0)
    if frame.has_specular:
        result += illumination.specular(material, n, l, v, n_dot_l, frame)
    return result


def _no_normalization(shininess):
    return shininess * 0.0 + 1.0


def _model_normal_matrix(a, kind="inverse-transpose", renormalize=True):
    return a


def _no_falloff(distance):
    return mi.Float(1.0) + distance * 0.0


#: name -> (what it breaks, [(module, attribute, replacement)])
FAULTS = {
    "reflect_sign": (
        "sign error in the reflection vector: R = L - 2(N.L)N",
        [("lightcheck.localmodel.terms", "reflect", _reflect_wrong_sign)],
    ),
    "n_dot_l_sign": (
        "sign error in N.L (lit from behind)",
        [("lightcheck.localmodel.illumination", "direct", _direct_wrong_sign)],
    ),
    "lost_normalization": (
        "specular normalization (s+2)/2, (s+8)/8 lost",
        [
            ("lightcheck.localmodel.terms", "phong_normalization", _no_normalization),
            ("lightcheck.localmodel.terms", "blinn_phong_normalization", _no_normalization),
        ],
    ),
    "model_normal_matrix": (
        "normal matrix M instead of (M^T)^-1",
        [
            ("lightcheck.localmodel.frame", "normal_matrix", _model_normal_matrix),
            ("lightcheck.localmodel.flat", "normal_matrix", _model_normal_matrix),
        ],
    ),
    "no_inverse_square": (
        "1/d^2 attenuation dropped",
        [("lightcheck.localmodel.lights", "inverse_square", _no_falloff)],
    ),
}


def patches(name: str):
    """The (module object, attribute, replacement) triples of fault ``name``."""
    import importlib

    out = []
    for module, attr, replacement in FAULTS[name][1]:
        mod = importlib.import_module(module)
        if not hasattr(mod, attr):  # the local model was refactored: the fault must follow
            raise AttributeError(f"fault {name}: {module}.{attr} no longer exists")
        out.append((mod, attr, replacement))
    return out


@contextlib.contextmanager
def injected(name: str):
    """Apply fault ``name`` for the duration of the block (outside pytest's monkeypatch)."""
    saved = []
    try:
        for mod, attr, replacement in patches(name):
            saved.append((mod, attr, getattr(mod, attr)))
            setattr(mod, attr, replacement)
        yield
    finally:
        for mod, attr, original in reversed(saved):
            setattr(mod, attr, original)
