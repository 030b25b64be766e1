"""A robot camera's frame as the contract's observation image: any common `sensor_msgs/Image` encoding to
rgb8, centre-cropped to a square (the simulator's camera is square) and resized to the agent's side."""
from __future__ import annotations

import numpy as np

# encoding -> (bytes per pixel, channel order into rgb; None: grey)
ENCODINGS = {"rgb8": (3, (0, 1, 2)), "bgr8": (3, (2, 1, 0)), "rgba8": (4, (0, 1, 2)), "bgra8": (4, (2, 1, 0)),
             "mono8": (1, None), "mono16": (2, None)}


class ImageError(ValueError):
    """A frame the bridge cannot turn into an observation image."""


def to_rgb8(encoding: str, height: int, width: int, step: int, data: bytes, big_endian: bool = False) -> np.ndarray:
    """H x W x 3 uint8 rgb of a raw `sensor_msgs/Image` payload (rows may be padded: `step` bytes each)."""
    if encoding not in ENCODINGS:
        raise ImageError(f"unsupported image encoding '{encoding}' (supported: {', '.join(ENCODINGS)})")
    size, order = ENCODINGS[encoding]
    if height <= 0 or width <= 0 or step < width * size or len(data) < step * height:
        raise ImageError(f"{encoding} image of {width}x{height} (step {step}) cannot hold in {len(data)} bytes")
    rows = np.frombuffer(bytes(data), dtype=np.uint8)[: step * height].reshape(height, step)[:, : width * size]
    if encoding == "mono16":
        grey = rows.reshape(height, width, 2).view(">u2" if big_endian else "<u2")[..., 0]
        return np.repeat((grey >> 8).astype(np.uint8)[..., None], 3, axis=2)
    pixels = rows.reshape(height, width, size)
    if order is None:
        return np.repeat(pixels, 3, axis=2)
    return np.ascontiguousarray(pixels[..., list(order)])


def square(image: np.ndarray, side: int) -> np.ndarray:
    """Centre crop to a square, then nearest-neighbour resize to side x side."""
    h, w = image.shape[:2]
    s = min(h, w)
    top, left = (h - s) // 2, (w - s) // 2
    crop = image[top: top + s, left: left + s]
    idx = (np.arange(side) * s) // side
    return np.ascontiguousarray(crop[idx][:, idx])
