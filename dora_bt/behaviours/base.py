"""What every dora-bt behaviour shares: the robot comes in through ``setup(robot=...)``.

The lifecycle follows py_trees_ros's action clients: ``setup`` takes resources,
``initialise`` starts the motion, ``update`` only polls and sets ``feedback_message``,
``terminate`` stops the motion when a parent preempts (RUNNING -> INVALID).
"""

from __future__ import annotations

from typing import Any

import py_trees
from py_trees.ports import BehaviourWithPorts, NoDataAvailable

from ..errors import DoraError
from ..interface import Robot


class RobotBehaviour(BehaviourWithPorts):
    """A behaviour with ports that acts through a :class:`dora_bt.interface.Robot`.

    Abstract (declares no ports), so py_trees does not register it as a tree node.
    """

    def __init__(self, name: str, **kwargs: Any):
        super().__init__(name=name, **kwargs)
        self.robot: Robot | None = None
        self.events: list[str] = []  # what happened, for the recorder's text log

    def setup(self, **kwargs: Any) -> None:
        robot = kwargs.get("robot")
        if robot is None:
            raise DoraError(f"behaviour {self.name!r} needs setup(robot=...)")
        self.robot = robot

    def event(self, text: str) -> None:
        self.events.append(text)
        self.feedback_message = text

    def input_or_none(self, port: str):
        """Input value, or None when the key holds no data yet."""
        try:
            return self.get_input(port)
        except (NoDataAvailable, KeyError):
            return None


Status = py_trees.common.Status
