"""dora-bt's trees: the tree language (:mod:`dora_bt.bt`) with dora-bt's behaviours, and the tick loop.

``load_tree(path, nodes=None)`` loads a BehaviorTree.CPP v4 file with BehaviorTree.CPP's
built-in nodes, dora-bt's behaviours (:mod:`dora_bt.behaviours`, imported only when a
tree names one) and ``nodes`` (XML ID -> behaviour class, e.g. from a user's module).

One tick is a fixed slice of simulated time (``TICK_DT``): the loop ticks the tree
(one BehaviorTree.CPP ``tickOnce``), then lets the robot advance by that slice, then
calls the post-tick handlers (the Rerun recorder is one).
"""

from __future__ import annotations

import importlib
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Callable, Mapping

import py_trees

from .bt import Registry, TreeProblems, TreeRoot, check_tree as _check_tree, load_tree as _load_tree
from .bt.ports import INOUT, INPUT, OUTPUT, type_name
from .interface import Robot

TREES_DIR = Path(__file__).resolve().parent.parent / "trees"
DEFAULT_TREE = TREES_DIR / "open_door.xml"
KITCHEN_TREE = TREES_DIR / "open_kitchen.xml"  # the kitchen scene's default: its target front, drawer or door
LID_TREE = TREES_DIR / "open_lid.xml"  # the door-opening scene's default: the thesis's box lid

TICK_DT = 0.05  # s of simulated time per tick

__all__ = ["DEFAULT_TREE", "KITCHEN_TREE", "LID_TREE", "TICK_DT", "TREES_DIR", "TreeProblems", "blackboard_value",
           "check_tree", "dora_nodes", "groot_nodes_model", "load_tree", "registry", "scene_tree", "tick_until_done"]


def scene_tree(scene: str) -> Path:
    """The tree ``dora-bt run --scene SCENE`` runs when it names none: the kitchen's front,
    the door-opening scene's box lid, elsewhere the door."""
    return {"kitchen": KITCHEN_TREE, "door-opening": LID_TREE}.get(scene, DEFAULT_TREE)


# The XML IDs of dora-bt's own behaviours (dora_bt.behaviours), listed here so that a tree
# that names none of them loads without importing perception, skills and control.
DORA_NODES = (
    "DetectDoor",
    "RemeasureIfAtEdge",
    "Navigate",
    "NavigateToHandle",
    "TurnInPlace",
    "BackUp",
    "DetectHandle",
    "LookAtHandle",
    "Grasp",
    "Unlatch",
    "AdaptiveOpen",
    "OpensBy",
    "DoorAjar",
    "DoorwayClear",
    "PushLeaf",
    "Release",
    "FaultIs",
    "PassThrough",
    "NavigateToFront",
    "DetectFront",
    "GraspFront",
    "OpenFront",
    "ReleaseFront",
)


def dora_node_names() -> tuple[str, ...]:
    """The IDs of dora-bt's own behaviours (without importing them)."""
    return DORA_NODES


def dora_nodes() -> dict[str, type]:
    """dora-bt's own behaviours by XML ID (imports perception, skills and control)."""
    behaviours = importlib.import_module("dora_bt.behaviours")
    return {name: getattr(behaviours, name) for name in dora_node_names()}


class _DoraRegistry(Registry):
    """The built-ins and ``nodes``, plus dora-bt's behaviours looked up when first named."""

    def get(self, name: str):
        model = super().get(name)
        if model is None and name in dora_node_names():
            self.add(name, dora_nodes()[name], "dora_bt.behaviours")
            model = super().get(name)
        return model

    def __contains__(self, name: str) -> bool:
        return super().__contains__(name) or name in dora_node_names()

    def ids(self) -> list[str]:
        return sorted(set(super().ids()) | set(dora_node_names()))


def registry(nodes: Mapping[str, type] | None = None, origins: Mapping[str, str] | None = None) -> Registry:
    """The node registry of a dora-bt tree: built-ins, dora-bt's behaviours, ``nodes``."""
    clash = set(nodes or {}) & set(dora_node_names())
    if clash:
        from .bt import NodeModuleError

        name = sorted(clash)[0]
        raise NodeModuleError(f"node {name!r} ({(origins or {}).get(name, 'nodes')}) takes the name of a dora-bt behaviour")
    return _DoraRegistry(nodes, origins)


def load_tree(path: str | Path | None = None, nodes: Mapping[str, type] | None = None,
              clock: Callable[[], float] | None = None) -> TreeRoot:
    """A BehaviorTree.CPP v4 tree (file or XML text; default ``trees/open_door.xml``) as a
    py_trees root. Raises :class:`dora_bt.bt.TreeProblems` (``file:line: message``)."""
    return _load_tree(DEFAULT_TREE if path is None else path, registry=registry(nodes), clock=clock)


def check_tree(path: str | Path, nodes: Mapping[str, type] | None = None, origins: Mapping[str, str] | None = None):
    """Every problem of a tree file (:class:`dora_bt.bt.Problem`), errors first."""
    return _check_tree(path, registry=registry(nodes, origins))


def blackboard_value(name: str):
    """The value of the first blackboard key whose last path component is ``name``
    (subtrees namespace their keys: ``/FirstAttempt/handle``), or None."""
    for key, value in py_trees.blackboard.Blackboard.storage.items():
        if key.rsplit("/", 1)[-1] == name and not key.startswith("/__literals__/"):
            return value
    return None


def _default_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return ";".join(_default_text(v) for v in value)
    if isinstance(value, py_trees.common.Status):
        return "IDLE" if value is py_trees.common.Status.INVALID else value.name
    return str(value)


def groot_nodes_model(nodes: Mapping[str, type] | None = None, origins: Mapping[str, str] | None = None,
                      include_builtin: bool = False) -> str:
    """Groot2's ``<TreeNodesModel>`` of dora-bt's behaviours and ``nodes`` (the built-ins too
    with ``include_builtin``), with each port's direction, type, default and description,
    as BehaviorTree.CPP's ``writeTreeNodesModelXML`` writes it."""
    reg = registry(nodes, origins)
    for name in dora_node_names():
        reg.get(name)
    root = ET.Element("root", BTCPP_format="4")
    model = ET.SubElement(root, "TreeNodesModel")
    for name in reg.ids():
        node = reg.get(name)
        if node.builtin and not include_builtin:
            continue
        element = ET.SubElement(model, node.kind, ID=name)
        for port, spec in node.ports.items():
            tag = {INPUT: "input_port", OUTPUT: "output_port", INOUT: "inout_port"}[spec.direction]
            attrs = {"name": port, "type": type_name(spec.type)}
            if spec.default is not None:
                attrs["default"] = _default_text(spec.default)
            ET.SubElement(element, tag, attrs).text = spec.description or None
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def tick_until_done(
    tree: py_trees.trees.BehaviourTree,
    robot: Robot,
    time_limit: float,
    post_tick: list[Callable[[py_trees.trees.BehaviourTree], None]] = (),
    tick_dt: float = TICK_DT,
    timing=None,
) -> py_trees.common.Status:
    """Tick ``tree`` every ``tick_dt`` s of robot time until it leaves RUNNING or
    ``time_limit`` s pass (the tree is then halted and the robot stopped).
    Returns the root's last status: RUNNING means the time limit was reached.
    ``timing`` (a :class:`dora_bt.world.timing.Breakdown`) gets the loop's wall time and,
    if it splits, the tree's ticks as "tree" and each handler's calls as its
    ``timing_part`` ("other" if none)."""
    tick = lambda: _tick(tree)  # noqa: E731
    if timing is not None:
        if timing.split:
            tick = timing.wrap("tree", tick)
            post_tick = [timing.wrap(getattr(h, "timing_part", "other"), h) for h in post_tick]
        timing.start()
    t_end = robot.time + time_limit
    status = py_trees.common.Status.RUNNING
    while True:
        tick()
        status = tree.root.status
        for handler in post_tick:
            handler(tree)
        if status != py_trees.common.Status.RUNNING:
            break
        if robot.time >= t_end:
            tree.root.stop(py_trees.common.Status.INVALID)  # halt whatever runs: it stops its motion
            break
        robot.step(tick_dt)
    robot.stop()
    if timing is not None:
        timing.stop()
    return status


def _tick(tree: py_trees.trees.BehaviourTree) -> None:
    """``tree.tick()``. Without visitors, py_trees' tick still walks the whole tree once
    more after ticking it (to show each node to the visitors that want them all): the
    same tick without that walk, handlers and count as py_trees runs them."""
    if tree.visitors or "tick" in vars(tree) or type(tree).tick is not py_trees.trees.BehaviourTree.tick:
        tree.tick()
        return
    for handler in tree.pre_tick_handlers:
        handler(tree)
    for _ in tree.root.tick():
        pass
    for handler in tree.post_tick_handlers:
        handler(tree)
    tree.count += 1
