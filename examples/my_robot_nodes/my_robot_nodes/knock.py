"""KnockBeforeOpening: knock on the door, then wait for an answer.

A user's node: a py_trees behaviour with ports that acts only through the robot interface
(``dora_bt.interface.Robot``), as dora-bt's own nodes do. It moves the hand in front of
the leaf, above the handle, with the fingers closed, and taps the leaf ``knocks`` times:
each tap is a guarded move along the approach axis, run by the robot in its own 100 Hz
loop (a hand controller), that stops as soon as the wrist force sensor feels ``force``
newtons more than at the tap's start, and goes back.
"""

from __future__ import annotations

import numpy as np
from py_trees.ports import PortInformation

from dora_bt.behaviours import RobotBehaviour, parameter
from dora_bt.behaviours.base import Status
from dora_bt.skills import FAILURE, RUNNING, DoorTarget, MoveHand, resolve_grasp_yaw


class _Tap:
    """Hand set-point law for one tap: advance from ``T_start`` along ``approach`` at
    ``speed`` m/s until the force rises ``force`` N above its value at the start (contact)
    or ``max_travel`` m are covered (no contact), then return to ``T_start``."""

    def __init__(self, T_start: np.ndarray, approach: np.ndarray, speed: float, force: float, max_travel: float):
        self.T_start, self.approach = T_start, approach
        self.speed, self.force, self.max_travel = speed, force, max_travel
        self.s = 0.0  # m travelled along the approach axis
        self.f0 = None
        self.peak = 0.0  # N, the largest rise of the force during the tap
        self.contact = False
        self.returning = False
        self.finished = False

    def update(self, t, T_world_hand, wrench, dt):
        rise = 0.0
        if self.f0 is None:
            self.f0 = wrench.force_world.copy()
        else:
            rise = float(np.linalg.norm(wrench.force_world - self.f0))
        if not self.returning:
            self.peak = max(self.peak, rise)
            if rise >= self.force:
                self.contact, self.returning = True, True
            elif self.s >= self.max_travel:
                self.returning = True
            else:
                self.s += self.speed * dt
        else:
            self.s = max(0.0, self.s - 2 * self.speed * dt)
            self.finished = self.s == 0.0
        T = self.T_start.copy()
        T[:3, 3] += self.s * self.approach
        return T, False


class KnockBeforeOpening(RobotBehaviour):
    """Knock ``knocks`` times on the leaf of ``target``, ``height`` m above its handle, each
    tap (at ``speed``) ending once the wrist feels ``force`` N; then wait ``pause`` s.
    FAILURE if a tap meets nothing within ``reach`` m (the door is not where the target
    says). ``peak_force`` is the largest force felt: a tap is an impact, so it is well
    above ``force`` (about 90 N at 5 cm/s on the workshop's door)."""

    INPUT_PORTS = {
        "target": PortInformation(data_type=DoorTarget, description="the door as perceived (DoorTarget)"),
        "knocks": parameter(int, 3, "how many taps"),
        "force": parameter(float, 8.0, "contact force that ends a tap (N)"),
        "height": parameter(float, 0.2, "knock this far above the handle (m)"),
        "reach": parameter(float, 0.35, "give up a tap after this travel (m)"),
        "speed": parameter(float, 0.05, "tap speed (m/s): the impact's peak force grows with it"),
        "pause": parameter(float, 1.0, "wait this long after the last knock (s)"),
    }
    OUTPUT_PORTS = {"peak_force": PortInformation(data_type=float, required=False, description="largest tap force (N)")}

    def initialise(self) -> None:
        target = self.get_input("target")
        self.knocks, self.force = int(self.get_input("knocks")), float(self.get_input("force"))
        self.reach, self.pause = float(self.get_input("reach")), float(self.get_input("pause"))
        self.speed = float(self.get_input("speed"))
        T_ready = target.pregrasp_pose(0.12, resolve_grasp_yaw(target))
        T_ready[:3, 3] += float(self.get_input("height")) * np.array([0.0, 0.0, 1.0])
        self.T_ready, self.approach = T_ready, target.approach_world
        self.robot.command_gripper(0.0)  # a fist
        self.move = MoveHand(T_ready, tol_m=0.01)
        self.move.start(self.robot)
        self.phase, self.done, self.peak, self.tap, self.t_pause = "ready", 0, 0.0, None, 0.0
        self.event(f"getting ready to knock {self.knocks} times")

    def _next_tap(self) -> None:
        self.tap = _Tap(self.T_ready, self.approach, speed=self.speed, force=self.force, max_travel=self.reach)
        self.robot.run_hand_controller(self.tap)

    def update(self) -> Status:
        if self.phase == "ready":
            result = self.move.poll(self.robot)
            if result.status == RUNNING:
                self.feedback_message = result.message
                return Status.RUNNING
            if result.status == FAILURE:
                self.feedback_message = f"cannot reach the knocking pose: {result.message}"
                return Status.FAILURE
            self.phase = "tap"
            self._next_tap()
        if self.phase == "tap":
            if not self.tap.finished:
                self.feedback_message = f"knock {self.done + 1}/{self.knocks}: {self.tap.s * 100:.0f} cm in"
                return Status.RUNNING
            if not self.tap.contact:
                self.robot.command_hand(self.T_ready)
                self.feedback_message = f"no contact within {self.reach:.2f} m: the door is not where the target says"
                self.event(self.feedback_message)
                return Status.FAILURE
            self.done += 1
            self.peak = max(self.peak, self.tap.peak)
            self.event(f"knock {self.done}: contact, {self.tap.peak:.1f} N")
            if self.done < self.knocks:
                self._next_tap()
                return Status.RUNNING
            self.robot.command_hand(self.T_ready)
            self.phase, self.t_pause = "pause", self.robot.time
        if self.robot.time - self.t_pause < self.pause:
            self.feedback_message = "waiting for an answer"
            return Status.RUNNING
        self._set_output("peak_force", self.peak)
        return Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.robot is not None:
            self.robot.run_hand_controller(None)  # halted: hold the hand where it is
