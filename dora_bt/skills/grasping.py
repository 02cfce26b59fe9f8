"""Taking hold of the handle and letting go of it.

:class:`ApproachPreGrasp` brings the hand ``distance`` in front of the bar, fingers
open; :class:`MoveIn` puts it onto the bar (the hand frame's origin on the bar's axis);
:class:`Grasp` closes the fingers (a miss is an (almost) empty-closed final width);
:class:`Release` opens them and backs off along the approach axis. The grasp frame and
its yaw: :meth:`DoorTarget.grasp_pose <dora_bt.skills.target.DoorTarget.grasp_pose>`,
:func:`~dora_bt.skills.target.resolve_grasp_yaw`.
"""

from __future__ import annotations

import numpy as np

from ..interface import Robot
from .skill import FAILURE, GRIPPER_OPEN, RUNNING, SUCCESS, MoveHand, Skill, SkillResult
from .target import DoorTarget, resolve_grasp_yaw


class ApproachPreGrasp(MoveHand):
    """Fingers open (``width`` m, the full stroke by default), hand ``distance`` m in front of
    the bar along the approach axis."""

    name = "approach_pregrasp"

    def __init__(self, target: DoorTarget, distance: float = 0.15, yaw: float | None = None,
                 width: float = GRIPPER_OPEN, **kwargs):
        kwargs.setdefault("tol_m", 0.01)
        self.width = float(width)
        super().__init__(target.pregrasp_pose(distance, resolve_grasp_yaw(target, yaw)), **kwargs)

    def _start(self, robot: Robot) -> None:
        robot.command_gripper(self.width)
        super()._start(robot)


class MoveIn(MoveHand):
    """From the pre-grasp pose straight onto the bar (fingers around it)."""

    name = "move_in"

    def __init__(self, target: DoorTarget, yaw: float | None = None, **kwargs):
        kwargs.setdefault("tol_m", 0.006)
        super().__init__(target.grasp_pose(resolve_grasp_yaw(target, yaw)), **kwargs)


class Grasp(Skill):
    """Close the fingers at ``close_speed`` m/s and judge the grasp from the final width.

    The commanded width ramps down to 0 (the RG2's full 40 N) at about the RG2's own
    finger speed: slamming the fingers shut from 110 mm drives a pad through the bar
    in the simulation. Success when the width has settled (moved less than
    ``settle_tol`` m over ``settle_s``) at ``min_width`` m or more: an empty gripper
    closes to about 0, the 19 mm bar stops it at 0.014-0.019 m (pad compliance).
    ``grasp_width`` holds the settled width.
    """

    name = "grasp"

    def __init__(self, min_width: float = 0.008, close_speed: float = 0.1, settle_s: float = 0.3,
                 settle_tol: float = 5e-4, timeout: float = 4.0):
        super().__init__()
        self.min_width, self.close_speed = min_width, close_speed
        self.settle_s, self.settle_tol, self.timeout = settle_s, settle_tol, timeout
        self.grasp_width: float | None = None
        self._w0 = 0.0
        self._ref: tuple[float, float] | None = None

    def _width_cmd(self, robot: Robot) -> float:
        return max(0.0, self._w0 - self.close_speed * (robot.time - self.t_start))

    def _start(self, robot: Robot) -> None:
        self._w0 = robot.gripper_width()
        self._ref = (robot.time, self._w0)
        robot.command_gripper(self._w0)

    def _poll(self, robot: Robot) -> SkillResult:
        w_cmd = self._width_cmd(robot)
        robot.command_gripper(w_cmd)
        w = robot.gripper_width()
        t_ref, w_ref = self._ref
        if w_cmd > 0 or abs(w - w_ref) > self.settle_tol:
            self._ref = (robot.time, w)
            return SkillResult(RUNNING, f"grasp: closing, width {w * 1e3:.1f} mm")
        if robot.time - t_ref < self.settle_s:
            return SkillResult(RUNNING, f"grasp: settling, width {w * 1e3:.1f} mm")
        self.grasp_width = w
        if w < self.min_width:
            robot.command_gripper(GRIPPER_OPEN)
            return SkillResult(FAILURE, f"grasp: missed, fingers closed to {w * 1e3:.1f} mm "
                                        f"(< {self.min_width * 1e3:.0f} mm)")
        return SkillResult(SUCCESS, f"grasp: holding at {w * 1e3:.1f} mm")


class Release(Skill):
    """Open the fingers, then back the hand off ``backoff`` m along its own -z (away
    from the handle) with the arm only."""

    name = "release"

    def __init__(self, backoff: float = 0.12, open_width: float = GRIPPER_OPEN, timeout: float = 6.0, *,
                 whole_body: bool = False, clear: float | None = None):
        super().__init__()
        self.backoff, self.open_width, self.timeout = backoff, open_width, timeout
        self.whole_body = whole_body  # the base may back away too
        self.clear = backoff / 2 if clear is None else clear  # m off the bar that is clear enough after 2 s
        self._opened_at: float | None = None
        self._width0 = 0.0
        self._move: MoveHand | None = None

    def _start(self, robot: Robot) -> None:
        robot.run_hand_controller(None)
        robot.stop()
        robot.command_gripper(self.open_width)
        self._width0 = robot.gripper_width()
        self._opened_at = None
        self._move = None

    def _poll(self, robot: Robot) -> SkillResult:
        if self._move is None:
            w = robot.gripper_width()
            if w < min(self._width0 + 0.03, self.open_width - 0.01) and robot.time - self.t_start < 1.5:
                return SkillResult(RUNNING, f"{self.name}: opening, width {w * 1e3:.0f} mm")
            T = robot.hand_pose()
            self._p_open = T[:3, 3].copy()
            T[:3, 3] = T[:3, 3] - T[:3, 2] * self.backoff
            self._move = MoveHand(T, whole_body=self.whole_body, tol_m=0.01, tol_rad=0.05, settle_s=0.0,
                                  timeout=self.timeout)
            self._move.start(robot)
        r = self._move.poll(robot)
        moved = float(np.linalg.norm(robot.hand_pose()[:3, 3] - self._p_open))
        if r.status != SUCCESS and robot.time - self._move.t_start > 2.0 and moved >= self.clear:
            # Out of reach of the last centimetres (arm stretched round the leaf): clear enough.
            robot.stop()
            return SkillResult(SUCCESS, f"{self.name}: backed off {moved * 1e3:.0f} mm of {self.backoff * 1e3:.0f}")
        return SkillResult(r.status, f"{self.name}: backing off, {r.message}")


class ArmHome(Skill):
    """Fold the arm to its home posture (joint space, :meth:`Robot.command_arm_home`), the
    wrist camera looking ahead as it did at the start; done once the joints have come to
    rest (``REST`` rad/s, after ``MIN_S``). Where the hand is near something, back it off
    first (:class:`Release`): the joints' way home does not look."""

    name = "arm_home"
    MIN_S = 0.5  # s before the joints' rest counts (they start from rest)
    REST = 0.01  # rad/s

    def __init__(self, timeout: float = 8.0):
        super().__init__()
        self.timeout = timeout

    def _start(self, robot: Robot) -> None:
        robot.run_hand_controller(None)
        robot.command_arm_home()

    def _poll(self, robot: Robot) -> SkillResult:
        moving = float(np.max(np.abs(robot.joint_state().velocity)))
        if robot.time - self.t_start < self.MIN_S or moving > self.REST:
            return SkillResult(RUNNING, f"{self.name}: folding, joints at {moving:.2f} rad/s")
        return SkillResult(SUCCESS, f"{self.name}: at home")


def _let_go_text(release: SkillResult) -> str:
    """The end of a failure's reason: whether the hand let go cleanly."""
    return "let go" if release.status == SUCCESS else f"letting go failed ({release.message})"
