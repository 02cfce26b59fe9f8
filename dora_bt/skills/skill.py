"""The skill framework: non-blocking steps on the :class:`dora_bt.interface.Robot`.

Each step of the motion is a :class:`Skill`: ``start(robot)`` commands it,
``poll(robot)`` never blocks: it reads the robot, at most moves a persisting set-point
along (the gripper's closing ramp, the lever's arc) and returns a :class:`SkillResult`
(``"running"``, ``"success"`` or ``"failure"``); ``abort(robot)`` stops it safely.
A py_trees behaviour maps ``initialise -> start``, ``update -> poll`` and
``terminate(INVALID) -> abort``. Skills never see the simulator's ground truth:
they get a :class:`DoorTarget` (filled from perception) and the robot's own sensors.

:class:`MoveHand` (move the hand to a pose and settle), which the grasping steps build
on, lives here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidSpec
from ..interface import Robot

RUNNING, SUCCESS, FAILURE = "running", "success", "failure"
GRIPPER_OPEN = 0.11  # m, the RG2's full stroke (clipped by the robot anyway)


@dataclass(frozen=True)
class SkillResult:
    """What one poll concluded: ``status`` is ``"running"``, ``"success"`` or ``"failure"``."""

    status: str
    message: str = ""

    def __post_init__(self):
        if self.status not in (RUNNING, SUCCESS, FAILURE):
            raise InvalidSpec("SkillResult", "status", self.status, "'running', 'success' or 'failure'")

    @property
    def done(self) -> bool:
        return self.status != RUNNING


def _pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(translation m, rotation rad) between two poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    c = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1) / 2
    return dp, float(math.acos(max(-1.0, min(1.0, c))))


class Skill:
    """A non-blocking step of a manipulation task (see the module docstring).

    Subclasses implement :meth:`_start` and :meth:`_poll`; ``timeout`` (s of robot
    time) turns a step that never finishes into a failure (and aborts it).
    """

    name = "skill"
    timeout: float = 20.0

    def __init__(self):
        self.t_start: float | None = None
        self.result: SkillResult | None = None

    def start(self, robot: Robot) -> None:
        self.t_start = robot.time
        self.result = SkillResult(RUNNING, "started")
        self._start(robot)

    def poll(self, robot: Robot) -> SkillResult:
        if self.t_start is None:
            raise InvalidSpec(type(self).__name__, "state", "not started", "start(robot) before poll(robot)")
        if self.result is not None and self.result.done:
            return self.result
        result = self._poll(robot)
        if result.status == RUNNING and robot.time - self.t_start > self.timeout:
            self.abort(robot)
            result = SkillResult(FAILURE, f"{self.name}: timed out after {self.timeout:.1f} s ({result.message})")
        self.result = result
        return result

    def abort(self, robot: Robot) -> None:
        """Stop the motion: the arm holds its commanded posture and the base stops."""
        robot.stop()

    def _start(self, robot: Robot) -> None:
        raise NotImplementedError

    def _poll(self, robot: Robot) -> SkillResult:
        raise NotImplementedError


class ForceLaw:
    """Mixin of the force laws that :class:`LawSkill` runs: ``self.force`` (a
    :class:`dora_bt.control.WrenchConditioner`), ``self.peak_force`` (N) and ``self.events``."""

    # N m on any joint, for HELD_S s: the arm is held by something the wrist does not feel (the
    # torque of what presses on its links, Robot.arm_contact_torque). An arm link pressed on the
    # casing as a push door's base followed it into the doorway: the wrist felt 10 N while the
    # hand stood 6 mm off its commanded pose for 12 s, then the link slipped off and the grasp
    # took it, 9 -> 124 N in a sample (depth_dropout episode 217, fault campaign seed 191).
    # Nothing touching the arm: 2.4 N m at most over whole missions (the estimate's noise).
    HELD_TORQUE = 15.0
    HELD_S = 0.02
    _held_since: float | None = None

    def arm_held(self, t: float, f_norm: float) -> str | None:
        """What presses on the arm's links, once it has for HELD_S s (a reason's words), else None."""
        feel = getattr(getattr(self, "robot", None), "arm_contact_torque", None)
        tau = float(np.max(np.abs(feel()))) if feel is not None else 0.0
        if tau <= self.HELD_TORQUE:
            self._held_since = None
            return None
        self._held_since = t if self._held_since is None else self._held_since
        if t - self._held_since < self.HELD_S:
            return None
        return f"something presses on an arm link ({tau:.0f} N m at a joint, {f_norm:.0f} N at the wrist)"

    def sense(self, wrench, t: float, T_world_hand=None):
        """The conditioned reading of ``wrench`` at ``t`` and its norm (N); the peak and the
        conditioner's events kept. With the hand's pose, the conditioner is also given the
        arm's deflection (the hand from its commanded pose, ``self.deflection``), which tells
        a load's step from the sensor's."""
        robot = getattr(self, "robot", None)
        self.deflection = None
        if T_world_hand is not None and robot is not None:
            self.deflection = T_world_hand[:3, 3] - robot.hand_pose_commanded()[:3, 3]
        sample = self.force.update(wrench.force, wrench.R_world_sensor, wrench.stamp, t, self.deflection)
        f_norm = math.hypot(*sample.force_world)
        self.peak_force = max(self.peak_force, f_norm)
        if sample.event:
            self.events.append(sample.event)
        return sample, f_norm


class LawSkill(Skill):
    """A skill whose work is a HandController (``self._law``) in the robot's 100 Hz loop:
    its peak force (N) and its events are the law's."""

    _law = None

    @property
    def peak_force_n(self) -> float:
        return 0.0 if self._law is None else self._law.peak_force

    @property
    def events(self) -> list[str]:
        return [] if self._law is None else self._law.events


class MoveHand(Skill):
    """Move the hand to a fixed pose (rate-limited Cartesian set-point) and settle.

    Success once the measured hand is within ``tol_m``/``tol_rad`` of the goal for
    ``settle_s``; ``whole_body`` lets the base move too; ``avoid_collisions`` keeps the arm's
    links off the doors and their frames (arm only).
    """

    name = "move_hand"

    def __init__(self, T_world_hand: np.ndarray, *, whole_body: bool = False, tol_m: float = 0.005,
                 tol_rad: float = 0.03, settle_s: float = 0.1, timeout: float = 15.0, avoid_collisions: bool = False):
        super().__init__()
        self.T_goal = np.asarray(T_world_hand, dtype=float).copy()
        self.whole_body, self.tol_m, self.tol_rad, self.settle_s = whole_body, tol_m, tol_rad, settle_s
        self.avoid_collisions = avoid_collisions
        self.timeout = timeout
        self._since: float | None = None

    def _start(self, robot: Robot) -> None:
        self._since = None
        if self.avoid_collisions:
            robot.command_hand(self.T_goal, whole_body=self.whole_body, avoid_collisions=True)
        else:
            robot.command_hand(self.T_goal, whole_body=self.whole_body)

    def _poll(self, robot: Robot) -> SkillResult:
        dp, dr = _pose_error(robot.hand_pose(), self.T_goal)
        msg = f"{self.name}: {dp * 1e3:.1f} mm, {math.degrees(dr):.1f} deg from the goal"
        if dp <= self.tol_m and dr <= self.tol_rad:
            if self._since is None:
                self._since = robot.time
            if robot.time - self._since >= self.settle_s - 1e-9:
                return SkillResult(SUCCESS, msg)
        else:
            self._since = None
        return SkillResult(RUNNING, msg)
