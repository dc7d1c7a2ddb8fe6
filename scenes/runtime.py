"""Choosing the Mitsuba variant, after checking that Dr.Jit can run on it.

Dr.Jit's LLVM backend JIT-compiles every kernel with the system's libLLVM.
Debian 12's libLLVM 15 and 16 crash it on AVX-512 CPUs ("LLVM ERROR: Cannot
select ... fminimum"), LLVM 19 works. We check the version Dr.Jit found
*before* the first kernel is compiled, and refuse with one line that says how
to fix it instead of letting LLVM abort the process.
"""

from __future__ import annotations

DEFAULT_VARIANT = "llvm_ad_rgb"
MIN_LLVM = (19, 0, 0)
LLVM_FIX = ("install LLVM >= 19 (Debian: `apt-get install -y libllvm19`), "
            "or point DRJIT_LIBLLVM_PATH at a libLLVM.so of version 19 or newer")


def per_variant(define):
    """``define()`` called once per Mitsuba variant, on first use: for classes that derive from
    variant-specific Mitsuba types (``mi.SamplingIntegrator``...), which exist only once a variant
    is set. Returns a function that gives the current variant's result."""
    made: dict[str, object] = {}

    def current():
        import mitsuba as mi

        variant = mi.variant()
        if variant is None:
            raise RuntimeError("no Mitsuba variant is set: call lightcheck.session.start() first")
        if variant not in made:
            made[variant] = define()
        return made[variant]

    current.__doc__ = define.__doc__
    return current


class RuntimeSetupError(RuntimeError):
    """The renderer cannot start on this machine; the message says why and how to fix it."""


def check_llvm() -> tuple[int, int, int]:
    """Return the LLVM version Dr.Jit loaded; raise RuntimeSetupError if it is unusable."""
    import drjit as dr

    version = tuple(dr.detail.llvm_version())
    if version == (0, 0, 0) or version[0] == 0:
        raise RuntimeSetupError(f"Dr.Jit found no libLLVM: {LLVM_FIX}")
    if version < MIN_LLVM:
        found = ".".join(map(str, version))
        raise RuntimeSetupError(
            f"Dr.Jit loaded LLVM {found}, which crashes its LLVM backend here; {LLVM_FIX}")
    return version


def init(variant: str | None = None) -> str:
    """Select the Mitsuba variant (default ``llvm_ad_rgb``) and return its name.

    LLVM variants are checked with :func:`check_llvm` first. Calling it again
    with the same variant is cheap.
    """
    import mitsuba as mi

    variant = variant or DEFAULT_VARIANT
    if variant not in mi.variants():
        raise RuntimeSetupError(
            f"unknown Mitsuba variant {variant!r}; available: {', '.join(mi.variants())}")
    if variant.startswith("llvm"):
        check_llvm()
    if mi.variant() != variant:
        mi.set_variant(variant)
    return variant
