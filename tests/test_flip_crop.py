"""FLIP on the box where two images differ (``imaging.flip_map``) is FLIP on the whole frame.

The crop saves the report's FLIP and HDR-FLIP time where a rung or the reference differs
from its counterpart in part of the frame only; it must not move a single bit of a map or a
mean (docs/benchmarks.md, "The cold report's schedule").
"""

from __future__ import annotations

import flip_evaluator
import numpy as np
import pytest

from crop_helpers import PLACES, patch
from lightcheck.figures import metrics
from lightcheck.scenes import imaging

HDR_PARAMS = {"startExposure": -2.0, "stopExposure": 3.5, "numExposures": 6}


def _whole(reference, test, hdr: bool, params: dict):
    """flip_evaluator on the whole frame, as lightcheck called it before the crop."""
    errmap, mean, _ = flip_evaluator.evaluate(
        reference, test, "HDR" if hdr else "LDR", inputsRGB=not hdr, applyMagma=False, parameters=dict(params)
    )
    return float(mean), errmap[..., 0]


def _pair(rng, shape, where, size, scale):
    """A random image and a copy with a random patch of ``size`` around ``where`` changed."""
    height, width = shape
    reference = (rng.random((height, width, 3), dtype=np.float32) * scale).astype(np.float32)
    test = reference.copy()
    rows, cols = patch(shape, where, size)
    test[rows, cols] = rng.random(test[rows, cols].shape, dtype=np.float32) * scale
    return reference, test


@pytest.mark.parametrize("hdr", [False, True], ids=["LDR", "HDR"])
@pytest.mark.parametrize("where,size", PLACES)
def test_the_cropped_flip_is_bit_identical_to_the_whole_frame(hdr, where, size):
    rng = np.random.default_rng(abs(hash((where, size, hdr))) % 2**32)
    reference, test = _pair(rng, (216, 384), where, size, 4.0 if hdr else 1.0)
    params = HDR_PARAMS if hdr else {}
    mean, errmap = imaging.flip_map(reference, test, hdr=hdr, parameters=params)
    whole_mean, whole_map = _whole(reference, test, hdr, params)
    assert errmap.dtype == np.float32 and errmap.shape == (216, 384)
    assert np.array_equal(errmap, whole_map)
    assert mean == whole_mean
    assert whole_mean > 0  # the pair differs: the test compares something


def test_a_narrower_margin_would_change_the_map():
    """The reach is tight: with the margin of a reach one pixel shorter the maps differ, so
    FLIP_REACH is FLIP's own (a flip_evaluator with wider filters fails the test above)."""
    rng = np.random.default_rng(7)
    reference, test = _pair(rng, (120, 160), (60, 80), (9, 9), 1.0)
    whole_mean, whole_map = _whole(reference, test, False, {})
    _, exact = imaging.flip_map(reference, test, hdr=False, parameters={})
    assert np.array_equal(exact, whole_map)
    narrow = imaging.FLIP_REACH - 1
    rows, cols = np.nonzero(np.any(reference != test, axis=-1))
    box = (
        slice(rows.min() - 2 * narrow, rows.max() + 1 + 2 * narrow),
        slice(cols.min() - 2 * narrow, cols.max() + 1 + 2 * narrow),
    )
    cropped, _, _ = flip_evaluator.evaluate(
        np.ascontiguousarray(reference[box]),
        np.ascontiguousarray(test[box]),
        "LDR",
        applyMagma=False,
        parameters={},
    )
    assert not np.array_equal(cropped[..., 0], whole_map[box])


def test_identical_images_are_flips_own_zero():
    rng = np.random.default_rng(3)
    image = rng.random((40, 52, 3), dtype=np.float32)
    for hdr, params in ((False, {}), (True, HDR_PARAMS)):
        mean, errmap = imaging.flip_map(image, image.copy(), hdr=hdr, parameters=params)
        whole_mean, whole_map = _whole(image, image.copy(), hdr, params)
        assert mean == whole_mean == 0.0
        assert np.array_equal(errmap, whole_map) and not errmap.any()


def test_the_metrics_figures_are_the_whole_frames_on_a_small_image_with_a_masked_range():
    """metrics.compare (the report's figures: LDR-FLIP, HDR-FLIP with the exposure range from
    the reference's covered pixels) on a 48x36 pair differing at the frame's edge."""
    rng = np.random.default_rng(11)
    reference, test = _pair(rng, (36, 48), (35, 47), (6, 10), 3.0)
    mask = np.zeros((36, 48), dtype=bool)
    mask[10:30, 12:40] = True
    m = metrics.compare(test, reference, mask=mask)
    exposures = metrics.hdr_exposures(reference, mask)
    params = {
        "startExposure": exposures.start,
        "stopExposure": exposures.stop,
        "numExposures": exposures.count,
    }
    hdr_mean, hdr_map = _whole(np.maximum(reference, 0), np.maximum(test, 0), True, params)
    ldr_mean, ldr_map = _whole(imaging.to_srgb(reference), imaging.to_srgb(test), False, {})
    assert np.array_equal(m.hdr_flip_map, hdr_map) and m.full.hdr_flip == hdr_mean
    assert np.array_equal(m.flip_map, ldr_map) and m.full.flip == ldr_mean
    assert m.covered.hdr_flip == imaging.covered_mean(hdr_map, mask)
