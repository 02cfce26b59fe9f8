"""How a dora-bt tree ticks: BehaviorTree.CPP v4's execution model on py_trees behaviours.

Every node is a py_trees behaviour and a tree is a py_trees tree, so py_trees' tools
(``BehaviourTree``, visitors, ``tip()``, ``iterate()``) work as usual. What changes is
how a parent ticks a child, which follows BehaviorTree.CPP's ``TreeNode::executeTick``:

* the child's pre-conditions (``_failureIf``, ``_successIf``, ``_skipIf``, ``_while``) may
  decide its status without ticking it; its post-conditions (``_onSuccess``,
  ``_onFailure``, ``_post``) run when it completes; ``_onHalted`` when it is halted;
* a child can be *skipped*: it returns :data:`SKIPPED` to its parent and keeps its idle
  status (py_trees' ``INVALID``, BehaviorTree.CPP's ``IDLE``);
* a parent *halts* a child only if it is RUNNING (``terminate(INVALID)``, py_trees'
  preemption) and otherwise just resets it to idle;
* :class:`TreeRoot` ticks like ``Tree::tickOnce``: it ticks the root again within the same
  tick while the root is RUNNING and a node asked to be woken up (``Repeat``,
  ``RetryUntilSuccessful``, ``SequenceWithMemory`` after a child that finished at once,
  a ``Sleep``/``Delay``/``Timeout`` timer that expired).

Time is the tree's clock: ``setup(robot=...)`` makes it the robot's (simulated) time,
``setup(clock=...)`` any callable; without either it is the wall clock. Timers fire when
the tree is ticked after their deadline, as BehaviorTree.CPP's timer thread would have
fired them between two ticks.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

import py_trees

from ..errors import DoraError

Status = py_trees.common.Status
RUNNING, SUCCESS, FAILURE, IDLE = Status.RUNNING, Status.SUCCESS, Status.FAILURE, Status.INVALID


class _Skipped:
    """BehaviorTree.CPP's ``NodeStatus::SKIPPED``: returned to the parent, never a node's status."""

    name = value = "SKIPPED"
    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "SKIPPED"

    def __reduce__(self):
        return (_Skipped, ())


SKIPPED = _Skipped()
Result = Any  # Status | _Skipped


def completed(status) -> bool:
    return status is SUCCESS or status is FAILURE


class TreeRuntimeError(DoraError):
    """A tree that cannot go on: a script that fails, a port without data, a bad status."""

    def __init__(self, node: py_trees.behaviour.Behaviour | None, reason: str):
        self.node, self.reason = node, reason
        where = ""
        if node is not None:
            where = f"node {node_path(node)!r}"
            source = getattr(node, "bt_source", None)
            if source is not None:
                where += f" ({source})"
            where += ": "
        super().__init__(f"{where}{reason}")


def node_path(node) -> str:
    return getattr(node, "bt_path", None) or node.name


# -- the tree's clock, wake-up signal and timers -------------------------------------


class TreeContext:
    """What all nodes of one tree share: the clock, the wake-up signal and the timers."""

    def __init__(self, clock: Callable[[], float] | None = None):
        self.clock: Callable[[], float] = clock or time.monotonic
        self.tick_count = 0  # tickOnce calls so far
        self._wake = False
        self._timers: dict[int, tuple[float, int, Callable[[], None]]] = {}
        self._ids = itertools.count(1)

    def now(self) -> float:
        return float(self.clock())

    # wake-up signal (BehaviorTree.CPP's WakeUpSignal)
    def emit_wake_up(self) -> None:
        self._wake = True

    def consume_wake_up(self) -> bool:
        wake, self._wake = self._wake, False
        return wake

    # timers (BehaviorTree.CPP's TimerQueue, on the tree's clock)
    def add_timer(self, seconds: float, callback: Callable[[], None]) -> int:
        timer_id = next(self._ids)
        self._timers[timer_id] = (self.now() + seconds, timer_id, callback)
        return timer_id

    def cancel_timer(self, timer_id: int | None) -> None:
        if timer_id is not None:
            self._timers.pop(timer_id, None)

    def fire_due_timers(self) -> None:
        now = self.now()
        due = sorted(t for t in self._timers.values() if t[0] <= now)
        for _, timer_id, callback in due:
            if self._timers.pop(timer_id, None) is not None:
                callback()


# -- blackboard scopes ---------------------------------------------------------------


class Scope:
    """One BehaviorTree.CPP blackboard: the main tree's, or one SubTree instance's.

    Entries live in py_trees' blackboard under absolute keys: the main tree's ``door`` is
    ``/door``; a SubTree instance's own entries sit under its namespace
    (``/FirstAttempt/handle``). A SubTree's port remapping (``door="{door}"``) makes its
    ``door`` the parent's; ``_autoremap`` does so for every key not starting with ``_``; a
    literal remapping (``speed="0.5"``) is a constant of the instance; ``@key`` is always
    the main tree's. The resolution is static, as BehaviorTree.CPP's is.
    """

    def __init__(
        self,
        namespace: str = "/",
        parent: "Scope | None" = None,
        remap: dict[str, str] | None = None,
        constants: dict[str, str] | None = None,
        autoremap: bool = False,
    ):
        self.namespace = namespace if namespace.endswith("/") else namespace + "/"
        self.parent = parent
        self.remap = dict(remap or {})
        self.constants = dict(constants or {})
        self.autoremap = autoremap

    @property
    def root(self) -> "Scope":
        scope = self
        while scope.parent is not None:
            scope = scope.parent
        return scope

    def lookup(self, key: str) -> tuple[str, str | None]:
        """``(absolute key, constant text or None)`` for ``key`` as a node in this scope names it."""
        if key.startswith("@"):
            return self.root.lookup(key[1:])
        if key in self.constants:
            return self.namespace + key, self.constants[key]
        if self.parent is not None:
            if key in self.remap:
                return self.parent.lookup(self.remap[key])
            if self.autoremap and not key.startswith("_"):
                return self.parent.lookup(key)
        return self.namespace + key, None

    def resolve(self, key: str) -> str:
        return self.lookup(key)[0]


class ScopeEnvironment:
    """A script's view of the blackboard: names resolve through the node's scope."""

    enums: dict[str, int] = {}

    def __init__(self, scope: Scope):
        self.scope = scope

    def get(self, name: str) -> Any:
        return py_trees.blackboard.Blackboard.storage[self.scope.resolve(name)]

    def contains(self, name: str) -> bool:
        return self.scope.resolve(name) in py_trees.blackboard.Blackboard.storage

    def set(self, name: str, value: Any) -> None:
        py_trees.blackboard.Blackboard.storage[self.scope.resolve(name)] = value


# -- pre- and post-conditions --------------------------------------------------------

PRE_CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while")  # BehaviorTree.CPP's PreCond order
POST_CONDITIONS = ("_onHalted", "_onFailure", "_onSuccess", "_post")


def run_script(node, scope: Scope, script, what: str):
    """Evaluate a parsed script in ``scope`` for ``node``; a ScriptError becomes a
    TreeRuntimeError naming the node and the attribute (``what``)."""
    from .scripting import ScriptError

    try:
        return script.evaluate(ScopeEnvironment(scope))
    except ScriptError as exc:
        raise TreeRuntimeError(node, f"{what}: {exc}") from None


def script_is_true(node, scope: Scope, script, what: str) -> bool:
    """A script's value as BehaviorTree.CPP's conditions read it (``cast<bool>``)."""
    from .scripting import ScriptError, truthy

    value = run_script(node, scope, script, what)
    try:
        return truthy(value)
    except ScriptError as exc:
        raise TreeRuntimeError(node, f"{what}: {exc}") from None


@dataclass
class Conditions:
    """A node's pre/post-condition scripts (parsed), evaluated in the node's scope."""

    scope: Scope
    scripts: dict[str, Any] = field(default_factory=dict)  # attribute -> Script

    def _run(self, node, attribute: str):
        return run_script(node, self.scope, self.scripts[attribute], attribute)

    def _true(self, node, attribute: str) -> bool:
        return script_is_true(node, self.scope, self.scripts[attribute], attribute)

    def pre(self, node) -> Result | None:
        """BehaviorTree.CPP's ``checkPreConditions``: a status that replaces the tick, or None."""
        for attribute in PRE_CONDITIONS:
            if attribute not in self.scripts:
                continue
            if node.status is IDLE:
                if self._true(node, attribute):
                    if attribute == "_failureIf":
                        return FAILURE
                    if attribute == "_successIf":
                        return SUCCESS
                    if attribute == "_skipIf":
                        return SKIPPED
                elif attribute == "_while":
                    return SKIPPED
            elif node.status is RUNNING and attribute == "_while":
                if not self._true(node, attribute):
                    halt_node(node)
                    return SKIPPED
        return None

    def post(self, node, status: Result) -> None:
        if status is SUCCESS and "_onSuccess" in self.scripts:
            self._run(node, "_onSuccess")
        elif status is FAILURE and "_onFailure" in self.scripts:
            self._run(node, "_onFailure")
        if "_post" in self.scripts:
            self._run(node, "_post")

    def halted(self, node) -> None:
        if "_onHalted" in self.scripts:
            self._run(node, "_onHalted")


# -- ticking and halting a child -----------------------------------------------------


def execute_tick(node) -> Iterator[py_trees.behaviour.Behaviour]:
    """Tick ``node`` as BehaviorTree.CPP's ``executeTick`` does; a generator (it yields the
    nodes ticked, for py_trees' visitors) whose return value is the node's result:
    SUCCESS, FAILURE, RUNNING or :data:`SKIPPED` (``result = yield from execute_tick(child)``)."""
    forced = getattr(node, "bt_forced", None)
    if forced is not None:  # replaying a checkpoint: the node already returned this (see replay_to)
        node.bt_forced = None
        node.status = forced
        node.bt_last = (forced, _context_tick(node))
        return forced
    conditions: Conditions | None = getattr(node, "bt_conditions", None)
    result = conditions.pre(node) if conditions is not None else None
    if result is None:
        try:
            yield from node.tick()
        except DoraError:
            raise
        except Exception as exc:  # a behaviour's own bug: name the node, keep the cause
            first_line = (str(exc).strip().splitlines() or [""])[0]
            raise TreeRuntimeError(node, f"{type(exc).__name__}: {first_line}") from exc
        result = node.bt_result if isinstance(node, BtNode) else node.status
        if result is IDLE:
            raise TreeRuntimeError(node, "returned INVALID (a node returns SUCCESS, FAILURE or RUNNING)")
    if conditions is not None and completed(result):
        conditions.post(node, result)
    if result is not SKIPPED:
        node.status = result
    node.bt_last = (result, _context_tick(node))  # what it returned, and in which tick
    return result


def replay_to(root, path: str, results: dict[str, Result]) -> list[str]:
    """Make a fresh tree pick up where an earlier run of it was when node ``path`` started:
    every child of ``path``'s ancestors that comes before the branch leading to it, and
    had completed then (``results``: node path -> what it returned), returns that result
    at its next tick without running (its outputs come back with the blackboard). The
    ancestors run as usual. Returns the paths of the nodes so set; raises KeyError if
    ``path`` is not in this tree."""
    nodes = {getattr(n, "bt_path", None): n for n in root.iterate()}
    target = nodes[path]
    forced = []
    child, parent = target, target.parent
    while parent is not None:
        for sibling in parent.children:
            if sibling is child:
                break
            result = results.get(getattr(sibling, "bt_path", None))
            if completed(result):
                sibling.bt_forced = result
                forced.append(sibling.bt_path)
        child, parent = parent, parent.parent
    return forced


def preorder(node) -> Iterator[py_trees.behaviour.Behaviour]:
    """The node, then its descendants, parents before children (BehaviorTree.CPP's
    ``applyRecursiveVisitor``; py_trees' ``iterate()`` yields children first)."""
    yield node
    for child in node.children:
        yield from preorder(child)


def _context_tick(node) -> int:
    context = getattr(node, "bt_context", None)
    return context.tick_count if context is not None else 0


def halt_node(node) -> None:
    """BehaviorTree.CPP's ``haltNode``: halt (py_trees: ``stop(INVALID)``, which calls
    ``terminate(INVALID)``), then the node's ``_onHalted`` script."""
    was_running = node.status is RUNNING
    if isinstance(node, BtNode):
        node.halt()
    elif was_running:
        node.stop(IDLE)
    node.status = IDLE
    if was_running:
        node.bt_last = (IDLE, _context_tick(node))
    conditions = getattr(node, "bt_conditions", None)
    if conditions is not None:
        conditions.halted(node)


def reset_node(node) -> None:
    """BehaviorTree.CPP's ``haltChild``/``resetChild``: halt it if RUNNING, then idle."""
    if node.status is RUNNING:
        halt_node(node)
    node.status = IDLE


# -- the built-in nodes' base classes --------------------------------------------------


class BtNode:
    """Mixin of dora-bt's built-in nodes (BehaviorTree.CPP's node library).

    Subclasses implement ``bt_tick()``, a generator returning the node's result (it may be
    :data:`SKIPPED`), and ``halt()``. Ports are read with :meth:`port`.
    """

    PORTS: dict = {}
    NODE_TYPE = "Action"
    bt_context: TreeContext
    bt_result: Result = IDLE

    def bt_init(self, context: TreeContext, scope: "Scope", ports: dict[str, Any] | None = None) -> None:
        self.bt_context = context
        self.bt_scope = scope
        self.bt_ports: dict[str, Any] = ports or {}  # port -> PortBinding
        self.bt_result = IDLE
        self._scripts: dict[str, Any] = {}

    def script(self, text: str, what: str = "code"):
        """``text`` parsed (cached: BehaviorTree.CPP re-parses only when the text changes)."""
        script = self._scripts.get(text)
        if script is None:
            from .scripting import ScriptError, parse_script

            try:
                script = self._scripts[text] = parse_script(text)
            except ScriptError as exc:
                raise TreeRuntimeError(self, f"{what}: {exc}") from None
        return script

    def run_script(self, script, what: str = "code"):
        return run_script(self, self.bt_scope, script, what)

    def script_true(self, script, what: str = "code") -> bool:
        return script_is_true(self, self.bt_scope, script, what)

    # -- py_trees' lifecycle, in BehaviorTree.CPP's terms
    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        result = yield from self.bt_tick()
        self.bt_result = result
        if result is not SKIPPED:
            self.status = result
        yield self

    def bt_tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        raise NotImplementedError
        yield  # pragma: no cover

    def halt(self) -> None:
        """Stop whatever runs below, forget progress, go idle."""
        self.status = IDLE

    def update(self) -> Status:  # py_trees' hook; the built-ins tick through bt_tick()
        return self.status

    def stop(self, new_status: Status = IDLE) -> None:
        """py_trees' preemption: ``stop(INVALID)`` is BehaviorTree.CPP's ``halt()``."""
        if new_status is IDLE:
            self.halt()
        self.terminate(new_status)
        self.status = new_status

    def port(self, name: str) -> Any:
        """The value of input port ``name`` (converted by its type), or its default;
        raises TreeRuntimeError where the port has no value and no default."""
        binding = self.bt_ports.get(name)
        spec = self.PORTS[name]
        if binding is None:
            if spec.default is not None:
                return spec.default
            raise TreeRuntimeError(self, f"missing port [{name}]")
        return binding.read(self, spec)

    def has_port(self, name: str) -> bool:
        return name in self.bt_ports or self.PORTS[name].default is not None


class PortBinding:
    """What an XML attribute made of a port: a literal value, or an absolute blackboard key."""

    __slots__ = ("key", "value", "text")

    def __init__(self, key: str | None = None, value: Any = None, text: str = ""):
        self.key, self.value, self.text = key, value, text

    def read(self, node, spec) -> Any:
        if self.key is None:
            return self.value
        storage = py_trees.blackboard.Blackboard.storage
        if self.key not in storage:
            raise TreeRuntimeError(node, f"port [{spec.name}] reads {{{self.text}}}, which holds no value")
        value = storage[self.key]
        if isinstance(value, str) and spec.type is not str and spec.type is not Any:
            from .ports import PortValueError, convert_from_string

            try:
                return convert_from_string(value, spec.type, f"port [{spec.name}] value")
            except PortValueError as exc:
                raise TreeRuntimeError(node, str(exc)) from None
        return value


class ControlNode(BtNode, py_trees.composites.Composite):
    """A BehaviorTree.CPP control node (1 or more children)."""

    NODE_TYPE = "Control"
    MIN_CHILDREN, MAX_CHILDREN = 1, None

    def __init__(self, name: str, children: list | None = None):
        py_trees.composites.Composite.__init__(self, name=name, children=children)

    def reset_children(self) -> None:
        for child in self.children:
            reset_node(child)

    def halt_child(self, index: int) -> None:
        reset_node(self.children[index])

    def halt(self) -> None:
        self.reset_children()
        self.current_child = None
        self.status = IDLE

    def tip(self):
        running = [c for c in self.children if c.status is RUNNING]
        return running[0].tip() if running else py_trees.behaviour.Behaviour.tip(self)


class DecoratorNode(BtNode, py_trees.decorators.Decorator):
    """A BehaviorTree.CPP decorator (exactly one child). As ``DecoratorNode::executeTick``
    does, a child that completed is reset to idle after the decorator's tick."""

    NODE_TYPE = "Decorator"

    def __init__(self, name: str, child):
        py_trees.decorators.Decorator.__init__(self, name=name, child=child)

    @property
    def child(self):
        return self.decorated

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        result = yield from self.bt_tick()
        self.bt_result = result
        if result is not SKIPPED:
            self.status = result
        if completed(self.decorated.status):
            self.decorated.status = IDLE
        yield self

    def tick_child(self) -> Iterator[py_trees.behaviour.Behaviour]:
        return execute_tick(self.decorated)

    def reset_child(self) -> None:
        reset_node(self.decorated)

    def halt(self) -> None:
        self.reset_child()
        self.status = IDLE

    def tip(self):
        if self.decorated.status is not IDLE:
            return self.decorated.tip()
        return py_trees.behaviour.Behaviour.tip(self)


class LeafNode(BtNode, py_trees.behaviour.Behaviour):
    """A BehaviorTree.CPP built-in action or condition."""

    def __init__(self, name: str):
        py_trees.behaviour.Behaviour.__init__(self, name=name)


# -- the root: BehaviorTree.CPP's Tree::tickOnce ----------------------------------------


class TreeRoot(py_trees.decorators.Decorator):
    """The main ``<BehaviorTree>``: tick it through ``py_trees.trees.BehaviourTree(root)``.

    One py_trees tick is one ``Tree::tickOnce``: fire the timers that are due, tick the
    top node, and tick it again while it is RUNNING and a wake-up was signalled. When the
    top node completes it is reset to idle, so that the next tick starts the tree anew.
    ``stop(INVALID)`` is ``Tree::haltTree``.
    """

    def __init__(self, name: str, child, context: TreeContext, literals: dict[str, Any] | None = None,
                 constants: dict[str, Any] | None = None, source: str = ""):
        super().__init__(name=name, child=child)
        self.bt_context = context
        self.literals = dict(literals or {})  # absolute key -> value: port literals (read-only)
        self.constants = dict(constants or {})  # absolute key -> text: SubTree literal remaps
        self.source = source
        self.bt_id, self.bt_path = "BehaviorTree", name
        self.bt_result: Result = IDLE
        self.seed_blackboard(initial=True)

    def seed_blackboard(self, initial: bool = False) -> None:
        """Write the literals the tree's ports read (py_trees' blackboard is global: a
        ``Blackboard.storage.clear()`` between loading and ticking must not lose them)."""
        storage = py_trees.blackboard.Blackboard.storage
        storage.update(self.literals)
        for key, text in self.constants.items():
            if initial:
                storage[key] = text
            else:
                storage.setdefault(key, text)

    def setup(self, **kwargs: Any) -> None:
        clock = kwargs.get("clock")
        robot = kwargs.get("robot")
        if clock is not None:
            self.bt_context.clock = clock
        elif robot is not None:
            self.bt_context.clock = lambda: robot.time
        self.seed_blackboard()

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        context = self.bt_context
        if self.status is not RUNNING:
            self.seed_blackboard()
        context.tick_count += 1
        context.fire_due_timers()
        result = yield from execute_tick(self.decorated)
        while result is RUNNING:
            context.fire_due_timers()
            if not context.consume_wake_up():
                break
            result = yield from execute_tick(self.decorated)
        if completed(result):
            self.decorated.status = IDLE  # Tree::tickRoot: rootNode()->resetStatus()
        self.bt_result = result
        self.status = result if result is not SKIPPED else IDLE
        yield self

    def stop(self, new_status: Status = IDLE) -> None:
        if new_status is IDLE:
            self.halt_tree()
        self.terminate(new_status)
        self.status = new_status

    def halt_tree(self) -> None:
        """``Tree::haltTree``: halt the top node, then every node (which runs every
        ``_onHalted`` script once more), and reset the top node."""
        halt_node(self.decorated)
        for node in preorder(self.decorated):
            halt_node(node)
        self.decorated.status = IDLE

    def update(self) -> Status:  # py_trees' hook, unused: tick() does the work
        return self.status

    def tip(self):
        return self.decorated.tip() if self.decorated.status is not IDLE else None
