"""Camera frames of every supported encoding become the same rgb8 image; bad frames say why."""
from __future__ import annotations

import numpy as np
import pytest

from arm_bridge.camera import ImageError, square, to_rgb8

RGB = np.random.default_rng(0).integers(0, 256, (4, 6, 3), dtype=np.uint8)


@pytest.mark.parametrize("encoding, pixels", [
    ("rgb8", RGB), ("bgr8", RGB[..., ::-1]),
    ("rgba8", np.dstack([RGB, np.full((4, 6), 255, np.uint8)])),
    ("bgra8", np.dstack([RGB[..., ::-1], np.zeros((4, 6), np.uint8)])),
])
def test_colour_encodings_become_rgb(encoding, pixels):
    data = np.ascontiguousarray(pixels).tobytes()
    assert np.array_equal(to_rgb8(encoding, 4, 6, 6 * pixels.shape[2], data), RGB)


def test_padded_rows_and_grey_images():
    grey = RGB[..., 0]
    padded = np.zeros((4, 8), np.uint8)
    padded[:, :6] = grey
    out = to_rgb8("mono8", 4, 6, 8, padded.tobytes())
    assert out.shape == (4, 6, 3) and np.array_equal(out[..., 2], grey)
    deep = (grey.astype("<u2") << 8) | 7
    assert np.array_equal(to_rgb8("mono16", 4, 6, 12, deep.tobytes())[..., 0], grey)
    assert np.array_equal(to_rgb8("mono16", 4, 6, 12, deep.astype(">u2").tobytes(), big_endian=True)[..., 0], grey)


def test_unsupported_or_short_frames_are_refused_with_the_reason():
    with pytest.raises(ImageError, match="unsupported image encoding 'yuv422'"):
        to_rgb8("yuv422", 4, 6, 12, bytes(48))
    with pytest.raises(ImageError, match="cannot hold"):
        to_rgb8("rgb8", 4, 6, 18, bytes(50))


def test_square_crops_the_centre_then_resizes():
    wide = np.zeros((4, 8, 3), np.uint8)
    wide[:, 2:6] = 200           # the centre square
    out = square(wide, 2)
    assert out.shape == (2, 2, 3) and (out == 200).all()
