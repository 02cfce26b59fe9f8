"""Base motion behaviours: turn in place (door search) and navigate in front of a door."""

from __future__ import annotations

import numpy as np
from py_trees.ports import PortInformation

from ..navigation import PathFollower, PlanningError, clearance_map, plan_path, wrap
from ..perception import DoorEstimate
from ..skills.door_opening import DoorTarget, standoff_base_pose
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


def plan_base_path(robot, goal_xy) -> np.ndarray:
    """A* path for the base from where it stands: ``base_radius + 5 cm`` of clearance on
    the way, less at the start (a base parked close to a wall can still leave).
    Raises PlanningError."""
    return plan_path(
        robot.static_map(),
        robot.odometry().xy,
        np.asarray(goal_xy[:2], dtype=float),
        robot.dims.base_radius + 0.05,
        start_radius=robot.dims.base_radius - 0.1,
    )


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

    def update(self) -> Status:
        odom = self.robot.odometry()
        err = wrap(self._goal - odom.yaw)
        if abs(err) < np.deg2rad(1.5) and abs(odom.omega) < 0.05:
            self.robot.command_base(0.0, 0.0)
            return Status.SUCCESS
        self.robot.command_base(0.0, float(np.clip(1.5 * err, -1.0, 1.0)))
        self.feedback_message = f"turning, {np.rad2deg(err):.0f} deg to go"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.robot is not None:
            self.robot.command_base(0.0, 0.0)


class Navigate(RobotBehaviour):
    """Plan on the static map and drive to a pose facing ``target`` (a door estimate
    with ``center`` and ``normal``), ``distance`` m from it and ``lateral`` m to the
    side. FAILURE when no path exists or the goal is blocked."""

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
        goal = self.goal_for(target, odom.xy)
        try:
            path = plan_base_path(self.robot, goal)
        except PlanningError as exc:
            self._error = str(exc)
            self.event(f"navigation failed: {exc}")
            return
        self._set_output("goal", goal)
        self._follower = PathFollower(path, goal_yaw=goal[2])
        self.event(f"driving to ({goal[0]:.2f}, {goal[1]:.2f}) m, yaw {np.rad2deg(goal[2]):.0f} deg, {len(path)} waypoints")

    def update(self) -> Status:
        if self._follower is None:
            self.feedback_message = self._error
            return Status.FAILURE
        if self.robot.time - self._t0 > self.timeout:
            self.event("navigation timed out")
            return Status.FAILURE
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
    skills expect the base: :func:`dora_bt.skills.door_opening.standoff_base_pose`
    (its defaults are tuned per opening direction, so the leaf's sweep clears the base)."""

    INPUT_PORTS = {
        "target": PortInformation(data_type=DoorTarget, description="DoorTarget"),
        "timeout": parameter(float, 40.0, "give up after this long (s of robot time)"),
    }
    OUTPUT_PORTS = {"goal": PortInformation(data_type=tuple, required=False, description="(x, y, yaw) base goal")}

    def read_settings(self) -> None:
        self.timeout = float(self.get_input("timeout"))

    def goal_for(self, target, robot_xy):
        return standoff_base_pose(target)


class BackUp(RobotBehaviour):
    """Turn to ``heading`` (if given), then drive straight back ``distance`` m, to see
    more of the room; FAILURE when the static map shows an obstacle within the base's
    half width on the way."""

    INPUT_PORTS = {
        "heading": PortInformation(data_type=float, required=False, description="heading (rad) to back away from"),
        "distance": parameter(float, 1.0, "how far to back up (m)"),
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
        yaw = odom.yaw if self._heading is None else self._heading
        back = -np.array([np.cos(yaw), np.sin(yaw)])
        clear = clearance_map(self.robot.static_map())
        grid = self.robot.static_map()
        self._blocked = False
        for s in np.linspace(0.0, self.distance, 20):
            i, j = grid.cell_of(odom.xy + s * back)
            if not (0 <= i < clear.shape[0] and 0 <= j < clear.shape[1]) or clear[i, j] < self.robot.dims.base_width / 2 + 0.05:
                self._blocked = True
                break
        self.event("no room to back up" if self._blocked else f"backing up {self.distance:.1f} m")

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
