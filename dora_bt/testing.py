"""Behaviour tests: run a tree, or one node, in a simulated world or as pure logic, and
look at what happened, tick by tick.

The pytest plugin (:mod:`dora_bt.pytest_plugin`) hands these out as fixtures; they work
without pytest too::

    result = run_tree("trees/open_door.xml", world=make_test_world(seed=7))
    assert result.outcome["door_opened"]
    assert result.trace.node("Grasp").succeeded_before("AdaptiveOpen")
    assert result.trace.never("AdaptiveOpen", peak_force_above=60)

A :class:`Trace` holds, for every tick, each node's state (what it last returned, as the
recording's lanes show it), the blackboard entries that changed, the events the nodes
reported and, in a world, the force at the wrist. Its queries return a :class:`Check`:
true or false, and when false it says why, with the last ticks of the nodes concerned.
"""

from __future__ import annotations

import time
import xml.sax.saxutils
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import py_trees

from .bt.ports import OUTPUT, ports_of
from .errors import DoraError
from .runner import DEFAULT_TIME_LIMIT, Start, TickEvents, execute, failure_reason
from .tree import TICK_DT, load_tree, registry

Status = py_trees.common.Status
_STARTED = ("RUNNING", "SUCCESS", "FAILURE", "SKIPPED")


@dataclass(frozen=True)
class TickRecord:
    """One tick: its index, the time at its start (s), every node's state (path -> status
    name), the blackboard entries that changed (absolute key -> value), the events
    ``[(path, text)]``, and in a world the wrist force (N, its magnitude) and each node's
    ``peak_force_n`` where it has one."""

    tick: int
    t: float
    status: Mapping[str, str]
    blackboard: Mapping[str, Any]
    events: tuple[tuple[str, str], ...]
    force_n: float | None = None
    peak_force_n: Mapping[str, float] = field(default_factory=dict)


class Check:
    """The answer of a trace query: truthy when it holds; ``repr`` says why it does not."""

    def __init__(self, ok: bool, message: str):
        self.ok, self.message = bool(ok), message

    def __bool__(self) -> bool:
        return self.ok

    def __repr__(self) -> str:
        return self.message if not self.ok else f"<holds: {self.message}>"


class Trace:
    """Everything that happened in a run, tick by tick. A post-tick handler."""

    def __init__(self, events: TickEvents | None = None, time_of=None, wrench_of=None):
        self.ticks: list[TickRecord] = []
        self.paths: list[str] = []
        self._events = events
        self._time_of = time_of
        self._wrench_of = wrench_of
        self._nodes = None
        self._last_bb: dict[str, Any] = {}

    # -- recording ----------------------------------------------------------------------
    def __call__(self, tree) -> None:
        if self._nodes is None:
            self._nodes = [n for n in tree.root.iterate()]
            self.paths = [getattr(n, "bt_path", n.name) for n in self._nodes]
        status = {p: getattr(n, "bt_last", (n.status,))[0].name for p, n in zip(self.paths, self._nodes)}
        status = {p: (s if s in _STARTED else "INVALID") for p, s in status.items()}
        changed = {}
        for key, value in py_trees.blackboard.Blackboard.storage.items():
            if key.startswith("/__literals__/"):
                continue
            last = self._last_bb.get(key, _MISSING)
            if last is value or (isinstance(value, (str, int, float, bool)) and type(last) is type(value) and last == value):
                continue
            self._last_bb[key] = value
            changed[key] = value
        force = None
        if self._wrench_of is not None:
            force = float(np.linalg.norm(self._wrench_of().force))
        peaks = {p: float(n.peak_force_n) for p, n in zip(self.paths, self._nodes)
                 if getattr(n, "peak_force_n", None) is not None}
        t = float(self._time_of()) if self._time_of is not None else float(len(self.ticks))
        events = tuple(self._events.latest) if self._events is not None else ()
        self.ticks.append(TickRecord(len(self.ticks), t, status, changed, events, force, peaks))

    # -- queries ------------------------------------------------------------------------
    def resolve(self, name: str) -> list[str]:
        """The paths of the nodes ``name`` names: a path, or a name (``Grasp`` is every node
        named so: ``FirstAttempt/Grasp`` and ``SecondAttempt/Grasp`` in the default tree)."""
        if name in self.paths:
            return [name]

        def bare(path: str) -> str:
            return path.split("::")[0]

        matches = [p for p in self.paths if bare(p) == name or bare(p).endswith("/" + name)]
        if not matches:
            raise LookupError(f"no node {name!r} in the trace; nodes: {', '.join(self.paths)}")
        return matches

    def node(self, name: str) -> "NodeTrace":
        """The history of the node(s) ``name`` names (see :meth:`resolve`)."""
        return NodeTrace(self, self.resolve(name), name)

    def status_at(self, t: float | None = None, tick: int | None = None) -> "Statuses":
        """Every node's state at time ``t`` (the last tick that started at or before it) or
        at tick ``tick``."""
        record = self._record_at(t, tick)
        return Statuses(self, record.status)

    def _record_at(self, t: float | None, tick: int | None) -> TickRecord:
        if not self.ticks:
            raise LookupError("the trace holds no tick")
        if tick is not None:
            return self.ticks[tick]
        if t is None:
            return self.ticks[-1]
        chosen = self.ticks[0]
        for record in self.ticks:
            if record.t <= t + 1e-9:
                chosen = record
        return chosen

    def blackboard(self, key: str, t: float | None = None):
        """The value of blackboard entry ``key`` (an absolute key, or its last component) at
        the end of the run, or at time ``t``; KeyError if it never held one."""
        found = False
        value = None
        for record in self.ticks:
            if t is not None and record.t > t + 1e-9:
                break
            for k, v in record.blackboard.items():
                if k == key or k.rsplit("/", 1)[-1] == key:
                    value, found = v, True
        if not found:
            raise KeyError(f"blackboard entry {key!r} was never written")
        return value

    def events(self, name: str | None = None) -> list[tuple[float, str, str]]:
        """``[(t, node path, text)]``, of one node or of all."""
        paths = self.resolve(name) if name is not None else None
        return [(r.t, p, text) for r in self.ticks for p, text in r.events if paths is None or p in paths]

    def never(self, name: str, *, status: str | None = None, peak_force_above: float | None = None) -> Check:
        """True if the node(s) ``name`` never were in ``status``, and the force while they ran
        never exceeded ``peak_force_above`` N (a node's own ``peak_force_n`` where it has one,
        else the wrist force relative to when it started)."""
        paths = self.resolve(name)
        f0: dict[str, float] = {}
        for record in self.ticks:
            for path in paths:
                state = record.status[path]
                if status is not None and state == status:
                    return Check(False, f"{path} was {status} at t = {record.t:.2f} s (tick {record.tick})\n"
                                        + self.last_ticks(paths, upto=record.tick))
                if peak_force_above is None:
                    continue
                force = record.peak_force_n.get(path)
                if force is None and record.force_n is not None and state == "RUNNING":
                    force = abs(record.force_n - f0.setdefault(path, record.force_n))
                if force is not None and force > peak_force_above:
                    return Check(False, f"{path}: force {force:.1f} N > {peak_force_above:g} N at t = {record.t:.2f} s "
                                        f"(tick {record.tick})\n" + self.last_ticks(paths, upto=record.tick))
        what = " and ".join(w for w in (status and f"never {status}", peak_force_above is not None
                                         and f"force <= {peak_force_above:g} N") if w)
        return Check(True, f"{name}: {what}")

    def last_ticks(self, paths: list[str], n: int = 6, upto: int | None = None) -> str:
        """A small table of the last ``n`` ticks (up to ``upto``) of some nodes, for messages."""
        end = len(self.ticks) if upto is None else upto + 1
        rows = self.ticks[max(0, end - n):end]
        width = max([len(p) for p in paths] + [4])
        lines = [f"    {'tick':>6} {'t (s)':>7}  " + "  ".join(f"{p:>{width}}" for p in paths)]
        for r in rows:
            lines.append(f"    {r.tick:>6} {r.t:>7.2f}  " + "  ".join(f"{r.status.get(p, '-'):>{width}}" for p in paths))
        for r in rows:
            for p, text in r.events:
                if p in paths:
                    lines.append(f"    t = {r.t:.2f} s [{p}] {text}")
        return "\n".join(lines)


class Statuses(Mapping):
    """Node states at one tick, looked up by path or unique name."""

    def __init__(self, trace: Trace, status: Mapping[str, str]):
        self._trace, self._status = trace, status

    def __getitem__(self, name: str) -> str:
        paths = self._trace.resolve(name)
        if len(paths) > 1:
            raise LookupError(f"{name!r} names {len(paths)} nodes ({', '.join(paths)}): give the path")
        return self._status[paths[0]]

    def __iter__(self):
        return iter(self._status)

    def __len__(self) -> int:
        return len(self._status)

    def __repr__(self) -> str:
        return repr(dict(self._status))


class NodeTrace:
    """The history of a node, or of all the nodes of one name (taken together: it started
    when the first of them started)."""

    def __init__(self, trace: Trace, paths: list[str], name: str = ""):
        self.trace, self.paths, self.name = trace, paths, name or paths[0]

    def states(self, path: str | None = None) -> list[tuple[int, float, str]]:
        """``(tick, t, state)`` at each change of state of one of the nodes (the first by default)."""
        path = path or self.paths[0]
        out = []
        for r in self.trace.ticks:
            state = r.status[path]
            if not out or out[-1][2] != state:
                out.append((r.tick, r.t, state))
        return out

    def first(self, *states: str) -> tuple[TickRecord, str] | None:
        """The first tick at whose end one of the nodes was in one of ``states``, and that node."""
        for r in self.trace.ticks:
            for path in self.paths:
                if r.status[path] in states:
                    return r, path
        return None

    def ran(self) -> Check:
        first = self.first(*_STARTED)
        return Check(first is not None, f"{self.name} " + (f"ran ({first[1]}, t = {first[0].t:.2f} s)" if first
                                                             else "never ran"))

    def succeeded(self) -> Check:
        first = self.first("SUCCESS")
        return Check(first is not None, f"{self.name} " + (f"succeeded ({first[1]}, t = {first[0].t:.2f} s)" if first else
                                                             "never succeeded\n" + self.trace.last_ticks(self.paths)))

    def failed(self) -> Check:
        first = self.first("FAILURE")
        return Check(first is not None, f"{self.name} " + (f"failed ({first[1]}, t = {first[0].t:.2f} s)" if first
                                                             else "never failed"))

    def succeeded_before(self, other: str) -> Check:
        """True if this node returned SUCCESS before node ``other`` first ran."""
        theirs_trace = self.trace.node(other)
        mine = self.first("SUCCESS")
        theirs = theirs_trace.first(*_STARTED)
        paths = self.paths + theirs_trace.paths
        if mine is not None and (theirs is None or mine[0].tick < theirs[0].tick or
                                 (mine[0].tick == theirs[0].tick and self._left_of(mine[1], theirs[1]))):
            return Check(True, f"{mine[1]} succeeded (t = {mine[0].t:.2f} s) before {other} ran")
        when = "never succeeded" if mine is None else f"succeeded only at t = {mine[0].t:.2f} s ({mine[1]})"
        start = "never ran" if theirs is None else f"ran from t = {theirs[0].t:.2f} s ({theirs[1]})"
        upto = theirs[0].tick if theirs is not None else None
        return Check(False, f"{self.name} {when}; {other} {start}\n" + self.trace.last_ticks(paths, upto=upto))

    def _left_of(self, a: str, b: str) -> bool:
        # Within one tick, of two nodes that ran, the one further left in the tree ran first
        # (py_trees' iterate() keeps left-to-right order between disjoint subtrees).
        return self.trace.paths.index(a) < self.trace.paths.index(b)

    def __repr__(self) -> str:
        return f"<NodeTrace {self.name}: " + "; ".join(
            f"{p} " + ", ".join(f"{s}@{t:.2f}s" for _, t, s in self.states(p)) for p in self.paths) + ">"


_MISSING = object()


@dataclass
class RunResult:
    """What ``run_tree`` gives: ``outcome`` (``dora-bt run --json``'s object), ``trace``,
    ``root`` (the py_trees root), and ``recording`` (a .rrd path, or None)."""

    outcome: dict
    trace: Trace
    root: Any
    recording: Path | None = None


@dataclass
class NodeResult:
    """What ``run_node`` gives: the node's ``status`` (SUCCESS, FAILURE, TIME_LIMIT, ...),
    its ``outputs`` (port -> value, for the ports it wrote), ``trace`` and ``outcome``."""

    status: str
    outputs: dict
    trace: Trace
    outcome: dict
    recording: Path | None = None


def run_tree(tree: str | Path, nodes: Mapping[str, type] | None = None, world=None, time_limit: float = 60.0,
             blackboard: Mapping[str, Any] | None = None, record: str | Path | None = None) -> RunResult:
    """Run a tree (a file, or XML text) until it ends or ``time_limit`` s (of robot time, or
    of the tree's clock without a world) pass.

    ``world`` (see :func:`make_test_world`) gives the tree a robot; without one the tree is
    pure logic: its clock advances one tick (50 ms) per tick. ``blackboard`` seeds entries
    (``{"door": estimate}`` is ``/door``) after loading. ``record`` writes a Rerun recording
    of a world run."""
    py_trees.blackboard.Blackboard.storage.clear()
    root = load_tree(tree, nodes=nodes)
    for key, value in (blackboard or {}).items():
        py_trees.blackboard.Blackboard.storage[key if key.startswith("/") else "/" + key] = value
    events = TickEvents()
    if world is not None:
        trace = Trace(events, time_of=lambda: world.time, wrench_of=world.robot.wrench)
        outcome = execute(root, world, time_limit=time_limit, record=record, handlers=[trace], events=events)
        return RunResult(outcome, trace, root, Path(record) if record is not None else None)
    now = [0.0]
    trace = Trace(events, time_of=lambda: now[0])
    outcome = _run_logic(root, time_limit, [events, trace], now)
    return RunResult(outcome, trace, root, None)


def _run_logic(root, time_limit: float, handlers: list, now: list[float]) -> dict:
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(clock=lambda: now[0])
    wall0 = time.perf_counter()
    limit = time_limit or DEFAULT_TIME_LIMIT
    while True:
        tree.tick()
        for handler in handlers:
            handler(tree)
        if root.status is not Status.RUNNING:
            break
        if now[0] + 1e-9 >= limit:
            root.stop(Status.INVALID)
            break
        now[0] += TICK_DT
    result = root.bt_result
    if root.status is Status.RUNNING or (root.status is Status.INVALID and result is Status.RUNNING):
        status, failed, reason = "TIME_LIMIT", None, f"time limit of {limit:g} s reached"
    elif result is Status.SUCCESS:
        status, failed, reason = "SUCCESS", None, "tree succeeded"
    elif result is Status.FAILURE:
        status, (failed, reason) = "FAILURE", failure_reason(root)
    else:
        status, failed, reason = result.name, None, f"the tree returned {result.name}"
    return {"status": status, "reason": reason, "failed_node": failed, "door_opened": None,
            "sim_time_s": round(now[0], 3), "wall_time_s": round(time.perf_counter() - wall0, 6),
            "ticks": int(tree.count), "recording": None}


def _attribute(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float, str)) for v in value):
        return ";".join(_attribute(v) for v in value)
    return str(value)


def run_node(node: str | type, ports: Mapping[str, Any] | None = None, nodes: Mapping[str, type] | None = None,
             world=None, time_limit: float = 30.0, record: str | Path | None = None) -> NodeResult:
    """Run one behaviour (a class, or an XML ID that dora-bt knows) with ``ports`` until it
    leaves RUNNING or ``time_limit`` s pass. A port given a number, bool, string or list of
    them is an XML literal; any other value goes on the blackboard under the port's name.
    Every output port is wired to the entry of its own name, and read back into ``outputs``."""
    nodes = dict(nodes or {})
    if isinstance(node, type):
        node_id = node.__name__
        nodes.setdefault(node_id, node)
    else:
        node_id = node
    model = registry(nodes).get(node_id)
    if model is None:
        raise DoraError(f"run_node: unknown node {node_id!r}")
    declared = ports_of(model.cls) if model.cls is not None else {}
    attributes, seeded = [], {}
    for port, value in (ports or {}).items():
        if port not in declared:
            raise DoraError(f"run_node: <{node_id}> has no port {port!r} (its ports: {', '.join(declared) or 'none'})")
        if isinstance(value, (bool, int, float, str)) or (
            isinstance(value, (list, tuple)) and all(isinstance(v, (int, float, str)) for v in value)
        ):
            attributes.append(f"{port}={xml.sax.saxutils.quoteattr(_attribute(value))}")
        else:
            attributes.append(f'{port}="{{{port}}}"')
            seeded[port] = value
    outputs = [p for p, spec in declared.items() if spec.direction == OUTPUT and p not in (ports or {})]
    attributes += [f'{p}="{{{p}}}"' for p in outputs]
    xml_text = (f'<root BTCPP_format="4"><BehaviorTree ID="RunNode"><{node_id} name="{node_id}" '
                f'{" ".join(attributes)}/></BehaviorTree></root>')
    result = run_tree(xml_text, nodes=nodes, world=world, time_limit=time_limit, blackboard=seeded, record=record)
    storage = py_trees.blackboard.Blackboard.storage
    written = {p: storage["/" + p] for p in outputs if "/" + p in storage}
    return NodeResult(result.outcome["status"], written, result.trace, result.outcome, result.recording)


def make_test_world(scene: str = "workshop", door: Mapping[str, Any] | Any = None, start=None, seed: int | None = None,
                    faults=None, noise=None):
    """A ready world: ``scene`` with ``door`` (a dict of DoorSpec fields, or a DoorSpec), the
    robot at ``start`` (``(distance, lateral, heading)`` from the door, as ``--start``), and
    ``seed``. The compiled model is cached per (scene, door, seed) in this process; each
    world gets its own copy of it and its own state. Close it with ``world.close()``.

    ``noise``: a :class:`dora_bt.world.SensorNoise` (``SensorNoise.off()`` for none);
    ``faults``: what goes wrong, as ``--fault`` takes it (``"ft_dead:at=5"``) or
    :mod:`dora_bt.world.faults` objects."""
    from .runner import make_world
    from .world import DoorSpec, cached_scene
    from .world.faults import Fault, parse_fault

    faults = tuple(f if isinstance(f, Fault) else parse_fault(f) for f in (faults or ()))
    spec = door
    if isinstance(door, Mapping):
        spec = DoorSpec().with_overrides({k: _attribute(v) for k, v in door.items()})
    if start is None:
        start = Start()
    elif not isinstance(start, Start):
        start = Start(*map(float, start))
    scene_obj = cached_scene(scene, door=spec, seed=seed, faults=faults)
    world = make_world(scene, door=spec, start=start, seed=seed, scene_obj=scene_obj, noise=noise, faults=faults)
    world.dora_args = _cli_args(scene, spec, start, seed, faults)
    return world


def _cli_args(scene: str, door, start: Start, seed: int | None, faults=()) -> list[str]:
    """The ``dora-bt run`` arguments that build the same world."""
    import dataclasses

    from .world import DoorSpec

    args = ["--scene", scene]
    if door is not None:
        base = DoorSpec()
        for f in dataclasses.fields(door):
            value = getattr(door, f.name)
            if value != getattr(base, f.name):
                args += ["--door", f"{f.name}={_attribute(value)}"]
    args += ["--start", f"{start.distance:g},{start.lateral:g},{start.heading:g}"]
    if seed is not None:
        args += ["--seed", str(seed)]
    for fault in faults:
        args += ["--fault", fault.describe()]
    return args
