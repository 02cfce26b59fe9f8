"""Where a plane measured earlier is now: the robot's check of its odometry against the door.

A door's face measured from afar, in the robot's odometry frame, is where the robot
will look for it after driving up to it. If the wheels slipped on the way, the
odometry frame has drifted and the face is somewhere else in it: nearer or farther,
turned. :func:`observe_plane_near` measures the vertical plane seen near where the
face is expected; the difference is the drift (along the normal and in yaw; along the
plane, a plane shows nothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..interface import RGBDFrame
from .planes import block_cloud, depth_sigma, ransac_plane


@dataclass(frozen=True)
class PlaneOffset:
    """The plane seen vs the one expected: ``offset`` (m, along the expected normal, > 0
    towards the viewer: the face is nearer than expected), ``yaw`` (rad, about +z, from the
    expected normal to the seen one), ``point``/``normal`` (the seen plane, world) and
    ``support`` (depth blocks on it)."""

    offset: float
    yaw: float
    point: np.ndarray
    normal: np.ndarray
    support: int


def observe_plane_near(frame: RGBDFrame, center: np.ndarray, normal_to_viewer: np.ndarray, half_width: float,
                       band: float = 0.25, min_support: int = 40) -> PlaneOffset | None:
    """The vertical plane through the depth blocks within ``band`` m of the expected plane
    (``center``, ``normal_to_viewer``) and within ``half_width`` m of ``center`` along it,
    0.2-1.9 m above the floor; None if too few blocks lie on one."""
    n0 = np.array([normal_to_viewer[0], normal_to_viewer[1], 0.0])
    n0 /= np.linalg.norm(n0)
    along = np.array([-n0[1], n0[0], 0.0])
    cloud = block_cloud(frame)
    p = cloud.p_world
    q = p - np.asarray(center, dtype=float)
    keep = (np.abs(q @ n0) < band) & (np.abs(q @ along) < half_width) & (p[:, 2] > 0.2) & (p[:, 2] < 1.9)
    if keep.sum() < min_support:
        return None
    fit = ransac_plane(p[keep], 2 * depth_sigma(cloud.z[keep]) + 0.01, vertical=True)
    if fit is None or fit[2].sum() < min_support:
        return None
    c, n, inliers = fit
    if n @ n0 < 0:
        n = -n
    offset = float((c - center) @ n0)
    yaw = float(np.arctan2(n0[0] * n[1] - n0[1] * n[0], n0 @ n))
    return PlaneOffset(offset, yaw, c, n, int(inliers.sum()))
