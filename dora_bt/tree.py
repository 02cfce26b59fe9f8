"""Trees from BehaviorTree.CPP v4 XML (``trees/*.xml``) and the tick loop.

One tick is a fixed slice of simulated time (``TICK_DT``): the loop ticks the tree,
then lets the robot advance by that slice, then calls the post-tick handlers (the
Rerun recorder is one).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Callable

import py_trees
from py_trees.parsers.behaviour_tree_xml import XMLParserError, parse_behaviour_tree_xml
from py_trees.ports import PortInformation, PortsMixin

from .errors import TreeError
from .interface import Robot

TREES_DIR = Path(__file__).resolve().parent.parent / "trees"
DEFAULT_TREE = TREES_DIR / "open_door.xml"
TICK_DT = 0.05  # s of simulated time per tick


class SimTimeout(PortsMixin, py_trees.decorators.Decorator):
    """Fail the child once ``seconds`` of *robot* time have passed since it started
    (py_trees' own Timeout uses the wall clock, which a faster-than-real-time simulation outruns)."""

    INPUT_PORTS: dict[str, PortInformation] = {}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, seconds: float = 300.0, **kwargs: Any):
        super().__init__(name=name, child=child)
        self.seconds = float(seconds)
        self.robot: Robot | None = None
        self._t0 = 0.0
        self.timed_out = False

    def setup(self, **kwargs: Any) -> None:
        self.robot = kwargs["robot"]

    def initialise(self) -> None:
        self._t0 = self.robot.time
        self.timed_out = False

    def update(self) -> py_trees.common.Status:
        if self.robot.time - self._t0 > self.seconds:
            self.timed_out = True
            self.feedback_message = f"time limit of {self.seconds:.0f} s reached"
            return py_trees.common.Status.FAILURE
        return self.decorated.status


def blackboard_value(name: str):
    """The value of the first blackboard key whose last path component is ``name``
    (subtrees namespace their keys: ``/FirstAttempt/handle``), or None."""
    for key, value in py_trees.blackboard.Blackboard.storage.items():
        if key.rsplit("/", 1)[-1] == name:
            return value
    return None


def node_registry() -> dict[str, type]:
    """Every node a dora-bt tree may name (the parser uses exactly this table)."""
    from . import behaviours

    return {name: getattr(behaviours, name) for name in behaviours.NODES} | {"SimTimeout": SimTimeout}


def load_tree(path: str | Path | None = None) -> py_trees.behaviour.Behaviour:
    """Parse a BehaviorTree.CPP v4 XML file into a py_trees root; raise TreeError on any fault."""
    path = Path(path) if path is not None else DEFAULT_TREE
    if not path.is_file():
        raise TreeError(path, "no such file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise TreeError(path, f"malformed XML ({exc})") from None
    if root.tag != "root" or root.get("BTCPP_format") != "4":
        raise TreeError(path, 'expected <root BTCPP_format="4">')
    registry = node_registry()
    known = registry.keys() | {"Sequence", "Fallback", "Selector", "Parallel", "BehaviorTree", "SubTree", "root"}
    known |= {"Retry", "Inverter", "Repeat", "Timeout", "TreeNodesModel"}
    for elem in root.iter():
        if elem.tag not in known and not _inside_model(root, elem):
            raise TreeError(path, f"unknown node <{elem.tag}> (dora-bt nodes lists the known ones)")
    try:
        return parse_behaviour_tree_xml(str(path), node_registry=registry)
    except (XMLParserError, ValueError, TypeError, KeyError, NotImplementedError, AssertionError) as exc:
        raise TreeError(path, str(exc).splitlines()[0]) from None


def _inside_model(root: ET.Element, elem: ET.Element) -> bool:
    for model in root.iter("TreeNodesModel"):
        if elem in list(model.iter()):
            return True
    return False


def groot_nodes_model() -> str:
    """A Groot2 ``<TreeNodesModel>`` from the behaviours' ports and constructor parameters."""
    import inspect

    root = ET.Element("root", BTCPP_format="4")
    model = ET.SubElement(root, "TreeNodesModel")
    for name, cls in sorted(node_registry().items()):
        kind = "Decorator" if issubclass(cls, py_trees.decorators.Decorator) else "Action"
        node = ET.SubElement(model, kind, ID=name)
        for port, info in cls.input_ports().items():
            ET.SubElement(node, "input_port", name=port).text = info.description
        for port, info in cls.output_ports().items():
            ET.SubElement(node, "output_port", name=port).text = info.description
        for pname, param in inspect.signature(cls.__init__).parameters.items():
            if pname in ("self", "name", "child", "kwargs") or param.kind is param.VAR_KEYWORD:
                continue
            default = "" if param.default is inspect.Parameter.empty else str(param.default)
            ET.SubElement(node, "input_port", name=pname, default=default)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def tick_until_done(
    tree: py_trees.trees.BehaviourTree,
    robot: Robot,
    time_limit: float,
    post_tick: list[Callable[[py_trees.trees.BehaviourTree], None]] = (),
    tick_dt: float = TICK_DT,
) -> py_trees.common.Status:
    """Tick ``tree`` every ``tick_dt`` s of robot time until it leaves RUNNING or
    ``time_limit`` s pass (the root is then preempted and the robot stopped).
    Returns the root's last status: RUNNING means the time limit was reached."""
    t_end = robot.time + time_limit
    status = py_trees.common.Status.RUNNING
    while True:
        tree.tick()
        status = tree.root.status
        for handler in post_tick:
            handler(tree)
        if status != py_trees.common.Status.RUNNING:
            break
        if robot.time >= t_end:
            tree.root.stop(py_trees.common.Status.INVALID)  # preempt whatever runs: it stops its motion
            break
        robot.step(tick_dt)
    robot.stop()
    return status
