"""BehaviorTree.CPP v4's built-in leaves (``include/behaviortree_cpp/actions``)."""

from __future__ import annotations

from typing import Any

import py_trees

from .ports import INOUT, PortSpec, PortValueError, convert_from_string, unsigned
from .runtime import FAILURE, IDLE, RUNNING, SUCCESS, LeafNode, TreeRuntimeError


class AlwaysSuccess(LeafNode):
    """SUCCESS."""

    def bt_tick(self):
        return SUCCESS
        yield  # pragma: no cover


class AlwaysFailure(LeafNode):
    """FAILURE."""

    NODE_TYPE = "Action"

    def bt_tick(self):
        return FAILURE
        yield  # pragma: no cover


class StatefulLeaf(LeafNode):
    """BehaviorTree.CPP's ``StatefulActionNode``: ``on_start`` when idle, ``on_running``
    while RUNNING, ``on_halted`` when halted while RUNNING. Ticked again after it completed
    (and before its parent reset it) it returns what it returned, without running."""

    def bt_tick(self):
        prev = self.status
        if prev is IDLE:
            return self.on_start()
        if prev is RUNNING:
            return self.on_running()
        return prev
        yield  # pragma: no cover

    def on_start(self):
        raise NotImplementedError

    def on_running(self):
        raise NotImplementedError

    def on_halted(self) -> None:
        pass

    def halt(self) -> None:
        if self.status is RUNNING:
            self.on_halted()
        self.status = IDLE


class Sleep(StatefulLeaf):
    """RUNNING for ``msec`` ms of the tree's clock (the robot's time in a mission), then SUCCESS."""

    PORTS = {"msec": PortSpec("msec", type=unsigned)}

    def __init__(self, name):
        super().__init__(name)
        self.waiting = False
        self.timer = None

    def on_start(self):
        msec = int(self.port("msec"))
        if msec <= 0:
            return SUCCESS
        self.status = RUNNING
        self.waiting = True
        self.timer = self.bt_context.add_timer(msec / 1000.0, self._expired)
        self.feedback_message = f"sleeping {msec} ms"
        return RUNNING

    def _expired(self) -> None:
        self.bt_context.emit_wake_up()
        self.waiting = False

    def on_running(self):
        return RUNNING if self.waiting else SUCCESS

    def on_halted(self) -> None:
        self.waiting = False
        self.bt_context.cancel_timer(self.timer)


class Script(LeafNode):
    """Run the script ``code`` in the node's blackboard; SUCCESS."""

    PORTS = {"code": PortSpec("code", type=str, description="Piece of code that can be parsed")}

    def bt_tick(self):
        self.run_script(self.script(str(self.port("code"))))
        return SUCCESS
        yield  # pragma: no cover


class ScriptCondition(LeafNode):
    """SUCCESS if the script ``code`` is true, else FAILURE."""

    NODE_TYPE = "Condition"
    PORTS = {"code": PortSpec("code", type=str, description="Piece of code that can be parsed. Must return false or true")}

    def bt_tick(self):
        return SUCCESS if self.script_true(self.script(str(self.port("code")))) else FAILURE
        yield  # pragma: no cover


class SetBlackboard(LeafNode):
    """Write ``value`` (a literal, or ``{key}`` to copy an entry) into the entry named by
    ``output_key``; a string written into an existing entry of another type is converted."""

    PORTS = {
        "value": PortSpec("value", type=str, description="Value to be written into the output_key"),
        "output_key": PortSpec("output_key", INOUT, str, description="Name of the blackboard entry where the value should be written"),
    }

    def bt_tick(self):
        storage = py_trees.blackboard.Blackboard.storage
        output_key = str(self.port("output_key"))
        binding = self.bt_ports.get("value")
        if binding is None:
            raise TreeRuntimeError(self, "missing port [value]")
        if binding.key is not None:
            if binding.key not in storage:
                raise TreeRuntimeError(self, "Can't find the port referred by [value]")
            value: Any = storage[binding.key]
        else:
            value = binding.value
        destination = self.bt_scope.resolve(output_key)
        existing = storage.get(destination)
        if isinstance(value, str) and existing is not None and not isinstance(existing, str):
            try:
                value = convert_from_string(value, type(existing), f"[{output_key}]")
            except PortValueError as exc:
                raise TreeRuntimeError(self, f"Can't convert string [{value}] to the type of [{output_key}]: {exc}") from None
        storage[destination] = value
        return SUCCESS
        yield  # pragma: no cover


class UnsetBlackboard(LeafNode):
    """Remove the entry ``key``; SUCCESS."""

    PORTS = {"key": PortSpec("key", type=str, description="Key of the entry to remove")}

    def bt_tick(self):
        py_trees.blackboard.Blackboard.storage.pop(self.bt_scope.resolve(str(self.port("key"))), None)
        return SUCCESS
        yield  # pragma: no cover


ACTIONS = {
    "AlwaysSuccess": AlwaysSuccess,
    "AlwaysFailure": AlwaysFailure,
    "Sleep": Sleep,
    "Script": Script,
    "ScriptCondition": ScriptCondition,
    "SetBlackboard": SetBlackboard,
    "UnsetBlackboard": UnsetBlackboard,
}
