"""BehaviorTree.CPP v4's control nodes, line for line with its 4.8 sources (``src/controls``).

Each ``bt_tick`` mirrors the C++ ``tick()``: the same member state, the same order of
child ticks, halts and resets, the same wake-up signals. Comments name the places where
BehaviorTree.CPP's behaviour is surprising, so that nobody "fixes" them here.
"""

from __future__ import annotations

from .ports import PortSpec
from .runtime import (
    FAILURE,
    IDLE,
    RUNNING,
    SKIPPED,
    SUCCESS,
    ControlNode,
    TreeRuntimeError,
    execute_tick,
)


class _Serial(ControlNode):
    """Sequence and Fallback, which mirror each other: tick the children in order, resuming
    a RUNNING one; a child returning ``STOP`` ends the node with that status (and the next
    run starts over); a child returning the other status moves on; when all are done the
    node returns ``DONE``."""

    STOP, DONE = FAILURE, SUCCESS
    ASYNC = False

    def __init__(self, name, children=None):
        super().__init__(name, children)
        self.index = 0
        self.skipped = 0

    def bt_tick(self):
        n = len(self.children)
        if self.status is IDLE:
            self.skipped = 0
        self.status = RUNNING
        while self.index < n:
            child = self.children[self.index]
            self.current_child = child
            prev = child.status
            result = yield from execute_tick(child)
            if result is RUNNING:
                return RUNNING
            if result is self.STOP:
                self.reset_children()
                self.index = 0
                return result
            if result is SKIPPED:
                self.index += 1
                self.skipped += 1
                continue
            self.index += 1
            # The Async variants return after a child that finished at once, asking for a
            # wake-up, so that the tree stays interruptible.
            if self.ASYNC and prev is IDLE and self.index < n:
                self.bt_context.emit_wake_up()
                return RUNNING
        all_skipped = self.skipped == n
        if self.index == n:
            self.reset_children()
            self.index = 0
            self.skipped = 0
        return SKIPPED if all_skipped else self.DONE

    def halt(self):
        self.index = 0
        self.skipped = 0
        super().halt()


class Sequence(_Serial):
    """Tick children in order; FAILURE at the first failure (and start over next time),
    SUCCESS when all succeed. A RUNNING child is resumed, earlier ones are not re-ticked."""

    STOP, DONE = FAILURE, SUCCESS


class AsyncSequence(Sequence):
    """A Sequence that yields to the tree (a wake-up) after each child that finished at once."""

    ASYNC = True


class Fallback(_Serial):
    """Tick children in order until one succeeds; FAILURE when all fail."""

    STOP, DONE = SUCCESS, FAILURE


class AsyncFallback(Fallback):
    """A Fallback that yields to the tree (a wake-up) after each child that failed at once."""

    ASYNC = True


class SequenceWithMemory(ControlNode):
    """A Sequence that does not start over after a failure: the failed child is ticked
    again next time, the ones before it are not."""

    def __init__(self, name, children=None):
        super().__init__(name, children)
        self.index = 0
        self.skipped = 0

    def bt_tick(self):
        n = len(self.children)
        if self.status is IDLE:
            self.skipped = 0
        self.status = RUNNING
        while self.index < n:
            child = self.children[self.index]
            self.current_child = child
            prev = child.status
            result = yield from execute_tick(child)
            if result is RUNNING:
                return RUNNING
            if result is FAILURE:
                for i in range(self.index, n):  # the index is kept: resume from the failed child
                    self.halt_child(i)
                return FAILURE
            if result is SUCCESS:
                self.index += 1
                if prev is IDLE and self.index < n:
                    self.bt_context.emit_wake_up()
                    return RUNNING
            elif result is SKIPPED:
                self.index += 1
                self.skipped += 1
        all_skipped = self.skipped == n
        if self.index == n:
            self.reset_children()
            self.index = 0
            self.skipped = 0
        return SKIPPED if all_skipped else SUCCESS

    # BehaviorTree.CPP's halt() keeps current_child_idx_ too (its source asks "should we
    # add this line of code or not?" and does not): a halted SequenceWithMemory resumes.


class _Reactive(ControlNode):
    """ReactiveSequence and ReactiveFallback: tick every child from the first on every tick;
    a RUNNING child halts all the others (so an earlier child whose result changes halts
    it); a child returning ``STOP`` ends the node with that status; ``DONE`` when all have
    returned the other one."""

    STOP, DONE = FAILURE, SUCCESS

    def bt_tick(self):
        all_skipped = True
        self.status = RUNNING
        for index, child in enumerate(self.children):
            self.current_child = child
            result = yield from execute_tick(child)
            all_skipped &= result is SKIPPED
            if result is RUNNING:
                for i in range(len(self.children)):
                    if i != index:
                        self.halt_child(i)
                return RUNNING
            if result is self.STOP:
                self.reset_children()
                return result
            if result is SKIPPED:
                self.halt_child(index)  # so that it can be skipped again
        self.reset_children()
        return SKIPPED if all_skipped else self.DONE


class ReactiveSequence(_Reactive):
    """A Sequence that re-checks its earlier children on every tick: a condition before a
    RUNNING child that turns false halts it."""

    STOP, DONE = FAILURE, SUCCESS


class ReactiveFallback(_Reactive):
    """A Fallback that re-checks its earlier children on every tick: an earlier child that
    starts to succeed halts the RUNNING one."""

    STOP, DONE = SUCCESS, FAILURE


class Parallel(ControlNode):
    """Tick all children that have not completed, every tick. SUCCESS once
    ``success_count`` have succeeded (default -1: all of them), FAILURE once
    ``failure_count`` have failed (default 1) or success can no longer be reached; a
    negative count means "all but |n|-1". The others are halted then."""

    PORTS = {
        "success_count": PortSpec("success_count", type=int, default=-1,
                                  description="number of children that need to succeed to trigger a SUCCESS"),
        "failure_count": PortSpec("failure_count", type=int, default=1,
                                  description="number of children that need to fail to trigger a FAILURE"),
    }

    def __init__(self, name, children=None):
        super().__init__(name, children)
        self.completed: set[int] = set()
        self.success_count = 0
        self.failure_count = 0
        self.success_threshold = -1
        self.failure_threshold = 1

    def _threshold(self, value: int) -> int:
        return max(len(self.children) + value + 1, 0) if value < 0 else value

    def bt_tick(self):
        self.success_threshold = int(self.port("success_count"))
        self.failure_threshold = int(self.port("failure_count"))
        n = len(self.children)
        required_success = self._threshold(self.success_threshold)
        required_failure = self._threshold(self.failure_threshold)
        if n < required_success:
            raise TreeRuntimeError(self, "Number of children is less than threshold. Can never succeed.")
        if n < required_failure:
            raise TreeRuntimeError(self, "Number of children is less than threshold. Can never fail.")
        self.status = RUNNING
        skipped = 0
        for i, child in enumerate(self.children):
            if i not in self.completed:
                self.current_child = child
                result = yield from execute_tick(child)
                if result is SKIPPED:
                    skipped += 1
                elif result is SUCCESS:
                    self.completed.add(i)
                    self.success_count += 1
                elif result is FAILURE:
                    self.completed.add(i)
                    self.failure_count += 1
            # Both thresholds are checked after every child: with success_count="1" the
            # children after the first success are never ticked.
            if self.success_count >= required_success or (
                self.success_threshold < 0 and self.success_count + skipped >= required_success
            ):
                self._clear()
                self.reset_children()
                return SUCCESS
            if n - self.failure_count < required_success or self.failure_count == required_failure:
                self._clear()
                self.reset_children()
                return FAILURE
        return SKIPPED if skipped == n else RUNNING

    def _clear(self):
        self.completed.clear()
        self.success_count = 0
        self.failure_count = 0

    def halt(self):
        self._clear()
        super().halt()


class ParallelAll(ControlNode):
    """Tick all children until every one has completed; FAILURE if at least
    ``max_failures`` of them failed (default 1; negative: all but |n|-1), else SUCCESS."""

    PORTS = {
        "max_failures": PortSpec("max_failures", type=int, default=1,
                                 description="If the number of children returning FAILURE exceeds this value, ParallelAll returns FAILURE"),
    }

    def __init__(self, name, children=None):
        super().__init__(name, children)
        self.completed: set[int] = set()
        self.failure_count = 0
        self.failure_threshold = 1

    def bt_tick(self):
        max_failures = int(self.port("max_failures"))
        n = len(self.children)
        self.failure_threshold = max(n + max_failures + 1, 0) if max_failures < 0 else max_failures
        if n < self.failure_threshold:
            raise TreeRuntimeError(self, "Number of children is less than threshold. Can never fail.")
        self.status = RUNNING
        skipped = 0
        for i, child in enumerate(self.children):
            if i in self.completed:
                continue
            self.current_child = child
            result = yield from execute_tick(child)
            if result is SUCCESS:
                self.completed.add(i)
            elif result is FAILURE:
                self.completed.add(i)
                self.failure_count += 1
            elif result is SKIPPED:
                skipped += 1
        if skipped == n:
            return SKIPPED
        if skipped + len(self.completed) >= n:
            for i in range(n):
                self.halt_child(i)
            self.completed.clear()
            status = FAILURE if self.failure_count >= self.failure_threshold else SUCCESS
            self.failure_count = 0
            return status
        return RUNNING

    def halt(self):
        self.completed.clear()
        self.failure_count = 0
        super().halt()


class IfThenElse(ControlNode):
    """``<IfThenElse> condition, then[, else]``: the condition is ticked once, then the
    chosen branch runs to completion (the condition is not re-checked while it runs)."""

    MIN_CHILDREN, MAX_CHILDREN = 2, 3

    def __init__(self, name, children=None):
        super().__init__(name, children)
        self.child_index = 0

    def bt_tick(self):
        n = len(self.children)
        if n not in (2, 3):
            raise TreeRuntimeError(self, "IfThenElseNode must have either 2 or 3 children")
        self.status = RUNNING
        if self.child_index == 0:
            self.current_child = self.children[0]
            condition = yield from execute_tick(self.children[0])
            if condition is RUNNING:
                return RUNNING
            if condition is SUCCESS:
                self.child_index = 1
            elif condition is FAILURE:
                if n == 3:
                    self.child_index = 2
                else:
                    return FAILURE
            # a SKIPPED condition falls through to BehaviorTree.CPP's "Something unexpected happened"
        if self.child_index > 0:
            self.current_child = self.children[self.child_index]
            result = yield from execute_tick(self.children[self.child_index])
            if result is RUNNING:
                return RUNNING
            self.reset_children()
            self.child_index = 0
            return result
        raise TreeRuntimeError(self, "Something unexpected happened in IfThenElseNode (a skipped condition)")

    def halt(self):
        self.child_index = 0
        super().halt()


class WhileDoElse(ControlNode):
    """``<WhileDoElse> condition, do[, else]``: the condition is ticked every tick; when it
    changes, the other branch is halted."""

    MIN_CHILDREN, MAX_CHILDREN = 2, 3

    def bt_tick(self):
        n = len(self.children)
        if n not in (2, 3):
            raise TreeRuntimeError(self, "WhileDoElseNode must have either 2 or 3 children")
        self.status = RUNNING
        self.current_child = self.children[0]
        condition = yield from execute_tick(self.children[0])
        if condition is RUNNING:
            return RUNNING
        status = IDLE
        if condition is SUCCESS:
            if n == 3:
                self.halt_child(2)
            self.current_child = self.children[1]
            status = yield from execute_tick(self.children[1])
        elif condition is FAILURE:
            if n == 3:
                self.halt_child(1)
                self.current_child = self.children[2]
                status = yield from execute_tick(self.children[2])
            else:
                status = FAILURE
        if status is RUNNING:
            return RUNNING
        self.reset_children()
        if status is IDLE:  # a SKIPPED condition: BehaviorTree.CPP returns IDLE, which its parent refuses
            raise TreeRuntimeError(self, "the condition was skipped")
        return status


def btcpp_string(value) -> str:
    """A blackboard value as BehaviorTree.CPP's ``getInput<std::string>`` gives it: numbers
    through ``std::to_string`` (doubles with 6 decimals, bools as 1/0)."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.6f}"
    return str(value)


def _leading_int(text: str) -> int | None:
    """``std::from_chars`` for int: the longest prefix that is an integer (4.8 accepts "2.5" as 2)."""
    end = 1 if text[:1] == "-" else 0
    while end < len(text) and text[end].isdigit():
        end += 1
    digits = text[:end]
    return int(digits) if digits not in ("", "-") else None


def _leading_float(text: str) -> float | None:
    import re

    match = re.match(r"-?(\d+\.?\d*([eE][-+]?\d+)?|\.\d+([eE][-+]?\d+)?|inf|infinity|nan)", text, re.IGNORECASE)
    return float(match.group(0)) if match else None


def switch_case_matches(variable: str, case: str, enums: dict[str, int] | None = None) -> bool:
    """BehaviorTree.CPP 4.8's ``CheckStringEquality``: equal as strings, else as integers
    (enums first), else as reals within float epsilon."""
    if variable == case:
        return True
    enums = enums or {}

    def to_int(s):
        return enums[s] if s in enums else _leading_int(s)

    a, b = to_int(variable), to_int(case)
    if a is not None and b is not None and a == b:
        return True
    fa, fb = _leading_float(variable), _leading_float(case)
    return fa is not None and fb is not None and abs(fa - fb) <= 1.1920928955078125e-07


class _Switch(ControlNode):
    """``<SwitchN variable="{x}" case_1=".." ... case_N="..">``: N case branches and a
    default (the last child). Cases compare as strings, integers or reals; a branch that
    was running is halted when another one is chosen."""

    CASES = 0

    def __init__(self, name, children=None):
        super().__init__(name, children)
        self.running_child = -1

    def bt_tick(self):
        if len(self.children) != self.CASES + 1:
            raise TreeRuntimeError(self, "Wrong number of children in SwitchNode; must be (num_cases + default)")
        match = self.CASES
        if self.has_port("variable"):
            try:
                variable = btcpp_string(self.port("variable"))
            except TreeRuntimeError:
                variable = None  # no variable: the default branch
            if variable is not None:
                for i in range(self.CASES):
                    key = f"case_{i + 1}"
                    if not self.has_port(key):
                        continue
                    try:
                        case = btcpp_string(self.port(key))
                    except TreeRuntimeError:
                        continue
                    if switch_case_matches(variable, case):
                        match = i
                        break
        if self.running_child != -1 and self.running_child != match:
            self.halt_child(self.running_child)
        child = self.children[match]
        self.current_child = child
        result = yield from execute_tick(child)
        if result is SKIPPED:
            self.running_child = -1
            return SKIPPED
        if result is RUNNING:
            self.running_child = match
        else:
            self.reset_children()
            self.running_child = -1
        return result

    def halt(self):
        self.running_child = -1
        super().halt()


def _switch(cases: int) -> type:
    ports = {"variable": PortSpec("variable", type=str, required=False)}
    for i in range(1, cases + 1):
        ports[f"case_{i}"] = PortSpec(f"case_{i}", type=str, required=False)
    return type(
        f"Switch{cases}",
        (_Switch,),
        {"CASES": cases, "PORTS": ports, "MIN_CHILDREN": cases + 1, "MAX_CHILDREN": cases + 1,
         "__doc__": _Switch.__doc__, "__module__": __name__},
    )


Switch2, Switch3, Switch4, Switch5, Switch6 = (_switch(n) for n in range(2, 7))

CONTROLS = {
    "Sequence": Sequence,
    "AsyncSequence": AsyncSequence,
    "SequenceWithMemory": SequenceWithMemory,
    "SequenceStar": SequenceWithMemory,  # BehaviorTree.CPP's v3 name, still registered in v4
    "ReactiveSequence": ReactiveSequence,
    "Fallback": Fallback,
    "AsyncFallback": AsyncFallback,
    "ReactiveFallback": ReactiveFallback,
    "Parallel": Parallel,
    "ParallelAll": ParallelAll,
    "IfThenElse": IfThenElse,
    "WhileDoElse": WhileDoElse,
    "Switch2": Switch2,
    "Switch3": Switch3,
    "Switch4": Switch4,
    "Switch5": Switch5,
    "Switch6": Switch6,
}
