"""Speckle hole filling for depth images (OpenCV), as a depth camera's driver offers it.

A depth camera drops single pixels for many reasons (a weak return, interference, dust):
the dropped pixels read 0. Perception's plane fits want most pixels of a region valid,
so a speckled image looks like no door at all. :func:`fill_speckle_holes` fills a dropped
pixel from its 3x3 neighbours when enough of them are valid and they agree (one smooth
surface); the bands that the noise model drops along depth edges, and anything out of
range, stay dropped: their neighbourhoods are mostly empty, or straddle a step.
"""

from __future__ import annotations

import cv2
import numpy as np

_KERNEL = np.ones((3, 3), np.float32)


def fill_speckle_holes(depth: np.ndarray, min_valid: int = 5, passes: int = 2, step: float = 0.1) -> np.ndarray:
    """``depth`` (H, W float32, m, 0 = no return) with isolated holes filled.

    A hole is filled with the mean of its valid 3x3 neighbours when at least
    ``min_valid`` of the 8 are valid and their spread is under ``max(5 cm, step * z)`` (a
    D435i's own noise is 2 % of z at 2 m, 4 % at 4 m: a real step is wider).
    ``passes`` repeats it (a pair of adjacent holes fills in two)."""
    out = np.asarray(depth, dtype=np.float32)
    for _ in range(passes):
        valid = (out > 0).astype(np.float32)
        holes = valid == 0
        if not holes.any():
            break
        count = cv2.filter2D(valid, -1, _KERNEL, borderType=cv2.BORDER_CONSTANT)
        total = cv2.filter2D(out, -1, _KERNEL, borderType=cv2.BORDER_CONSTANT)
        high = cv2.dilate(out, _KERNEL)
        low = cv2.erode(np.where(out > 0, out, np.float32(np.inf)), _KERNEL)
        mean = total / np.maximum(count, 1.0)
        fill = holes & (count >= min_valid) & (high - low < np.maximum(0.05, step * mean))
        if not fill.any():
            break
        out = out.copy()
        out[fill] = mean[fill]
    return out
