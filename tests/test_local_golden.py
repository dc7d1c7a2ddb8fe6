"""Golden images of the local model: any change to its output is noticed.

The local model is deterministic, so each library scene's render at the test
resolution must equal ``tests/golden/local/<scene>.exr`` to a tight
tolerance (``result.GOLDEN_RTOL``/``GOLDEN_ATOL``, at most 0.1% of the
pixels outside it) -- even where a change still passes the reference
thresholds of ``test_library_thresholds.py``. A change you meant: run
``scripts/update_test_references.py --local`` and say so in the commit.
"""

from __future__ import annotations

import numpy as np
import pytest

import library_suite as suite
from lightcheck.store import goldens

SUITE = suite.suite_scenes()
IDS = [suite.suite_id(p) for p in SUITE]


@pytest.mark.parametrize("path", SUITE, ids=IDS)
def test_local_render_matches_its_golden(path):
    g = suite.goldens(path)
    assert g.local.is_file(), (
        f"missing {g.local.relative_to(suite.ROOT)}: run scripts/update_test_references.py --local"
    )
    check = goldens.check(suite.local_render(path), g.local)
    assert check.passed, (
        f"{check.describe()}\nif the change is meant: "
        f"scripts/update_test_references.py --local {suite.suite_id(path)}"
    )


def test_the_golden_check_notices_a_small_change():
    path = SUITE[IDS.index("diffuse_sphere")]
    image = suite.local_render(path).copy()
    g = suite.goldens(path)
    assert goldens.check(image, g.local).passed
    lit = image.max(axis=-1) > 0.05
    image[lit] *= 1.002  # 0.2% brighter: invisible, far under any SSIM threshold
    check = goldens.check(image, g.local)
    assert not check.passed and check.share_outside > 0.1
    assert "FAIL" in check.describe()


def test_the_golden_check_tolerates_float_rounding():
    path = SUITE[IDS.index("diffuse_sphere")]
    image = suite.local_render(path)
    jitter = image * (1 + np.float32(2e-6) * np.sign(np.sin(np.arange(image.size)))).reshape(image.shape)
    assert goldens.check(jitter.astype(np.float32), suite.goldens(path).local).passed
