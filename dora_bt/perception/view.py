"""When not to trust a door measurement, and where to look from instead.

The thesis's pose errors grew at the image edges and at oblique views (§4.1). A
measurement is flagged when

* the leaf touches the image's left or right border (a vertical edge may be missing:
  ``'border'``; its bottom is out of view at most distances, and the floor stands in),
* the leaf's top edge was not in view (its height, and so its centre's height, is a
  prior: ``'top-unseen'``),
* the line of sight meets the leaf at more than ``max_angle_deg`` from its normal
  (``'oblique'``), or
* the camera is farther than ``max_distance`` from the leaf's plane (``'far'``) or nearer
  than ``min_distance`` (``'near'``).

The proposed base pose stands in front of the door's centre on the viewer's side,
facing it, at the distance that brings the whole leaf into the camera's vertical field
of view (never nearer than ``distance``). Poses are (x, y, yaw) in the world frame, m
and rad; ``camera_ahead`` is how far the camera is in front of the base along its
heading (from the caller's odometry, see :func:`check_view`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidSpec
from ..interface import RGBDFrame
from .detection import Detection2D
from .estimation import DoorEstimate

REASONS = ("border", "top-unseen", "oblique", "far", "near")


@dataclass(frozen=True)
class ViewCheck:
    """The verdict on one measurement.

    ``trusted``: no reason to re-measure. ``reasons``: a subset of :data:`REASONS`.
    ``viewing_angle_deg``: between the line of sight (leaf centre to camera) and the
    leaf's normal, in the horizontal plane. ``distance``: camera to the leaf's plane, m. ``proposed_pose``: a
    better base pose (x, y, yaw), or None when trusted.
    """

    trusted: bool
    reasons: tuple[str, ...]
    viewing_angle_deg: float
    distance: float
    proposed_pose: tuple[float, float, float] | None

    def __post_init__(self):
        bad = [r for r in self.reasons if r not in REASONS]
        if bad:
            raise InvalidSpec("ViewCheck", "reasons", bad, f"a subset of {REASONS}")
        if self.trusted != (not self.reasons):
            raise InvalidSpec("ViewCheck", "trusted", self.trusted, "True exactly when there are no reasons")


def viewing_geometry(estimate: DoorEstimate, camera_position: np.ndarray | None = None) -> tuple[float, float]:
    """(horizontal angle between the line of sight and the leaf's normal in degrees,
    the camera's distance from the leaf's plane in m)."""
    cam = estimate.camera_position if camera_position is None else np.asarray(camera_position, float)
    n = estimate.normal_to_viewer
    los = cam - estimate.center
    dist = float(np.dot(los, n))
    # In the horizontal plane: looking down from a camera above the leaf's centre is normal.
    los_h, n_h = los[:2], n[:2] / max(np.linalg.norm(n[:2]), 1e-9)
    cos = np.dot(los_h, n_h) / max(np.linalg.norm(los_h), 1e-9)
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))), abs(dist)


def distance_to_see_leaf(
    estimate: DoorEstimate, frame: RGBDFrame, height: float | None = None, margin_deg: float = 2.0
) -> float:
    """Camera distance (m) from the leaf's plane at which a leaf ``height`` tall (default:
    the estimate's if measured, else 2.4 m, the tallest door expected) fits under the top
    of the image, with the camera at its present height and pitch."""
    K = frame.intrinsics
    cam_z = float(frame.T_world_camera[2, 3])
    top = height if height is not None else (estimate.height if estimate.height_measured else 2.4)
    top = top + 0.05 + float(estimate.center[2] - estimate.height / 2)  # the leaf's bottom
    # Upward angle of the image's top row relative to the optical axis, plus the axis pitch.
    half = np.arctan2(K.cy + 0.5, K.fy)
    pitch = float(np.arcsin(np.clip(frame.T_world_camera[2, 2], -1.0, 1.0)))  # the optical axis's rise
    up = half + pitch - np.radians(margin_deg)
    if up <= np.radians(1.0):
        return float("inf")
    return float(max(top - cam_z, 0.0) / np.tan(up))


def propose_base_pose(estimate: DoorEstimate, distance: float, camera_ahead: float = 0.0) -> tuple[float, float, float]:
    """Base pose (x, y, yaw) with the *camera* ``distance`` m in front of the leaf's
    centre along its viewer-side normal, facing the leaf; ``camera_ahead``: the camera's
    offset in front of the base along the heading."""
    if distance <= 0:
        raise InvalidSpec("propose_base_pose", "distance", distance, "> 0")
    n = estimate.normal_to_viewer.copy()
    n[2] = 0.0
    n /= np.linalg.norm(n)
    xy = estimate.center[:2] + n[:2] * (distance + camera_ahead)
    yaw = float(np.arctan2(-n[1], -n[0]))
    return float(xy[0]), float(xy[1]), yaw


def camera_ahead_of_base(frame: RGBDFrame, base_pose: tuple[float, float, float]) -> float:
    """How far the camera is in front of the base (m, along its heading)."""
    x, y, yaw = base_pose
    d = frame.T_world_camera[:2, 3] - np.array([x, y])
    return float(d @ np.array([np.cos(yaw), np.sin(yaw)]))


def check_view(
    frame: RGBDFrame,
    estimate: DoorEstimate,
    detection: Detection2D | None = None,
    *,
    base_pose: tuple[float, float, float] | None = None,
    max_angle_deg: float = 30.0,
    max_distance: float = 3.6,
    min_distance: float = 1.2,
    border_px: float = 2.0,
    distance: float | None = None,
) -> ViewCheck:
    """Judge ``estimate`` (measured in ``frame``, optionally from ``detection``) and, if
    it is not to be trusted, propose a centred base pose. ``base_pose``: the base's pose
    when ``frame`` was taken (to know the camera's offset; without it the proposal places
    the camera, not the base). ``distance``: the camera distance wanted (default: enough
    to see the whole leaf, at least 2.2 m, at most ``max_distance``)."""
    K = frame.intrinsics
    reasons = []
    border = estimate.touches_border
    if detection is not None:
        border |= bool(
            detection.x0 <= border_px or detection.x1 >= K.width - border_px
        )
    if border:
        reasons.append("border")
    if not estimate.height_measured:
        reasons.append("top-unseen")
    angle, dist = viewing_geometry(estimate, frame.T_world_camera[:3, 3])
    if angle > max_angle_deg:
        reasons.append("oblique")
    if dist > max_distance:
        reasons.append("far")
    if dist < min_distance:
        reasons.append("near")
    proposal = None
    if reasons:
        want = distance
        if want is None:
            want = float(np.clip(distance_to_see_leaf(estimate, frame), 2.2, max_distance))
        ahead = camera_ahead_of_base(frame, base_pose) if base_pose is not None else 0.0
        proposal = propose_base_pose(estimate, want, ahead)
    return ViewCheck(not reasons, tuple(reasons), angle, dist, proposal)
