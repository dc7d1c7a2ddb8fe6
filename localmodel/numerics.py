"""Guarded vector maths: the hard cases stay finite.

Dr.Jit's ``normalize(0)`` is NaN and ``power(x, s)`` with an array exponent is
``exp2(s * log2(x))``, so ``power(0, 0)`` is NaN too. Every division by a
length in the local model goes through these helpers.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

#: Lengths at or below this count as zero.
TINY = 1e-30


#: Scale factors stay at or below this: Dr.Jit's kernels flush subnormals to zero, so 1/m
#: must stay above 1.2e-38 (m <= 2^125 = 4.3e37 keeps it at 2.4e-38).
HUGE = 2.0**125


def _scale(m):
    """m clipped to [TINY, HUGE]: v / _scale(m) neither overflows nor flushes to zero."""
    # the upper clip: 1/m for m > 8.5e37 is subnormal, which the kernels flush to 0
    return dr.clip(m, TINY, HUGE)


def safe_normalize(v, fallback):
    """v / |v|, or ``fallback`` where |v| is 0 or not finite.

    The vector is first divided by its largest component (clipped to
    [1e-30, 2^125]), so |v| neither overflows (a light at 1e20) nor underflows
    (a light at 1e-30) in float32.
    """
    m = dr.maximum(dr.maximum(dr.abs(v.x), dr.abs(v.y)), dr.abs(v.z))
    u = v * dr.rcp(_scale(m))
    length = dr.norm(u)
    ok = (m > TINY) & (length > 0) & dr.isfinite(length)
    return dr.select(ok, u * dr.rcp(length), fallback)


#: Squared lengths at or below this count as zero in :func:`unit`.
TINY_SQUARED = 1e-30


def unit(v, fallback):
    """v / |v| for a vector of modest length (|v| <= ~1e15), or ``fallback`` where |v| ~ 0.

    The cheap form for an interpolated normal (|v| <= 1) or a sum of two unit
    vectors (|v| <= 2), where |v|^2 can neither overflow nor lose its digits.
    """
    n2 = dr.squared_norm(v)
    return dr.select(n2 > TINY_SQUARED, v * dr.rsqrt(n2), fallback)


def safe_length(v):
    """|v| without overflow or underflow in the squares (scaled by the largest component)."""
    c = _scale(dr.maximum(dr.maximum(dr.abs(v.x), dr.abs(v.y)), dr.abs(v.z)))
    return c * dr.norm(v * dr.rcp(c))


#: Integer exponents up to this are computed by repeated squaring (about log2(s) multiplies).
MAX_SQUARING_EXPONENT = 65536


def param(kind, value):
    """A scene value (a Python number or tuple) as a kernel parameter of type ``kind``.

    Dr.Jit writes a plain number into a kernel's code as a literal, so every new value
    (a lab slider, a sweep, a fit) compiles a new kernel. An opaque value is passed to
    the kernel instead: a new value reuses the compiled kernel. What the scene calls
    for (which terms, lights, models) stays traced; its values are parameters. A value
    that is a Dr.Jit array already (a fit's differentiable one) is used as it is.
    """
    if dr.is_array_v(value):
        return kind(value)
    return dr.opaque(kind, value)


def safe_pow(x, s, bits: int = 0):
    """x^s for x >= 0, with 0^s := 0 and x^0 := 1 for x > 0 (the limit s -> 0 at fixed x).

    An array ``s`` (one shininess per material) is exp2(s * log2(x)), valid
    for any float s >= 0, 1e6 included; x = 1 gives exactly 1 for every s.
    With ``bits`` > 0, ``s`` holds whole numbers below 2^bits and x^s is repeated
    squaring on the bits of s (``bits`` squarings, the exponent a kernel parameter;
    the very multiplies of ``dr.power(x, int(s))``, so the same result to the last bit).
    A Python number ``s`` that is a whole number is traced as repeated
    squaring (~10 operations rather than ~100); for s >= 1 that
    already gives 0^s = 0, so only s = 0 needs the select.
    """
    x = mi.Float(x)
    if bits:
        n, power, p = mi.UInt32(s), x, mi.Float(1.0)
        for bit in range(bits):
            p = dr.select((n & (1 << bit)) != 0, p * power, p)
            if bit + 1 < bits:
                power = power * power
    elif isinstance(s, (int, float)) and float(s).is_integer() and 0 <= s <= MAX_SQUARING_EXPONENT:
        if s >= 1:
            return dr.power(x, int(s))
        p = dr.power(x, 0)
    else:
        p = dr.exp2(s * dr.log2(dr.maximum(x, TINY)))
    return dr.select(x > 0, p, 0.0)
