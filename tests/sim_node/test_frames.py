import numpy as np
import pytest
from PIL import Image

from sim_node import frames


def test_png_round_trip(tmp_path):
    img = np.random.default_rng(0).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    paths = frames.save_frames(tmp_path / "episode", [img, img[::-1]])
    assert [p.name for p in paths] == ["step_000.png", "step_001.png"]
    with Image.open(paths[1]) as png:
        assert png.format == "PNG" and png.mode == "RGB"
        assert np.array_equal(np.asarray(png), img[::-1])
    with pytest.raises(ValueError):
        frames.encode_png(img[:, :, 0])
