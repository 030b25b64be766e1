"""Episode frames as PNG files, so a reader (or a bag-less debug session) can see what a policy did.

Pillow, a dependency already (the VLM image processor needs it), does the encoding.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image


def encode_png(image: np.ndarray) -> bytes:
    """HxWx3 uint8 rgb -> PNG bytes, at the best compression: frames are kept, not streamed.

    Other shapes are refused rather than handed on, since Pillow would write them as grey or RGBA images.
    """
    img = np.ascontiguousarray(image, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an HxWx3 image, got shape {img.shape}")
    buffer = io.BytesIO()
    Image.fromarray(img).save(buffer, format="PNG", compress_level=9)
    return buffer.getvalue()


def save_png(path: str | Path, image: np.ndarray) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(encode_png(image))
    return path


def save_frames(directory: str | Path, frames: list[np.ndarray], prefix: str = "step") -> list[Path]:
    """One PNG per observation, numbered by step so the files sort in episode order."""
    return [save_png(Path(directory) / f"{prefix}_{i:03d}.png", f) for i, f in enumerate(frames)]
