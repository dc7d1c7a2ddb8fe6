"""The linear pixels beside the page (lightcheck.report.hdr): float16 in an RGB PNG, in a script."""

from __future__ import annotations

import base64
import io
import json
import re

import numpy as np
import pytest

from lightcheck.report import hdr


def _image(seed=0, shape=(9, 13, 3)):
    rng = np.random.default_rng(seed)
    img = rng.lognormal(mean=-1.0, sigma=2.0, size=shape).astype(np.float32)  # 1e-4 .. 1e2
    img[0, 0] = 0.0
    img[0, 1] = 5.5  # a highlight above display white
    return img


def test_the_round_trip_is_float16_exactly():
    img = _image()
    back = hdr.decode_png(hdr.encode_png(img))
    assert back.shape == img.shape and back.dtype == np.float32
    assert np.array_equal(back, img.astype(np.float16).astype(np.float32))
    normal = img > 6.2e-5  # float16's normal range: relative error at most 2^-11
    assert np.max(np.abs(back[normal] - img[normal]) / img[normal]) <= 2.0**-11


def test_the_png_layout_high_bytes_on_top_no_alpha_no_colour_chunk():
    from PIL import Image

    img = _image(1, (4, 5, 3))
    data = hdr.encode_png(img)
    png = Image.open(io.BytesIO(data))
    assert png.mode == "RGB" and png.size == (5, 8)  # W x 2H
    planes = np.asarray(png)
    words = img.astype(np.float16).view(np.uint16)
    assert np.array_equal(planes[:4], words >> 8) and np.array_equal(planes[4:], words & 0xFF)
    # no chunk that would make a browser change the bytes (colour management)
    for chunk in (b"gAMA", b"sRGB", b"iCCP", b"cHRM", b"tRNS"):
        assert chunk not in data, chunk


def test_values_a_half_cannot_hold():
    img = np.array([[[np.nan, -1.0, 1e6], [np.inf, 65504.0, 1e-9]]], dtype=np.float32)
    back = hdr.decode_png(hdr.encode_png(img))
    assert back.tolist() == [[[0.0, 0.0, 65504.0], [65504.0, 65504.0, 0.0]]]


def test_the_script_hands_the_png_to_the_page(tmp_path):
    img = _image(2, (6, 7, 3))
    rel = hdr.write(tmp_path, "scenes/x", "local", img)
    assert rel == "scenes/x/local.hdr.js"
    text = (tmp_path / "local.hdr.js").read_text(encoding="ascii")
    m = re.fullmatch(r'lcHdr\(("[^"]*"), (\d+), (\d+), "([A-Za-z0-9+/=]+)"\);\n', text)
    assert m, text[:120]
    assert json.loads(m.group(1)) == rel and (int(m.group(2)), int(m.group(3))) == (7, 6)
    assert np.array_equal(
        hdr.decode_png(base64.b64decode(m.group(4))), img.astype(np.float16).astype(np.float32)
    )


@pytest.mark.parametrize("shape", [(1, 1, 3), (3, 2, 4)])
def test_odd_shapes_and_an_alpha_channel(shape):
    img = np.full(shape, 0.25, dtype=np.float32)
    back = hdr.decode_png(hdr.encode_png(img))
    assert back.shape == shape[:2] + (3,) and np.all(back == 0.25)
