"""One door opening, step by step: the skills in order and blocking runners (for
benches and tests; the behaviour tree runs the same skills as py_trees leaves, see
:mod:`dora_bt.behaviours.manipulation`).

The steps, in order (:func:`door_opening_skills`)::

    ApproachPreGrasp  hand ``pregrasp_distance`` in front of the bar, fingers open
    MoveIn            hand onto the bar (the hand frame's origin on the bar's axis)
    Grasp             close; a miss is an (almost) empty-closed final width
    Unlatch           turn the lever down along its arc about the spindle
    AdaptiveOpen      the adaptive arc (dora_bt.control) at 100 Hz in the robot's loop,
                      the base following (AdaptiveOpen's ``base`` option)
    Release           open the fingers and back off along the approach axis
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..control import AdaptiveConfig
from ..interface import Robot
from .grasping import ApproachPreGrasp, Grasp, MoveIn, Release
from .opening import AdaptiveOpen
from .skill import FAILURE, SUCCESS, Skill, SkillResult
from .target import DoorTarget, resolve_grasp_yaw
from .unlatching import Unlatch


def door_opening_skills(target: DoorTarget, *, config: AdaptiveConfig = AdaptiveConfig(), force_limit: float = 80.0,
                        target_angle: float = math.pi / 2, unlatch_angle: float = 0.5,
                        pregrasp_distance: float = 0.15, grasp_yaw: float | None = None,
                        **open_kwargs) -> list[Skill]:
    """The steps of one door opening, in order. ``AdaptiveOpen`` is wired to the
    ``Grasp`` and ``Unlatch`` before it by :func:`run_sequence` (grasp width, start pose)."""
    yaw = resolve_grasp_yaw(target, grasp_yaw)
    return [
        ApproachPreGrasp(target, pregrasp_distance, yaw),
        MoveIn(target, yaw),
        Grasp(),
        Unlatch(target, angle=unlatch_angle, yaw=yaw),
        AdaptiveOpen(target, config=config, force_limit=force_limit, target_angle=target_angle, **open_kwargs),
        Release(),
    ]


def run_skill(robot: Robot, skill: Skill, dt: float = 0.05, on_poll=None) -> SkillResult:
    """Start ``skill`` and poll it every ``dt`` s of robot time until it ends (blocking;
    for benches and tests). ``on_poll(skill, result)`` is called after every poll."""
    skill.start(robot)
    while True:
        robot.step(dt)
        result = skill.poll(robot)
        if on_poll is not None:
            on_poll(skill, result)
        if result.done:
            return result


@dataclass
class SequenceResult:
    """Outcome of :func:`run_sequence`: each step's name and final result, in order."""

    steps: list[tuple[str, SkillResult]]
    skills: list[Skill]

    @property
    def success(self) -> bool:
        return bool(self.steps) and len(self.steps) == len(self.skills) and all(
            r.status == SUCCESS for _, r in self.steps)

    @property
    def failed_step(self) -> str | None:
        for name, r in self.steps:
            if r.status == FAILURE:
                return name
        return None

    def skill(self, name: str) -> Skill:
        for s in self.skills:
            if s.name == name:
                return s
        raise KeyError(name)


def run_sequence(robot: Robot, skills: list[Skill], dt: float = 0.05, on_poll=None) -> SequenceResult:
    """Run the skills one after another (blocking), stopping at the first failure.

    ``AdaptiveOpen`` gets the preceding ``Grasp``'s width and ``Unlatch``'s pressed
    pose unless they were set explicitly.
    """
    done: list[tuple[str, SkillResult]] = []
    grasp_width, T_pressed = None, None
    for skill in skills:
        if isinstance(skill, AdaptiveOpen):
            if skill.grasp_width is None:
                skill.grasp_width = grasp_width
            if skill.T_start is None:
                skill.T_start = T_pressed
        result = run_skill(robot, skill, dt, on_poll)
        done.append((skill.name, result))
        if isinstance(skill, Grasp):
            grasp_width = skill.grasp_width
        if isinstance(skill, Unlatch):
            T_pressed = skill.T_pressed
        if result.status != SUCCESS:
            break
    return SequenceResult(done, list(skills))


def open_door_sequence(robot: Robot, target: DoorTarget, dt: float = 0.05, on_poll=None, **kwargs) -> SequenceResult:
    """Approach, grasp, unlatch, open and release (:func:`door_opening_skills` with
    ``kwargs``), polling every ``dt`` s."""
    return run_sequence(robot, door_opening_skills(target, **kwargs), dt, on_poll)
