"""The local model's renders of one scene, each distinct (scene, config) rendered and timed once.

The report measures a scene's local model many times: the comparison (the
scene's own ``[local]``), the approximations' ladder, the mistakes' ladder and
the accuracy sweep's local points. Several of these are the same render:

- the ``physical`` rung and the sweep's ``local phong``, each shading rung and the
  sweep's point of that shading, ``+ shadow rays`` and ``local phong + shadow rays``,
  wherever no object sets its own shading (the ladder forces Phong on every object);
- ``classic`` (the approximations' total) and the mistakes' base, where the file
  sets no ``[local] shading``;
- the comparison and whichever rung has the scene's own config.

:class:`LocalRenders` renders each distinct (scene, config) once (cold, then
``repeats`` warm runs: :func:`lightcheck.timing.cold_and_warm`) and gives
every caller the same image and timing; figures against a reference are
kept per (image content, reference, HDR-FLIP or not): a switch that leaves the
image bit-identical (a one-sided test where no back face is seen) costs no figure. The key is the scene's
content as the local model sees it (every key but the texts, ``[expect]`` and
``[glsl]``) and the frozen :class:`lightcheck.localmodel.LocalConfig`.
"""

from __future__ import annotations

import hashlib

import numpy as np

from ..figures import metrics
from ..figures.timing import Timing, cold_and_warm

#: scene keys that do not change the local model's image
_TEXT_KEYS = {"format", "title", "description", "expect", "glsl", "reference"}


def scene_key(scene) -> str:
    """The scene's content as the local model renders it (JSON)."""
    return scene.model_dump_json(exclude=_TEXT_KEYS)


class LocalRenders:
    """The local renders of one scene's measurement, shared by its callers (one stage)."""

    def __init__(self, repeats: int = 3, stage=None):
        self.repeats = repeats
        self._stage = stage
        self._mask = None
        self._images: dict = {}
        self._figures: dict = {}
        self._lent: set = set()  # figures a request without HDR-FLIP may take
        self.rendered = 0  # distinct renders made
        self.reused = 0  # requests answered from an earlier render
        self.figures_reused = 0  # figure requests answered for an equal image

    def stage(self, scene):
        """The shared stage (geometry, camera, film): the same for every variant of the scene's
        lights, shading and config, which the local model applies on top of it."""
        if self._stage is None:
            from lightcheck.scenes import stage as stage_module

            self._stage = stage_module.load(scene)
        return self._stage

    def covered(self, scene):
        """The covered pixels of the shared stage (:func:`lightcheck.scenes.stage.covered_mask`)."""
        if self._mask is None:
            from lightcheck.scenes import stage as stage_module

            self._mask = stage_module.covered_mask(scene, self.stage(scene))
        return self._mask

    def render(self, scene, config) -> tuple:
        """(linear float32 image, :class:`Timing`) of the local model with ``config`` on ``scene``."""
        key = (scene_key(scene), config)
        if key in self._images:
            self.reused += 1
            return self._images[key]
        from lightcheck import localmodel

        renderer = localmodel.Renderer(scene, config=config, stage=self.stage(scene))
        image, timing = cold_and_warm(renderer.render, self.repeats)
        self._images[key] = (image, timing)
        self.rendered += 1
        return image, timing

    def measure(self, scene, config, ref, hdr_flip: bool = False) -> tuple:
        """(image, timing, :class:`metrics.Metrics` against ``ref``, over the covered pixels and
        the full frame), computed once per distinct image content (a request without HDR-FLIP
        gets the figures with it where those were computed: the other figures are the same)."""
        image, timing = self.render(scene, config)
        return image, timing, self.figures(image, ref, self.covered(scene), hdr_flip)

    def figures(self, image, ref, mask, hdr_flip: bool = False, lend: bool = True) -> metrics.Metrics:
        """:func:`metrics.compare` of ``image`` against ``ref`` over ``mask``, once per (image
        content, reference, mask, HDR-FLIP or not): the comparison and the ladder's rung of the
        same config (or a rung whose image equals another's) share one computation.

        A request without HDR-FLIP takes figures computed with it, but not those of a caller
        that passed ``lend=False`` (the comparison: a mistakes' rung whose image is the
        comparison's keeps no HDR-FLIP, as when the comparison computed its own; it takes the
        comparison's other figures, :func:`metrics.without_hdr_flip`, computed once) until a
        ladder's rung asks for them with HDR-FLIP too."""
        # figures belong to the image's content: a rung whose image equals another's (a switch
        # that changes nothing here) gets that image's figures, computed once
        image = np.asarray(image)
        digest = hashlib.blake2b(np.ascontiguousarray(image).tobytes(), digest_size=16).digest()
        where = hashlib.blake2b(np.ascontiguousarray(mask).tobytes(), digest_size=16).digest()
        key = (digest, image.shape, id(ref), where, hdr_flip)
        with_hdr = key[:4] + (True,)
        if not hdr_flip and with_hdr in self._lent:  # the figures with HDR-FLIP hold these
            self.figures_reused += 1
            return self._figures[with_hdr][1]
        if key in self._figures:
            self.figures_reused += 1
            if lend:
                self._lent.add(key)
            return self._figures[key][1]
        if not hdr_flip and with_hdr in self._figures:
            # figures with HDR-FLIP not lent (the comparison's): the same figures without it,
            # exactly what compare(hdr_flip=False) computes, none computed again
            self.figures_reused += 1
            self._figures[key] = (ref, metrics.without_hdr_flip(self._figures[with_hdr][1]))
            if lend:
                self._lent.add(key)
            return self._figures[key][1]
        self._figures[key] = (
            ref,
            metrics.compare(image, ref, hdr_flip=hdr_flip, mask=mask),
        )  # ref kept: id stays unique
        if lend:
            self._lent.add(key)
        return self._figures[key][1]


__all__ = ["LocalRenders", "Timing", "scene_key"]
