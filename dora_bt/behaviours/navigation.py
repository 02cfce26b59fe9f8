"""Base motion behaviours: turn in place (door search) and navigate in front of a door."""

from __future__ import annotations

import numpy as np
from py_trees.ports import PortInformation

from ..errors import DoraError
from ..navigation import ObstacleWatch, PathFollower, PlanningError, clearance_map, plan_path, wrap
from ..perception import DoorEstimate
from ..perception.ajar import AJAR_DEG, measure_ajar
from ..perception.relocalise import observe_plane_near
from ..skills.target import DoorTarget, standoff_base_pose
from .base import RobotBehaviour, Status, parameter


def facing_pose(point_world: np.ndarray, normal_world: np.ndarray, robot_xy: np.ndarray, distance: float, lateral: float = 0.0):
    """Base pose (x, y, yaw) ``distance`` m in front of ``point_world`` on the robot's side
    of the plane with normal ``normal_world``, shifted ``lateral`` m along the plane (to the
    robot's left when facing it), heading towards the plane."""
    n = np.array([normal_world[0], normal_world[1]])
    n /= np.linalg.norm(n)
    if np.dot(robot_xy - point_world[:2], n) < 0:
        n = -n  # the side the robot stands on
    left = np.array([n[1], -n[0]])  # facing -n, the left is -n rotated +90 deg
    xy = point_world[:2] + distance * n + lateral * left
    return float(xy[0]), float(xy[1]), float(np.arctan2(-n[1], -n[0]))


def plan_base_path(robot, goal_xy, grid=None) -> np.ndarray:
    """A* path for the base from where it stands: ``base_radius + 5 cm`` of clearance on
    the way, ``base_radius`` at the start (a base parked close to a wall can still turn in
    place and leave).
    ``grid``: the map to plan on (default the static map). Raises PlanningError."""
    return plan_path(
        grid if grid is not None else robot.static_map(),
        robot.odometry().xy,
        np.asarray(goal_xy[:2], dtype=float),
        robot.dims.base_radius + 0.05,
        start_radius=robot.dims.base_radius,
    )


GOAL_BACK_MAX = 0.15  # m: how far Navigate moves a goal back along its heading, out of an obstacle's margin


def goal_out_of_margin(robot, goal, grid=None, most: float = GOAL_BACK_MAX) -> tuple[tuple, float]:
    """``goal`` (x, y, yaw) moved back along its heading, in 1 cm steps up to ``most`` m, until
    it keeps the path planner's clearance (``base_radius + 5 cm``); (the goal, how far it moved).
    Unmoved where no step within ``most`` does (the planner then names the goal). A stand-off
    before a push door left ajar, 0.62 m from the handle, came 5 mm inside the margin of the
    wall beside the doorway, and the opening failed without a try (ajar campaign seed 313,
    episode 16)."""
    grid = grid if grid is not None else robot.static_map()
    clear = clearance_map(grid)
    need = robot.dims.base_radius + 0.05
    h, w = clear.shape
    x, y, yaw = goal
    c, s = float(np.cos(yaw)), float(np.sin(yaw))
    for k in range(int(round(most / 0.01)) + 1):
        back = 0.01 * k
        i, j = grid.cell_of((x - c * back, y - s * back))
        if 0 <= i < h and 0 <= j < w and clear[i, j] >= need:
            return (float(x - c * back), float(y - s * back), float(yaw)), back
    return tuple(goal), 0.0


class GuardedDrive:
    """A drive along a planned path with the base's laser scanner watching the way
    (:class:`dora_bt.navigation.ObstacleWatch`). Call :meth:`guard` before each command:
    an unmapped obstacle in the way stops the base, joins the map for the rest of the
    drive, and the path is planned again around it (``follower`` changes)."""

    def __init__(self, robot, goal, follower: PathFollower, watch: ObstacleWatch | None = None):
        self.robot, self.goal, self.follower = robot, goal, follower
        self.watch = watch or ObstacleWatch(robot.static_map(), corridor=robot.dims.base_width / 2 + 0.1)

    def guard(self) -> tuple[str | None, str]:
        """``(None, "")`` while the way is clear; else ``("stopping" | "replanned" |
        "blocked", what happened)``."""
        if self.follower._arrived:
            return None, ""
        odom = self.robot.odometry()
        seen = self.watch.unmapped(self.robot.scan().points_world())
        blocking = self.watch.blocking(seen, self.follower.path, odom.xy)
        if len(blocking) == 0:
            return None, ""
        self.robot.command_base(0.0, 0.0)
        if abs(odom.v) > 0.02 or abs(odom.omega) > 0.05:
            return "stopping", "obstacle ahead: stopping"  # stop first, then plan from where the base is
        self.watch.add(seen)
        distance = float(np.min(np.linalg.norm(blocking - odom.xy, axis=1)))
        try:
            path = plan_base_path(self.robot, self.goal, grid=self.watch.grid_with_overlay())
        except PlanningError as exc:
            return "blocked", (f"path blocked: an obstacle {distance:.1f} m ahead that is not on the map, "
                               f"and no way around it ({exc})")
        self.follower = PathFollower(path, goal_yaw=self.goal[2])
        return "replanned", f"obstacle {distance:.1f} m ahead, not on the map: planned around it ({len(path)} waypoints)"


class TurnInPlace(RobotBehaviour):
    """Turn the base in place; SUCCESS when done.

    With ``sweep`` false every run turns by ``angle`` rad (positive = counter-clockwise).
    With ``sweep`` true (a search) the runs look left and right of where the first began,
    ever wider: headings ``+a, -a, +2a, -2a, ...`` (``a = angle``), so a door just out of
    view on either side is found in one or two turns and the full circle in 2*pi/a.
    """

    INPUT_PORTS = {
        "angle": parameter(float, 0.6, "turn per run (rad, positive = counter-clockwise)"),
        "sweep": parameter(bool, False, "search: turn left and right of the first heading, ever wider"),
    }
    OUTPUT_PORTS = {
        "origin": PortInformation(data_type=float, required=False, description="heading (rad) the sweep is centred on")
    }

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self.angle = 0.6
        self.sweep = False
        self._goal = 0.0
        self._runs = 0
        self._yaw0 = 0.0
        self._still_since: float | None = None  # s: since when the base has not turned

    def initialise(self) -> None:
        self.angle, self.sweep = float(self.get_input("angle")), bool(self.get_input("sweep"))
        yaw = self.robot.odometry().yaw
        if not self.sweep:
            self._goal = wrap(yaw + self.angle)
        else:
            if self._runs == 0:
                self._yaw0 = yaw
                self._set_output("origin", float(yaw))
            k = self._runs // 2 + 1
            self._goal = wrap(self._yaw0 + (k if self._runs % 2 == 0 else -k) * self.angle)
            self._runs += 1
        self.event(f"turning to {np.rad2deg(self._goal):.0f} deg to search")
        self._still_since = None

    # A base that stays still this long while it is told to turn is held by something (a gripper
    # on a wall held one 2-3 deg short of every search heading until the mission's time ran out).
    STALL_S = 3.0
    NEAR_ENOUGH = np.deg2rad(5.0)  # rad: a stalled turn this close to its goal is done

    def update(self) -> Status:
        odom = self.robot.odometry()
        err = wrap(self._goal - odom.yaw)
        if abs(err) < np.deg2rad(1.5) and abs(odom.omega) < 0.05:
            self.robot.command_base(0.0, 0.0)
            return Status.SUCCESS
        now = self.robot.time
        if abs(odom.omega) >= 0.01:
            self._still_since = None
        elif self._still_since is None:
            self._still_since = now
        elif now - self._still_since >= self.STALL_S:
            self.robot.command_base(0.0, 0.0)
            if abs(err) < self.NEAR_ENOUGH:
                self.event(f"turn ended {np.rad2deg(abs(err)):.1f} deg short: the base stopped turning")
                return Status.SUCCESS
            self.feedback_message = (f"the base does not turn: {np.rad2deg(err):.0f} deg to go and still for "
                                     f"{self.STALL_S:.0f} s (held by something)")
            return Status.FAILURE
        self.robot.command_base(0.0, float(np.clip(1.5 * err, -1.0, 1.0)))
        self.feedback_message = f"turning, {np.rad2deg(err):.0f} deg to go"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.robot is not None:
            self.robot.command_base(0.0, 0.0)


class Navigate(RobotBehaviour):
    """Plan on the static map and drive to a pose facing ``target`` (a door estimate
    with ``center`` and ``normal``), ``distance`` m from it and ``lateral`` m to the
    side. FAILURE when no path exists or the goal is blocked.

    On the way the base's laser scanner watches the path ahead
    (:class:`dora_bt.navigation.ObstacleWatch`): something that is not on the map in
    the way stops the base, joins the map for the rest of the drive, and the path is
    planned again around it. FAILURE, naming it, when there is no way around."""

    INPUT_PORTS = {
        "target": PortInformation(data_type=DoorEstimate, description="DoorEstimate (world)"),
        "distance": parameter(float, 2.0, "stand-off from the door plane (m)"),
        "lateral": parameter(float, 0.0, "offset along the door plane, to the robot's left facing it (m)"),
        "timeout": parameter(float, 60.0, "give up after this long (s of robot time)"),
    }
    OUTPUT_PORTS = {"goal": PortInformation(data_type=tuple, required=False, description="(x, y, yaw) base goal")}

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self.distance, self.lateral, self.timeout = 2.0, 0.0, 60.0
        self._follower: PathFollower | None = None
        self._error = ""
        self._t0 = 0.0

    def goal_for(self, target, robot_xy) -> tuple[float, float, float]:
        ajar = measure_ajar(target, self.robot.static_map()) if target.hinge_index is not None else None
        if ajar is not None and ajar.angle_deg > AJAR_DEG and ajar.opens == "push":
            # A push door left ajar stands turned beyond its wall: from in front of the leaf
            # the casing hides it. Face the doorway instead.
            return facing_pose(ajar.doorway_center, ajar.wall_normal, robot_xy, self.distance, self.lateral)
        return facing_pose(np.asarray(target.center), np.asarray(target.normal), robot_xy, self.distance, self.lateral)

    def read_settings(self) -> None:
        self.distance, self.lateral = float(self.get_input("distance")), float(self.get_input("lateral"))
        self.timeout = float(self.get_input("timeout"))

    def initialise(self) -> None:
        self.read_settings()
        self._follower, self._error = None, ""
        self._t0 = self.robot.time
        target = self.input_or_none("target")
        if target is None:
            self._error = "no target on the blackboard"
            return
        odom = self.robot.odometry()
        goal, back = goal_out_of_margin(self.robot, self.goal_for(target, odom.xy))
        if back > 0.0:
            self.event(f"the goal {back * 100:.0f} cm back along its heading, out of an obstacle's margin")
        try:
            path = plan_base_path(self.robot, goal)
        except PlanningError as exc:
            self._error = str(exc)
            self.event(f"navigation failed: {exc}")
            return
        self._set_output("goal", goal)
        self._goal = goal
        self._follower = PathFollower(path, goal_yaw=goal[2])
        self._drive = GuardedDrive(self.robot, goal, self._follower)
        self.event(f"driving to ({goal[0]:.2f}, {goal[1]:.2f}) m, yaw {np.rad2deg(goal[2]):.0f} deg, {len(path)} waypoints")

    def _obstacle_ahead(self) -> Status | None:
        """Stop and plan around an unmapped obstacle in the way; a Status to return, or None."""
        state, message = self._drive.guard()
        if state is None:
            return None
        if state == "replanned":
            self._follower = self._drive.follower
            self.event(message)
            return Status.RUNNING
        self.feedback_message = message
        if state == "blocked":
            self.event(message)
            return Status.FAILURE
        return Status.RUNNING

    def update(self) -> Status:
        if self._follower is None:
            self.feedback_message = self._error
            return Status.FAILURE
        if self.robot.time - self._t0 > self.timeout:
            self.event("navigation timed out")
            return Status.FAILURE
        blocked = self._obstacle_ahead()
        if blocked is not None:
            return blocked
        v, omega, done = self._follower.command(self.robot.odometry())
        self.robot.command_base(v, omega)
        if done:
            self.event("arrived")
            return Status.SUCCESS
        remaining = np.linalg.norm(self._follower.path[-1] - self.robot.odometry().xy)
        self.feedback_message = f"{remaining:.2f} m to go"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.robot is not None:
            self.robot.command_base(0.0, 0.0)


class NavigateToHandle(Navigate):
    """Drive to the manipulation stand-off for ``target`` (a DoorTarget), where the
    skills expect the base: :func:`dora_bt.skills.target.standoff_base_pose`
    (its defaults are tuned per opening direction, so the leaf's sweep clears the base).

    With ``door`` (the DoorEstimate ``target`` was measured with), it checks its odometry
    on arrival: one frame, the door's face measured where the estimate puts it
    (:func:`dora_bt.perception.relocalise.observe_plane_near`). Wheels that slipped on the
    way leave the face nearer or farther, turned: the target is moved by that much
    (written to ``corrected``) and the base drives to the corrected stand-off. A face
    more than ``max_drift`` m off is not taken for the door: FAILURE, naming the drift."""

    INPUT_PORTS = {
        "target": PortInformation(data_type=DoorTarget, description="DoorTarget"),
        "door": PortInformation(data_type=DoorEstimate, required=False,
                                description="the DoorEstimate of target: check the odometry against its face on arrival"),
        "timeout": parameter(float, 40.0, "give up after this long (s of robot time)"),
        "max_drift": parameter(float, 0.3, "a face farther than this from where it was measured is not the door (m)"),
    }
    OUTPUT_PORTS = {
        "goal": PortInformation(data_type=tuple, required=False, description="(x, y, yaw) base goal"),
        "corrected": PortInformation(data_type=DoorTarget, required=False,
                                     description="target, moved by the odometry drift measured on arrival"),
    }
    APPLY_M, APPLY_RAD = 0.015, np.deg2rad(1.0)  # smaller differences are the fit's noise: left alone

    def read_settings(self) -> None:
        self.timeout = float(self.get_input("timeout"))
        self.max_drift = float(self.get_input("max_drift"))

    def initialise(self) -> None:
        super().initialise()
        self._target = self.input_or_none("target")
        self._checks = 0
        self._moved = np.eye(4)  # the corrections so far

    def goal_for(self, target, robot_xy):
        return standoff_base_pose(target)

    def update(self) -> Status:
        status = super().update()
        if status != Status.SUCCESS:
            return status
        door = self.input_or_none("door")
        if door is None or self._checks >= 2:
            self._set_output("corrected", self._target)
            return Status.SUCCESS
        self._checks += 1
        # The face's plane, beside the door too: at the stand-off the camera may see only
        # the wall next to it (flush with a pull door's face; a push door's sits deeper).
        R, t = self._moved[:3, :3], self._moved[:3, 3]
        center, n_view = R @ np.asarray(door.center, dtype=float) + t, R @ np.asarray(door.normal_to_viewer, dtype=float)
        # A leaf left ajar is not in the wall's plane: only the leaf itself counts.
        half_width = 3.0 if self._target.initial_angle == 0.0 else 0.45 * door.width
        seen = observe_plane_near(self.robot.rgbd(), center, n_view, half_width=half_width)
        if seen is None:
            self.event("door face not in view on arrival: odometry not checked")
            self._set_output("corrected", self._target)
            return Status.SUCCESS
        if abs(seen.offset) > self.max_drift or abs(seen.yaw) > np.deg2rad(15.0):
            self.feedback_message = (f"odometry drift: the door's face is {seen.offset * 100:.0f} cm and "
                                     f"{np.rad2deg(seen.yaw):.0f} deg from where it was measured")
            self.event(self.feedback_message)
            return Status.FAILURE
        if abs(seen.offset) < self.APPLY_M and abs(seen.yaw) < self.APPLY_RAD:
            if self._checks > 1:
                self.event(f"door face where expected ({seen.offset * 100:.1f} cm, {np.rad2deg(seen.yaw):.1f} deg)")
            self._set_output("corrected", self._target)
            return Status.SUCCESS
        # The face is nearer/farther and turned: the odometry's error over the drive, a turn
        # about the robot (what it sees, it sees from where it is) and a shift. The plane
        # shows the turn and the shift along its normal; along the face it shows nothing.
        pivot = np.array([*self.robot.odometry().xy, 0.0])
        cz, sz = np.cos(seen.yaw), np.sin(seen.yaw)
        T = np.eye(4)
        T[:2, :2] = [[cz, -sz], [sz, cz]]
        T[:3, 3] = pivot - T[:3, :3] @ pivot
        n1 = seen.normal / np.linalg.norm(seen.normal)
        T[:3, 3] += float((seen.point - (T[:3, :3] @ center + T[:3, 3])) @ n1) * n1
        self._target = self._target.moved(T)
        self._moved = T @ self._moved
        self.event(f"odometry drift: the door's face is {seen.offset * 100:.1f} cm nearer and "
                   f"{np.rad2deg(seen.yaw):.1f} deg turned from where it was measured; target moved, driving again")
        goal = self._goal = standoff_base_pose(self._target)
        try:
            path = plan_base_path(self.robot, goal, grid=self._drive.watch.grid_with_overlay())
        except PlanningError as exc:
            self.feedback_message = (f"odometry drift: the door's face is {seen.offset * 100:.0f} cm and "
                                     f"{np.rad2deg(seen.yaw):.0f} deg from where it was measured, and the "
                                     f"corrected stand-off is unreachable: {exc}")
            return Status.FAILURE
        self._follower = PathFollower(path, goal_yaw=goal[2])
        self._drive = GuardedDrive(self.robot, goal, self._follower, self._drive.watch)
        self._set_output("goal", goal)
        return Status.RUNNING


class BackUp(RobotBehaviour):
    """Turn to ``heading`` (if given), then drive straight back ``distance`` m, to see
    more of the room; FAILURE when the static map shows an obstacle within the base's
    half width on the way. With ``towards="open"`` the heading is the one of 16 whose
    back-up ends where the map has the most room around the base (away from the walls it
    stands near: a robot 1.3 m from a door sees too little of it to know it for one);
    ``heading`` then only breaks ties."""

    INPUT_PORTS = {
        "heading": PortInformation(data_type=float, required=False, description="heading (rad) to back away from"),
        "distance": parameter(float, 1.0, "how far to back up (m)"),
        "towards": parameter(str, "heading", "'heading' (back along heading, or the current one) or 'open' (to the most room)"),
    }
    OUTPUT_PORTS: dict = {}

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self.distance = 1.0
        self._start = None
        self._blocked = False
        self._heading = None

    def initialise(self) -> None:
        self.distance = float(self.get_input("distance"))
        odom = self.robot.odometry()
        self._start = odom.xy
        self._heading = self.input_or_none("heading")
        towards = str(self.get_input("towards"))
        if towards not in ("heading", "open"):
            raise DoraError(f"BackUp towards={towards!r}: expected 'heading' or 'open'")
        yaw = odom.yaw if self._heading is None else self._heading
        grid = self.robot.static_map()
        clear = clearance_map(grid)
        if towards == "open":
            best = None
            for k in range(16):
                cand = float(wrap(yaw + k * np.pi / 8))
                room = self._room_at_end(odom.xy, cand, grid, clear)
                if room is not None and (best is None or room > best[0] + 0.02):
                    best = (room, cand)
            if best is not None:
                yaw = self._heading = best[1]
        self._blocked = self._room_at_end(odom.xy, yaw, grid, clear) is None
        self.event("no room to back up" if self._blocked else f"backing up {self.distance:.1f} m (heading {np.rad2deg(yaw):.0f} deg)")

    def _room_at_end(self, xy, yaw, grid, clear) -> float | None:
        """The map's clearance (m) where backing up from ``xy`` at heading ``yaw`` ends;
        None where an obstacle comes within the base's half width (+5 cm) on the way."""
        back = -np.array([np.cos(yaw), np.sin(yaw)])
        room = None
        for s in np.linspace(0.0, self.distance, 20):
            i, j = grid.cell_of(xy + s * back)
            if not (0 <= i < clear.shape[0] and 0 <= j < clear.shape[1]) or clear[i, j] < self.robot.dims.base_width / 2 + 0.05:
                return None
            room = float(clear[i, j])
        return room

    def update(self) -> Status:
        if self._blocked:
            self.feedback_message = "no room to back up"
            return Status.FAILURE
        odom = self.robot.odometry()
        if self._heading is not None:
            err = wrap(self._heading - odom.yaw)
            if abs(err) > np.deg2rad(2.0) or abs(odom.omega) > 0.05:
                self.robot.command_base(0.0, float(np.clip(1.5 * err, -1.0, 1.0)))
                self.feedback_message = f"turning back to {np.rad2deg(self._heading):.0f} deg"
                return Status.RUNNING
            self._heading, self._start = None, odom.xy
        gone = float(np.linalg.norm(odom.xy - self._start))
        if gone >= self.distance - 0.01:
            self.robot.command_base(0.0, 0.0)
            return Status.SUCCESS
        self.robot.command_base(-min(0.4, 1.2 * (self.distance - gone) + 0.05), 0.0)
        self.feedback_message = f"backing up, {self.distance - gone:.2f} m to go"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.robot is not None:
            self.robot.command_base(0.0, 0.0)
