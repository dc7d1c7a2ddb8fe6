"""``import lightcheck.reference.plugins``: registers lightcheck's Mitsuba plugins
(``lc_phong``, ``lc_blinnphong``, ``lc_gltf``, ``lc_direct``) for the variant set, so that
``mi.load_file`` reads a scene written by ``lightcheck export --mitsuba`` (docs/export.md).
Set the variant first (``mi.set_variant("llvm_ad_rgb")``); :func:`register` again after
changing it."""

from __future__ import annotations

from . import bsdfs, emitter_sum, microfacet


def register() -> None:
    """Register every lightcheck plugin for the current variant (idempotent)."""
    bsdfs.register()
    microfacet.register()
    emitter_sum.register()


register()
