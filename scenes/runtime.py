"""Choosing the Mitsuba variant, after checking that Dr.Jit can run on it.

Dr.Jit's LLVM backend JIT-compiles every kernel with the system's libLLVM.
Debian 12's libLLVM 15 and 16 crash it on AVX-512 CPUs ("LLVM ERROR: Cannot
select ... fminimum"), LLVM 19 works. We check the version Dr.Jit found
*before* the first kernel is compiled, and refuse with one line that says how
to fix it instead of letting LLVM abort the process.
"""

from __future__ import annotations

import os

DEFAULT_VARIANT = "llvm_ad_rgb"

#: The variants both renderers run on: JIT-compiled (Dr.Jit's LLVM or CUDA backend), with AD
#: types, RGB. The local model is vectorised Dr.Jit code over whole images (no ``scalar_*``) and
#: shades RGB triples (no ``*_spectral`` or ``*_mono``); other variants are refused in one line.
SUPPORTED_VARIANTS = ("llvm_ad_rgb", "cuda_ad_rgb")
CUDA_FIX = "cuda_ad_rgb needs an NVIDIA GPU and its driver; use --variant llvm_ad_rgb"
MIN_LLVM = (19, 0, 0)
LLVM_FIX = (
    "install LLVM >= 19 (Debian: `apt-get install -y libllvm19`), "
    "or point DRJIT_LIBLLVM_PATH at a libLLVM.so of version 19 or newer"
)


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


#: The address space lightcheck needs for a small scene on 2 cores, and per further core
#: (Dr.Jit's and llvmpipe's threads), measured (docs/limits.md, "Memory").
NEEDS_ADDRESS_SPACE_MB, PER_CORE_MB = 1300, 60


def address_space_limit() -> int | None:
    """This process's address-space limit (soft ``RLIMIT_AS``) in bytes, or None if unlimited."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):
        return None
    return None if soft == resource.RLIM_INFINITY else soft


def needed_address_space() -> int:
    """The address space (bytes) lightcheck needs on this machine: :data:`NEEDS_ADDRESS_SPACE_MB`
    plus :data:`PER_CORE_MB` for each core beyond 2."""
    cores = os.cpu_count() or 2
    return (NEEDS_ADDRESS_SPACE_MB + PER_CORE_MB * max(0, cores - 2)) << 20


def short_of_memory(limit: int, what: str) -> str:
    """The one line for a start that failed under an address-space limit of ``limit`` bytes."""
    return (
        f"cannot start under an address-space limit of {limit >> 20} MB (ulimit -v): {what}; "
        f"lightcheck needs about {NEEDS_ADDRESS_SPACE_MB} MB, plus {PER_CORE_MB} MB per core "
        "beyond 2 (docs/limits.md)"
    )


def check_llvm() -> tuple[int, int, int]:
    """Return the LLVM version Dr.Jit loaded; raise RuntimeSetupError if it is unusable."""
    import drjit as dr

    version = tuple(dr.detail.llvm_version())
    limit = address_space_limit()
    if version[0] <= 0 and limit is not None:  # LLVM did not start: most likely the limit
        raise RuntimeSetupError(short_of_memory(limit, "Dr.Jit could not start LLVM"))
    if version == (0, 0, 0) or version[0] == 0:
        raise RuntimeSetupError(f"Dr.Jit found no libLLVM: {LLVM_FIX}")
    if version < MIN_LLVM:
        found = ".".join(map(str, version))
        raise RuntimeSetupError(
            f"Dr.Jit loaded LLVM {found}, which crashes its LLVM backend here; {LLVM_FIX}"
        )
    return version


def usable_variants() -> list[str]:
    """The supported variants this machine can run: llvm_ad_rgb (if Dr.Jit's LLVM is usable) and
    cuda_ad_rgb (if Dr.Jit found a CUDA device)."""
    import drjit as dr

    usable = []
    try:
        check_llvm()
        usable.append("llvm_ad_rgb")
    except RuntimeSetupError:
        pass
    if dr.has_backend(dr.JitBackend.CUDA):
        usable.append("cuda_ad_rgb")
    return usable


def check_variant(variant: str) -> None:
    """Raise RuntimeSetupError (one line: why, and what to use) unless ``variant`` runs here."""
    import drjit as dr

    if variant not in SUPPORTED_VARIANTS:
        what = (
            "scalar variants are not supported (the local model is vectorised Dr.Jit code)"
            if variant.startswith("scalar")
            else "spectral and mono variants are not supported (both renderers shade RGB)"
            if "spectral" in variant or "mono" in variant
            else "not a Mitsuba variant lightcheck knows"
        )
        usable = ", ".join(usable_variants()) or "none on this machine"
        raise RuntimeSetupError(f"variant {variant!r}: {what}; use one of: {usable}")
    import mitsuba as mi

    if variant not in mi.variants():
        raise RuntimeSetupError(
            f"variant {variant!r} is not compiled into this Mitsuba build ({mi.__version__})"
        )
    if variant.startswith("llvm"):
        check_llvm()
    elif variant.startswith("cuda") and not dr.has_backend(dr.JitBackend.CUDA):
        raise RuntimeSetupError(f"Dr.Jit found no CUDA device: {CUDA_FIX}")


def init(variant: str | None = None) -> str:
    """Select the Mitsuba variant (default ``llvm_ad_rgb``) and return its name.

    The variant is checked first (:func:`check_variant`: supported, and its
    backend usable here). Calling it again with the same variant is cheap.
    """
    import mitsuba as mi

    variant = variant or DEFAULT_VARIANT
    if mi.variant() == variant:
        return variant
    check_variant(variant)
    mi.set_variant(variant)
    return variant
