"""The 2-D detection every detector returns, and the detector interface.

Boxes are in *continuous* image pixel coordinates of the frame's RGB image: (0, 0) is
the top-left corner of the top-left pixel, x to the right, y down, so a box covering
the whole W x H image is (0, 0, W, H) and pixel (u, v) spans [u, u + 1) x [v, v + 1).
Every detector (YOLO, the geometric RGB-D detector) returns the same type, so the 3-D
estimation downstream does not care which one found the door.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import InvalidSpec
from ..interface import RGBDFrame


@dataclass(frozen=True, eq=False)
class Detection2D:
    """One detected object in an image.

    ``label`` is the class name: ``'door'`` or ``'handle'`` after filtering (a YOLO
    model may also name ``'cabinet door'`` or ``'refrigerator door'``). ``score`` is the
    detector's confidence in [0, 1]. ``x0, y0, x1, y1`` are the box corners in pixels
    (see the module docstring), ``x0 <= x1`` and ``y0 <= y1``. ``mask`` is an (H, W)
    bool image of the object's pixels for detectors that segment, else None.
    """

    label: str
    score: float
    x0: float
    y0: float
    x1: float
    y1: float
    mask: np.ndarray | None = None

    def __post_init__(self):
        if not 0.0 <= self.score <= 1.0:
            raise InvalidSpec("Detection2D", "score", self.score, "in [0, 1]")
        if not (self.x0 <= self.x1 and self.y0 <= self.y1):
            raise InvalidSpec("Detection2D", "box", self.box.tolist(), "x0 <= x1 and y0 <= y1")
        if self.mask is not None and (self.mask.ndim != 2 or self.mask.dtype != bool):
            shape = f"{self.mask.dtype} {self.mask.shape}"
            raise InvalidSpec("Detection2D", "mask", shape, "an (H, W) bool array")

    @property
    def box(self) -> np.ndarray:
        """(x0, y0, x1, y1) in pixels, shape (4,)."""
        return np.array([self.x0, self.y0, self.x1, self.y1])

    @property
    def center(self) -> np.ndarray:
        """Box centre (u, v) in pixels, shape (2,)."""
        return np.array([(self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2])


@runtime_checkable
class Detector(Protocol):
    """Anything that finds doors and handles in an RGB-D frame."""

    def detect(self, frame: RGBDFrame) -> list[Detection2D]:
        """Detections in ``frame``, best score first."""
        ...
