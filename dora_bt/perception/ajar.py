"""A leaf left ajar: how far it stands open, and which way, from the leaf against the map.

A closed leaf lies in its wall. One left ajar is turned about its hinge out of it, towards
the side it opens to: its free (latch) edge stands in front of the wall for a door that
opens towards the viewer (pull), behind it for one that opens away (push). The leaf's
measured plane says how far it is turned but not which way; the recess test of
:func:`~dora_bt.perception.estimation.estimate_door_from_detection`, made for a leaf in its
casing, reads an ajar leaf the wrong way round. The map the robot navigates by shows the
wall, so the side comes from where the free edge stands against it.

numpy only: the map is the robot's :class:`~dora_bt.interface.OccupancyGrid`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .estimation import DoorEstimate, EstimatorConfig

Z_UP = np.array([0.0, 0.0, 1.0])

AJAR_DEG = 4.0
"""A leaf turned more than this (deg) from its wall is open, not closed (the map's wall and the
leaf's plane agree within 1-2 deg on a closed door)."""


DRIFT_MAX_DEG = 15.0
"""Odometry that drifted turns a leaf against the map's wall by a few degrees (6 deg after a drive
in a wheel-slip episode), not by this much. A leaf turned further is turned about its hinge, and
its hinge edge, seen obliquely beside the jamb, is allowed ``OPEN_HINGE_MARGIN`` off the wall's
line: a pull door 58 deg ajar read its hinge edge 0.15 m off it and was taken for a closed push
door, pushed shut and then against its stop (84 N; ajar campaign seed 311, episode 5)."""
OPEN_HINGE_MARGIN = 0.3  # m


@dataclass(frozen=True)
class WallLine:
    """The map's wall around a door: a ``point`` on its centre line and its ``direction``
    (unit, in x-y), from ``cells`` occupied cells."""

    point: np.ndarray
    direction: np.ndarray
    cells: int
    half_thickness: float = 0.0  # m: the cells' farthest centre from the line, plus half a cell


def wall_near(grid, point, radius: float = 1.2, min_cells: int = 10) -> WallLine | None:
    """The wall the map shows within ``radius`` m of ``point`` (x-y): the centroid and the
    principal direction of the occupied cells there; None where there are too few."""
    occ = np.argwhere(grid.occupied)
    if len(occ) == 0:
        return None
    xy = grid.origin + (occ[:, ::-1] + 0.5) * grid.resolution
    near = xy[np.linalg.norm(xy - np.asarray(point, dtype=float)[:2], axis=1) < radius]
    if len(near) < min_cells:
        return None
    c = near.mean(axis=0)
    q = near - c
    _, vecs = np.linalg.eigh(q.T @ q)
    half = float(np.max(np.abs(q @ vecs[:, 0]))) + grid.resolution / 2
    return WallLine(point=c, direction=vecs[:, 1], cells=len(near), half_thickness=half)


def wall_in_scan(points_xy: np.ndarray, wall: WallLine, hinge_xy: np.ndarray, width: float, viewer_xy: np.ndarray,
                 band: float = 0.5, reach: float = 3.5, tolerance: float = 0.03,
                 min_points: int = 15) -> WallLine | None:
    """The wall the robot's laser scan shows (``points_xy``, (N, 2), the robot's world frame)
    where the map shows ``wall``: the line through most returns within ``band`` m of the map's
    wall line (room for its odometry's drift) and ``reach`` m of the door's hinge, leaving
    out the doorway and whatever stands in it (within ``width`` + 0.15 m of the hinge: the
    leaf, open or not); None where fewer than ``min_points`` returns lie on one line. The
    scan sees the wall's face towards ``viewer_xy`` (the scanner): the line returned is moved
    back by the map wall's half thickness, to its centre line as the map's is.

    The map's wall is where the wall *is*; this one is where the robot's odometry sees it,
    in the frame the leaf was measured in. Wheels that slipped turn and shift the one
    against the other (6 deg and 20 cm after a drive, in a wheel-slip episode of a fault
    campaign), and a closed leaf measured against the map then read 4-6 deg ajar."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    h = np.asarray(hinge_xy, dtype=float)[:2]
    d = wall.direction / np.linalg.norm(wall.direction)
    m = np.array([-d[1], d[0]])
    r = np.linalg.norm(p - h, axis=1)
    p = p[(np.abs((p - wall.point) @ m) < band) & (r < reach) & (r > width + 0.15)]
    if len(p) < min_points:
        return None
    # RANSAC over pairs of returns (seeded: the same scan gives the same wall), then the
    # inliers' principal direction.
    rng = np.random.default_rng(0)
    best = None
    for _ in range(100):
        i, j = rng.choice(len(p), 2, replace=False)
        u = p[j] - p[i]
        n = float(np.linalg.norm(u))
        if n < 0.2:
            continue
        normal = np.array([-u[1], u[0]]) / n
        inliers = np.abs((p - p[i]) @ normal) < tolerance
        if best is None or inliers.sum() > best.sum():
            best = inliers
    if best is None or best.sum() < min_points:
        return None
    q = p[best]
    c = q.mean(axis=0)
    _, vecs = np.linalg.eigh((q - c).T @ (q - c))
    n = vecs[:, 0] if float((np.asarray(viewer_xy, dtype=float)[:2] - c) @ vecs[:, 0]) < 0 else -vecs[:, 0]
    return WallLine(point=c + wall.half_thickness * n, direction=vecs[:, 1], cells=int(best.sum()),
                    half_thickness=wall.half_thickness)


def leaf_turn_deg(door: DoorEstimate, wall: WallLine) -> float:
    """Degrees between the measured leaf and the wall (0: in the wall's plane)."""
    n = np.asarray(door.normal, dtype=float)[:2]
    n = n / np.linalg.norm(n)
    return float(np.degrees(np.arcsin(min(1.0, abs(float(n @ wall.direction))))))


@dataclass(frozen=True)
class Ajar:
    """A leaf measured turned out of its wall: ``angle_deg`` (its opening, 0 = closed),
    ``opens`` ('pull': its free edge stands on the viewer's side of the wall, 'push':
    beyond it; None where the edge is too near the wall to tell, or the hinge edge too far
    from it), ``free_edge_offset``
    (m, the free edge's distance from the wall's centre line, > 0 on the viewer's side)
    and ``door``: the estimate with its opening side, normal, hinge point and hinge side
    taken from that (unchanged where the side is unknown). ``doorway_center`` and
    ``wall_normal``: where the leaf's centre would be closed, and the wall's normal
    towards the viewer (to stand in front of the doorway rather than the leaf).
    ``hinge_offset``: the hinge edge's distance from the wall's centre line (m, > 0 on the
    viewer's side). A leaf turned about its hinge keeps that within the wall; a leaf that
    only looks turned because the robot's odometry has turned (wheel slip) is off the map's
    wall at both edges, and its side stays None."""

    angle_deg: float
    opens: str | None
    free_edge_offset: float
    door: DoorEstimate
    doorway_center: np.ndarray
    wall_normal: np.ndarray
    hinge_offset: float = 0.0


def measure_ajar(door: DoorEstimate, grid, side_margin: float = 0.08, hinge_margin: float = 0.15,
                 thickness: float = EstimatorConfig.thickness_prior, scan_xy: np.ndarray | None = None) -> Ajar | None:
    """How far ``door`` (measured with its handle, so that its hinge edge is known) stands
    open from the wall the map ``grid`` shows at its hinge; None where the map shows no
    wall there or the hinge edge is unknown. The free edge must stand ``side_margin`` m
    off the wall's centre line (beyond half a wall's thickness), and the hinge edge within
    ``hinge_margin`` m of it, for the side to count.
    ``thickness``: the leaf's, between its faces (a push door's hinge point lies on the far
    one). ``scan_xy``: the robot's laser returns (N, 2), taken where the leaf was measured:
    the wall is then the map's wall as the scan shows it (:func:`wall_in_scan`, in the
    leaf's frame, whatever the odometry's drift), the map's own where the scan shows none."""
    if door.hinge_index is None or not np.all(np.isfinite(door.camera_position)):
        return None
    hinge, free = door.edges[door.hinge_index], door.edges[1 - door.hinge_index]
    wall = wall_near(grid, hinge)
    if wall is None:
        return None
    if scan_xy is not None:
        wall = wall_in_scan(scan_xy, wall, hinge, door.width, door.camera_position) or wall
    angle = leaf_turn_deg(door, wall)
    m = np.array([-wall.direction[1], wall.direction[0]])  # the wall's normal in x-y
    if float((door.camera_position[:2] - wall.point) @ m) < 0:
        m = -m  # towards the viewer
    offset = float((free[:2] - wall.point) @ m)
    hinge_offset = float((hinge[:2] - wall.point) @ m)
    opens = "pull" if offset > side_margin else "push" if offset < -side_margin else None
    if abs(hinge_offset) > (hinge_margin if angle < DRIFT_MAX_DEG else OPEN_HINGE_MARGIN):
        opens = None  # not turned about a hinge in this wall: the robot's frame, not the door
    along = wall.direction if float((free[:2] - hinge[:2]) @ wall.direction) > 0 else -wall.direction
    doorway = np.array([*(hinge[:2] + along * door.width / 2), door.center[2]])
    normal = np.array([m[0], m[1], 0.0])
    if opens is None:
        return Ajar(angle, None, offset, door, doorway, normal, hinge_offset)
    n_view = door.normal_to_viewer
    n_open = n_view if opens == "pull" else -n_view
    fixed = door
    if door.hinge_point is not None:
        # The hinge point lies on the face of the opening side (the far face for a push).
        hp = door.hinge_point - float((door.hinge_point - door.center) @ n_view) * n_view
        if opens == "push":
            hp = hp - thickness * n_view
        side = "left" if float((hp - door.center) @ np.cross(n_open, Z_UP)) > 0 else "right"
        fixed = dataclasses.replace(door, normal=n_open, opens_towards_viewer=opens == "pull", hinge_point=hp,
                                    hinge_side=side)
    return Ajar(angle, opens, offset, fixed, doorway, normal, hinge_offset)


@dataclass(frozen=True)
class DoorwayView:
    """How much of a doorway a depth frame sees through: ``clear`` of the samples in view whose
    depth lies beyond the doorway's plane by ``beyond`` m or more (the room behind, past the leaf),
    ``seen`` of all samples in view with a depth return."""

    clear: float
    seen: float


def doorway_seen_through(frame, center: np.ndarray, normal: np.ndarray, width: float, height: float,
                         beyond: float = 1.0) -> DoorwayView:
    """Sample the doorway (the opening in the wall, ``center`` at its middle on the wall's line,
    ``normal`` the wall's, ``width`` and ``height`` m) on a grid of its middle 70 % across and
    from 0.4 m up to 0.2 m below its top, and compare each sample's depth in ``frame`` with the
    depth its point has on the doorway's plane. A leaf turned open by ``a`` covers ``cos a`` of
    the doorway's width seen square on (half of it at 60 deg, 17 % at 80 deg): a doorway seen
    through at 90 % stands open to about 85 deg. ``beyond`` 1 m: the leaf of a push door stands up
    to its width behind the doorway, and at 0.3 m a leaf 60 deg open read 77 % seen through."""
    n = np.asarray(normal, dtype=float).copy()
    n[2] = 0.0
    n /= np.linalg.norm(n)
    along = np.cross(Z_UP, n)
    s, z = np.meshgrid(np.linspace(-0.35, 0.35, 8) * width, np.linspace(0.4, max(0.5, height - 0.2), 6))
    c = np.asarray(center, dtype=float)
    pts = np.stack([c[0] + s * along[0], c[1] + s * along[1], z], axis=-1).reshape(-1, 3)
    T = frame.T_world_camera
    p_cam = (pts - T[:3, 3]) @ T[:3, :3]
    ok = p_cam[:, 2] > 0.1
    uv = np.full((len(pts), 2), -1.0)
    uv[ok] = frame.intrinsics.project(p_cam[ok])
    K = frame.intrinsics
    u, v = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
    ok &= (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
    if not ok.any():
        return DoorwayView(0.0, 0.0)
    depth = frame.depth[v[ok], u[ok]]
    returned = depth > 0
    if not returned.any():
        return DoorwayView(0.0, 0.0)
    clear = depth[returned] > p_cam[ok, 2][returned] + beyond
    return DoorwayView(float(clear.mean()), float(returned.sum()) / len(pts))


@dataclass(frozen=True)
class LeafAboutHinge:
    """A leaf found turned about a hinge known beforehand: ``angle_deg`` open (0 = closed),
    from ``inliers`` depth points that lie on it (of ``candidates`` near enough to the hinge to
    be on it at some angle)."""

    angle_deg: float
    inliers: int
    candidates: int


def leaf_about_hinge(frame, hinge: np.ndarray, latch_dir: np.ndarray, open_dir: np.ndarray, radius: float,
                     z_range: tuple[float, float] = (0.3, 1.8), max_deg: float = 120.0, tolerance: float = 0.04,
                     min_inliers: int = 150, face_offset: float = 0.0) -> LeafAboutHinge | None:
    """How far a leaf hinged at ``hinge`` (a point on its vertical axis) stands open, from the
    depth points of ``frame``: the leaf, seen from above, is a segment from the hinge out to
    ``radius`` m, along ``latch_dir`` (unit, x-y) when closed and turned towards ``open_dir``
    (unit, x-y: the side it opens to) as it opens. Each angle from 0 to ``max_deg`` is scored by
    the points within ``tolerance`` m of its segment, between 0.15 m from the hinge (clear of
    the jamb) and ``radius``, at heights ``z_range`` (m); the best is refined by least squares
    to a tenth of a degree, the points taken on the face ``face_offset`` m from the hinge axis's
    plane on the side the leaf turns from (a push door's axis lies on its far face, the camera
    sees the near one: read through the axis, a leaf 70 deg open read 66). For a leaf the
    detector cannot take as a plane: a push door's leaf turned 70-80 deg from the doorway is
    seen nearly edge on, a band a few centimetres wide, its points strewn along the camera's
    rays. None where fewer than ``min_inliers`` points lie on any angle's segment."""
    h = np.asarray(hinge, dtype=float)[:2]
    lat = np.asarray(latch_dir, dtype=float)[:2]
    lat = lat / np.linalg.norm(lat)
    side = np.asarray(open_dir, dtype=float)[:2]
    side = side - float(side @ lat) * lat
    side = side / np.linalg.norm(side)
    step = 2  # every other pixel each way: a quarter of the points is plenty for one angle
    valid = np.zeros(frame.depth.shape, dtype=bool)
    valid[::step, ::step] = True
    p = frame.points_world(valid)
    p = p[(p[:, 2] > z_range[0]) & (p[:, 2] < z_range[1])]
    d = p[:, :2] - h
    r = np.hypot(d[:, 0], d[:, 1])
    # On the opening side of the wall's line (a few cm of the wall's own face excepted), near
    # the hinge
    ahead = d @ side
    keep = (r > 0.15) & (r < radius) & (ahead > 0.5 * tolerance)
    d, r = d[keep], r[keep]
    if len(d) < min_inliers:
        return None
    angles = np.radians(np.arange(0.0, max_deg + 0.5, 1.0))
    u = np.cos(angles)[:, None] * lat + np.sin(angles)[:, None] * side  # (angles, 2)
    off = np.abs(d[:, 0][None] * u[:, 1, None] - d[:, 1][None] * u[:, 0, None])  # (angles, points)
    along = d @ u.T  # (points, angles)
    counts = ((off < tolerance) & (along.T > 0)).sum(axis=1)
    best = int(np.argmax(counts))
    if counts[best] < min_inliers:
        return None
    on = (off[best] < tolerance) & (along[:, best] > 0)
    q = d[on]
    q_lat, q_side = q @ lat, q @ side
    # The face at angle a: the points p with p . (sin a, -cos a) = face_offset (in lat, side).
    fine = np.radians(np.arange(-3.0, 3.05, 0.1)) + angles[best]
    residual = q_lat[None] * np.sin(fine)[:, None] - q_side[None] * np.cos(fine)[:, None] - face_offset
    angle = float(np.degrees(fine[int(np.argmin((residual ** 2).sum(axis=1)))]))
    return LeafAboutHinge(angle, int(on.sum()), int(len(d)))
