"""Manipulation behaviours: each wraps :mod:`dora_bt.skills` steps.

``initialise`` starts the first skill, ``update`` polls (and moves on to the next skill
of a chain), ``terminate`` aborts the running skill when a parent preempts.
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.ports import PortInformation

from .. import skills
from ..control import AdaptiveConfig
from ..errors import DoraError
from .base import RobotBehaviour, Status, parameter


class SkillChain(RobotBehaviour):
    """Runs ``make_skills()`` one after the other; SUCCESS when the last succeeds."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self._chain: list[skills.Skill] = []
        self._index = 0
        self._error = ""

    def make_skills(self) -> list[skills.Skill]:
        raise NotImplementedError

    def initialise(self) -> None:
        self._index, self._error = 0, ""
        try:
            self._chain = self.make_skills()
        except Exception as exc:  # a missing/invalid input port: report, do not crash the tree
            self._chain, self._error = [], str(exc).splitlines()[0]
            return
        self._chain[0].start(self.robot)
        self.event(f"{self._chain[0].name} started")

    @property
    def current(self) -> skills.Skill | None:
        return self._chain[self._index] if self._index < len(self._chain) else None

    def update(self) -> Status:
        if not self._chain:
            self.feedback_message = self._error or "nothing to do"
            return Status.FAILURE
        result = self.current.poll(self.robot)
        self.on_poll(self.current, result)
        if result.status == skills.RUNNING:
            self.feedback_message = f"{self.current.name}: {result.message}"
            return Status.RUNNING
        if result.status == skills.FAILURE:
            self.event(f"{self.current.name} failed: {result.message}")
            return Status.FAILURE
        self.event(f"{self.current.name} done {result.message}".strip())
        self._index += 1
        if self.current is None:
            return Status.SUCCESS
        self.current.start(self.robot)
        return Status.RUNNING

    def on_poll(self, skill: skills.Skill, result: skills.SkillResult) -> None:
        """Hook for subclasses that keep figures from their skills."""

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.current is not None and self.robot is not None:
            self.current.abort(self.robot)
            self.event(f"{self.current.name} preempted: motion stopped")


_TARGET = {"target": PortInformation(data_type=skills.DoorTarget, description="the door as perceived (DoorTarget)")}


class ForceSkillChain(SkillChain):
    """A SkillChain whose skill runs a force law: it keeps the law's ``peak_force_n`` and
    passes the law's events on as the node's."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self.peak_force_n: float | None = None
        self._events_seen = 0

    def initialise(self) -> None:
        self.peak_force_n, self._events_seen = 0.0, 0
        super().initialise()

    def on_poll(self, skill, result) -> None:
        self.peak_force_n = max(self.peak_force_n or 0.0, skill.peak_force_n)  # every 100 Hz control step
        for text in skill.events[self._events_seen:]:
            self.event(text)
        self._events_seen = len(skill.events)


class Grasp(SkillChain):
    """Pre-grasp in front of the lever bar, move in, close; FAILURE on a miss (the fingers
    close on nothing), after opening the gripper and backing off."""

    INPUT_PORTS = {**_TARGET, "pregrasp_distance": parameter(float, 0.15, "pre-grasp stand-off in front of the bar (m)")}
    OUTPUT_PORTS: dict = {}

    def make_skills(self):
        target = self.get_input("target")
        return [
            skills.ApproachPreGrasp(target, distance=float(self.get_input("pregrasp_distance"))),
            skills.MoveIn(target),
            skills.Grasp(),
        ]

    def update(self) -> Status:
        status = super().update()
        if status == Status.FAILURE and self._chain:
            skills.Release().start(self.robot)  # let go and back off before a retry
        return status


class Unlatch(ForceSkillChain):
    """Press the lever down along its arc (the gripper rolls with it) until the door gives;
    press further and test again while it does not, up to the lever's stop. FAILURE,
    after letting go, on a latch that does not release, a lever too stiff for the grip or
    a silent F/T sensor (:class:`dora_bt.skills.unlatching.Unlatch`)."""

    INPUT_PORTS = {
        **_TARGET,
        "angle": parameter(float, 0.5, "first press: turn the lever down this far (rad), then test the door's give"),
        "max_angle": parameter(float, 1.3, "never press the lever further than this (rad)"),
        "press_force": parameter(float, 70.0, "the lever's resistance taken for its stop, or too stiff (N)"),
        "give_force": parameter(float, 30.0, "a door that resists the give test with this much is latched (N)"),
    }
    OUTPUT_PORTS: dict = {}

    def make_skills(self):
        return [skills.Unlatch(self.get_input("target"), angle=float(self.get_input("angle")),
                               max_angle=float(self.get_input("max_angle")),
                               press_force=float(self.get_input("press_force")),
                               give_force=float(self.get_input("give_force")))]


class AdaptiveOpen(ForceSkillChain):
    """Open along the adaptive arc (whole-body, 100 Hz) to ``target_angle_deg`` (the door's
    angle: a door left ajar, ``target.initial_angle``, has the rest of the way to go); on the
    force limit or a lost grasp it lets go, backs off and fails, writing ``fault``."""

    INPUT_PORTS = {
        **_TARGET,
        "force_limit": parameter(float, 80.0, "let go and fail above this hand force (N)"),
        "target_angle_deg": parameter(float, 90.0, "open to this door angle (deg)"),
        "force_feedback": parameter(bool, True, "adapt the hinge estimate from the measured force (Karayiannidis et al.)"),
    }
    OUTPUT_PORTS = {"fault": PortInformation(data_type=str, required=False, description="'' or the fault kind")}

    AJAR_MARGIN_DEG = 5.0

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self.force_limit = 80.0
        self.control_output = None  # the last ControlOutput, for the recorder
        self.last_wrench_world = None

    def make_skills(self):
        self.force_limit = float(self.get_input("force_limit"))
        config = AdaptiveConfig(force_feedback=bool(self.get_input("force_feedback")))
        target = self.get_input("target")
        # A door left ajar has the rest of the way to go (at least 10 deg: a leaf measured
        # about open still gets a pull to show that it is), and AJAR_MARGIN_DEG more: the leaf's
        # angle as measured from afar adds its error to the law's (a pull door 56 deg ajar ended at
        # 89.8 deg: ajar seed 335, episode 9), and a stop at the arm's reach counts as done within
        # ``near_done`` of the goal (a push stopped there at 84 deg is pushed by its leaf to 100
        # now: seed 341, episode 17). A grasp that slips past the door's own goal (``open_enough``)
        # ends the opening as done: pulled and pushed further, grasps slipped at 92 and 95 deg, and
        # the regrasps failed on open doors (ajar seed 347, episode 13; grasp-slip campaign seed 501,
        # episode 22).
        goal = float(self.get_input("target_angle_deg"))
        open_enough = max(np.deg2rad(goal) - target.initial_angle, np.deg2rad(10.0))
        if target.initial_angle > 0.0:
            goal += self.AJAR_MARGIN_DEG
        target_angle = max(np.deg2rad(goal) - target.initial_angle, np.deg2rad(10.0))
        return [skills.AdaptiveOpen(target, config=config, force_limit=self.force_limit, target_angle=target_angle,
                                    open_enough=open_enough)]

    def on_poll(self, skill, result) -> None:
        self.control_output = skill.last_output
        self.last_wrench_world = self.robot.wrench().force_world
        super().on_poll(skill, result)
        if result.status == skills.FAILURE:
            self._set_output("fault", skill.fault_kind or "failure")
        elif result.status == skills.SUCCESS:
            self._set_output("fault", "")


class PushLeaf(ForceSkillChain):
    """Push a push door that stands too far open to grasp (``target.by == "leaf"``, from
    :class:`DetectHandle` with ``push_leaf``) open by its leaf: the closed fingers push the
    leaf's face near its free edge, the push force normal to the leaf regulated, the hand
    sliding along it, the base following into the doorway
    (:class:`dora_bt.skills.pushing.PushLeaf`). FAILURE, the hand backed off the leaf, on
    the force limit, a leaf that does not give or is lost, or a face out of reach."""

    INPUT_PORTS = {
        **_TARGET,
        "force_limit": parameter(float, 80.0, "back off and fail above this hand force (N)"),
        "push_force": parameter(float, 20.0, "push at full speed up to this force normal to the leaf (N)"),
        "target_angle_deg": parameter(float, 90.0, "push the leaf to this door angle (deg)"),
    }
    OUTPUT_PORTS: dict = {}

    def make_skills(self):
        return [skills.PushLeaf(self.get_input("target"), force_limit=float(self.get_input("force_limit")),
                                push_force=float(self.get_input("push_force")),
                                target_angle=np.deg2rad(float(self.get_input("target_angle_deg"))))]


class OpensBy(RobotBehaviour):
    """Condition: SUCCESS when ``target`` (a DoorTarget) is opened ``by`` its ``"handle"``
    or its ``"leaf"`` (:attr:`dora_bt.skills.DoorTarget.by`)."""

    NODE_TYPE = "Condition"
    INPUT_PORTS = {
        **_TARGET,
        "by": parameter(str, "leaf", "'handle' or 'leaf'"),
    }
    OUTPUT_PORTS: dict = {}

    def update(self) -> Status:
        target = self.input_or_none("target")
        by = None if target is None else target.by
        self.feedback_message = f"target opened by {by!r}"
        return Status.SUCCESS if by == self.get_input("by") else Status.FAILURE


class DoorAjar(RobotBehaviour):
    """Condition: SUCCESS when ``target`` (a DoorTarget) was measured ajar, its leaf
    turned from closed (:attr:`dora_bt.skills.DoorTarget.initial_angle` > 0), and it opens
    the way ``opens`` says (``"push"``, ``"pull"`` or ``"any"``)."""

    NODE_TYPE = "Condition"
    INPUT_PORTS = {
        **_TARGET,
        "opens": parameter(str, "any", "'push', 'pull' or 'any'"),
    }
    OUTPUT_PORTS: dict = {}

    def update(self) -> Status:
        opens = self.get_input("opens")
        if opens not in ("push", "pull", "any"):
            raise DoraError(f"DoorAjar opens={opens!r}: expected 'push', 'pull' or 'any'")
        target = self.input_or_none("target")
        if target is None:
            self.feedback_message = "no target"
            return Status.FAILURE
        ajar = target.initial_angle > 0.0 and opens in ("any", target.opens)
        self.feedback_message = (f"a {target.opens} door, {math.degrees(target.initial_angle):.0f} deg open "
                                 f"({'ajar' if ajar else 'not what is asked'})")
        return Status.SUCCESS if ajar else Status.FAILURE


class Release(SkillChain):
    """Open the fingers and back off along the approach axis; with ``home``, then fold the
    arm home (:class:`dora_bt.skills.ArmHome`), the wrist camera looking ahead again."""

    INPUT_PORTS = {
        "backoff": parameter(float, 0.15, "back off along the approach axis (m)"),
        "home": parameter(bool, False, "then fold the arm home, the wrist camera looking ahead"),
    }
    OUTPUT_PORTS: dict = {}

    def make_skills(self):
        chain = [skills.Release(backoff=float(self.get_input("backoff")))]
        return chain + [skills.ArmHome()] if bool(self.get_input("home")) else chain


class FaultIs(RobotBehaviour):
    """Condition: SUCCESS when the ``fault`` key holds ``kind`` (e.g. lost_grasp)."""

    NODE_TYPE = "Condition"
    INPUT_PORTS = {
        "fault": PortInformation(data_type=str, description="fault written by AdaptiveOpen"),
        "kind": parameter(str, "lost_grasp", "the fault kind to test for"),
    }
    OUTPUT_PORTS: dict = {}

    def update(self) -> Status:
        fault = self.input_or_none("fault")
        self.feedback_message = f"fault is {fault!r}"
        return Status.SUCCESS if fault == self.get_input("kind") else Status.FAILURE
