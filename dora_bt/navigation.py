"""Base navigation on the static 2-D map: A* over an inflated grid, then a
differential-drive path follower (pure pursuit, then turn in place to the goal heading).

numpy + OpenCV only; the robot is seen through :class:`dora_bt.interface.BaseOdometry`.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import cv2
import numpy as np

from .errors import DoraError
from .interface import BaseOdometry, OccupancyGrid


class PlanningError(DoraError):
    """No collision-free path (goal or start inside an obstacle, or cut off)."""


def clearance_map(grid: OccupancyGrid) -> np.ndarray:
    """Distance (m) from each cell centre to the nearest occupied cell."""
    free = (~grid.occupied).astype(np.uint8)
    return cv2.distanceTransform(free, cv2.DIST_L2, 5) * grid.resolution


def enclosed(grid: OccupancyGrid, cell: tuple[int, int]) -> bool:
    """Whether the free space around the free ``cell`` (4-connected) is walled in: it does not
    reach the map's edge (a start beyond a room's walls lies in the space around the room)."""
    free = (~grid.occupied).astype(np.uint8)
    mask = np.zeros((free.shape[0] + 2, free.shape[1] + 2), np.uint8)
    cv2.floodFill(free, mask, (int(cell[1]), int(cell[0])), 2, flags=4)
    region = free == 2
    return not (region[0].any() or region[-1].any() or region[:, 0].any() or region[:, -1].any())


def plan_path(
    grid: OccupancyGrid, start_xy, goal_xy, robot_radius: float, start_radius: float | None = None
) -> np.ndarray:
    """A* path (N, 2) of world points from ``start_xy`` to ``goal_xy`` keeping
    ``robot_radius`` m from every obstacle (8-connected, Euclidean costs).

    ``start_radius`` (default ``robot_radius``) is the clearance demanded at the start,
    so that a robot parked close to a wall can still leave: the path may run through cells
    with that much clearance near the start, as far as it takes to gain ``robot_radius``
    driving straight away from the obstacle.
    """
    clear = clearance_map(grid)
    h, w = clear.shape
    s, g = grid.cell_of(start_xy), grid.cell_of(goal_xy)
    for name, cell, need in (("goal", g, robot_radius), ("start", s, start_radius or robot_radius)):
        i, j = cell
        if not (0 <= i < h and 0 <= j < w) or clear[i, j] < need:
            xy = goal_xy if name == "goal" else start_xy
            raise PlanningError(
                f"{name} ({xy[0]:.2f}, {xy[1]:.2f}) m is inside an obstacle or closer than {need:.2f} m to one"
            )
    ok = clear >= robot_radius
    need = start_radius or robot_radius
    if need < robot_radius:  # the way out: moving away from the nearest obstacle gains clearance 1:1
        reach = (robot_radius - need) / grid.resolution + 2.0  # cells, with two of discretisation
        ii, jj = np.ogrid[:h, :w]
        ok |= (clear >= need) & ((ii - s[0]) ** 2 + (jj - s[1]) ** 2 <= reach**2)
    ok[s] = True
    steps = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
    cost = {s: 0.0}
    parent = {s: None}
    frontier = [(0.0, s)]
    while frontier:
        _, cur = heapq.heappop(frontier)
        if cur == g:
            break
        for di, dj in steps:
            nxt = (cur[0] + di, cur[1] + dj)
            if not (0 <= nxt[0] < h and 0 <= nxt[1] < w) or not ok[nxt]:
                continue
            # Prefer cells farther from obstacles: a small penalty inside 2x the radius.
            penalty = 0.5 * max(0.0, 2 * robot_radius - clear[nxt]) / robot_radius
            c = cost[cur] + np.hypot(di, dj) * (1 + penalty)
            if c < cost.get(nxt, np.inf):
                cost[nxt], parent[nxt] = c, cur
                heapq.heappush(frontier, (c + np.hypot(nxt[0] - g[0], nxt[1] - g[1]), nxt))
    if g not in parent:
        raise PlanningError(f"no path from ({start_xy[0]:.2f}, {start_xy[1]:.2f}) to ({goal_xy[0]:.2f}, {goal_xy[1]:.2f})")
    cells = []
    cur = g
    while cur is not None:
        cells.append(cur)
        cur = parent[cur]
    path = np.array([grid.center_of(c) for c in reversed(cells)])
    path[0], path[-1] = start_xy, goal_xy
    return _shortcut(path, grid, clear, robot_radius)


def _shortcut(path: np.ndarray, grid: OccupancyGrid, clear: np.ndarray, radius: float) -> np.ndarray:
    """Drop waypoints while the straight segment keeps the clearance (string pulling)."""
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not _segment_clear(path[i], path[j], grid, clear, radius):
            j -= 1
        out.append(path[j])
        i = j
    return np.array(out)


def _segment_clear(a, b, grid, clear, radius) -> bool:
    n = int(np.ceil(np.linalg.norm(b - a) / (grid.resolution / 2))) + 1
    for t in np.linspace(0, 1, n)[1:-1]:
        i, j = grid.cell_of(a + t * (b - a))
        if clear[i, j] < radius:
            return False
    return True


def wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


@dataclass
class PathFollower:
    """Pure pursuit along ``path`` (N, 2), then a turn in place to ``goal_yaw`` (rad).

    ``command`` returns (v m/s, omega rad/s, done). The follower slows down near the goal
    and turns in place first whenever the path heading is more than 60 degrees off.
    """

    path: np.ndarray
    goal_yaw: float
    v_max: float = 0.6
    omega_max: float = 0.8
    lookahead: float = 0.5
    pos_tol: float = 0.02
    yaw_tol: float = np.deg2rad(1.0)
    _segment: int = 0
    _arrived: bool = False

    def command(self, odom: BaseOdometry) -> tuple[float, float, bool]:
        p = odom.xy
        goal = self.path[-1]
        dist_goal = float(np.linalg.norm(goal - p))
        if not self._arrived and dist_goal < self.pos_tol:
            self._arrived = True
        if self._arrived:
            err = wrap(self.goal_yaw - odom.yaw)
            if abs(err) < self.yaw_tol and abs(odom.omega) < 0.02:
                return 0.0, 0.0, True
            return 0.0, float(np.clip(2.0 * err, -self.omega_max, self.omega_max)), False
        target = self._lookahead_point(p)
        heading = np.arctan2(target[1] - p[1], target[0] - p[0])
        err = wrap(heading - odom.yaw)
        if abs(err) > np.deg2rad(60):
            return 0.0, float(np.clip(2.0 * err, -self.omega_max, self.omega_max)), False
        # Approach speed: sqrt profile that stops at the goal with the base's 0.5 m/s^2.
        v = min(self.v_max, np.sqrt(2 * 0.35 * dist_goal), 1.2 * dist_goal + 0.02) * np.cos(err)
        d_look = max(np.linalg.norm(target - p), 1e-6)
        curvature = 2 * np.sin(err) / d_look
        omega = float(np.clip(v * curvature + 0.5 * err, -self.omega_max, self.omega_max))
        return float(v), omega, False

    def _lookahead_point(self, p: np.ndarray) -> np.ndarray:
        # Advance the segment index past waypoints we have reached or passed.
        while self._segment < len(self.path) - 2:
            a, b = self.path[self._segment], self.path[self._segment + 1]
            ab = b - a
            if np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-9) < 1.0 and np.linalg.norm(b - p) > self.lookahead:
                break
            self._segment += 1
        for k in range(self._segment, len(self.path) - 1):
            a, b = self.path[k], self.path[k + 1]
            # farthest point on segment within the lookahead circle
            ab = b - a
            t = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-9), 0, 1)
            closest = a + t * ab
            remaining = np.sqrt(max(self.lookahead**2 - np.linalg.norm(closest - p) ** 2, 0))
            t2 = min(1.0, t + remaining / max(np.linalg.norm(ab), 1e-9))
            if t2 < 1.0 or k == len(self.path) - 2:
                return a + t2 * ab
        return self.path[-1]


class ObstacleWatch:
    """What the base's laser scanner sees that the map does not: unmapped obstacles on
    the way.

    Returns farther than ``mapped_margin`` m from every mapped cell are unmapped. They
    block the path when one lies within ``corridor`` m of the part of the path still
    ahead (up to ``lookahead`` m of it). Blocking returns join an overlay (cells marked
    occupied, kept for the rest of the drive) that re-planning avoids.
    """

    def __init__(self, grid: OccupancyGrid, corridor: float, lookahead: float = 1.5, mapped_margin: float = 0.15):
        self.grid, self.corridor, self.lookahead = grid, float(corridor), float(lookahead)
        self._clear = clearance_map(grid)
        self.mapped_margin = float(mapped_margin)
        self.overlay = np.zeros_like(grid.occupied)

    def unmapped(self, points: np.ndarray) -> np.ndarray:
        """The points (N, 2) that no mapped obstacle explains."""
        if len(points) == 0:
            return points
        g = self.grid
        ij = np.floor((points[:, ::-1] - np.array(g.origin[::-1])) / g.resolution).astype(int)
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < g.occupied.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < g.occupied.shape[1])
        far = np.ones(len(points), dtype=bool)
        far[inside] = self._clear[ij[inside, 0], ij[inside, 1]] > self.mapped_margin
        return points[far]

    def blocking(self, points: np.ndarray, path: np.ndarray, position: np.ndarray) -> np.ndarray:
        """The ``points`` within ``corridor`` of the next ``lookahead`` m of ``path`` from ``position``."""
        if len(points) == 0 or len(path) == 0:
            return points[:0]
        # The path still ahead: from the point nearest the robot on.
        ahead, left = [np.asarray(position, dtype=float)], self.lookahead
        d = np.linalg.norm(path - position, axis=1)
        for p in path[int(np.argmin(d)) + 1:]:
            step = float(np.linalg.norm(p - ahead[-1]))
            if step >= left:
                ahead.append(ahead[-1] + (p - ahead[-1]) * (left / max(step, 1e-9)))
                break
            ahead.append(p)
            left -= step
        if len(ahead) == 1:
            ahead.append(path[-1])
        near = np.zeros(len(points), dtype=bool)
        for a, b in zip(ahead[:-1], ahead[1:]):
            ab = b - a
            t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
            near |= np.linalg.norm(points - (a + t[:, None] * ab), axis=1) < self.corridor
        return points[near]

    def add(self, points: np.ndarray) -> None:
        """Mark the cells of ``points`` occupied for the rest of this drive."""
        g = self.grid
        for x, y in points:
            i, j = g.cell_of((x, y))
            if 0 <= i < self.overlay.shape[0] and 0 <= j < self.overlay.shape[1]:
                self.overlay[i, j] = True

    def grid_with_overlay(self) -> OccupancyGrid:
        g = self.grid
        return OccupancyGrid(occupied=g.occupied | self.overlay, resolution=g.resolution, origin=g.origin)
