"""What every dora-bt behaviour shares: the robot comes in through ``setup(robot=...)``.

The lifecycle follows py_trees_ros's action clients: ``setup`` takes resources,
``initialise`` starts the motion (and reads the ports), ``update`` only polls and sets
``feedback_message``, ``terminate`` stops the motion when a parent preempts
(RUNNING -> INVALID, BehaviorTree.CPP's halt).

Settings are input ports with defaults (:func:`parameter`), as in BehaviorTree.CPP: an
XML attribute sets them with a literal (``distance="2.5"``) or a blackboard entry
(``distance="{standoff}"``).
"""

from __future__ import annotations

from typing import Any

import py_trees
from py_trees.ports import NoDataAvailable, PortInformation

from ..bt.ports import Behaviour
from ..errors import DoraError
from ..interface import Robot


def parameter(data_type: type, default: Any, description: str) -> PortInformation:
    """An input port with a default: a setting of the behaviour (say the unit in ``description``)."""
    return PortInformation(data_type=data_type, default_value=default, required=False, description=description)


class RobotBehaviour(Behaviour):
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
