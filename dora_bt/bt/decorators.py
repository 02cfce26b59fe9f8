"""BehaviorTree.CPP v4's decorators, line for line with its 4.8 sources (``src/decorators``).

``Timeout``, ``Delay`` (and the ``Sleep`` leaf) run on the tree's clock, which is the
robot's simulated time in a mission: BehaviorTree.CPP's run on a wall-clock timer thread.
A timer that expires between two ticks fires at the start of the next tick, which is
what BehaviorTree.CPP's thread amounts to when the tree is ticked periodically.
"""

from __future__ import annotations

from .ports import PortSpec, unsigned
from .runtime import (
    FAILURE,
    IDLE,
    RUNNING,
    SKIPPED,
    SUCCESS,
    DecoratorNode,
    Status,
    completed,
)


class Inverter(DecoratorNode):
    """SUCCESS <-> FAILURE; RUNNING and SKIPPED pass through."""

    def bt_tick(self):
        self.status = RUNNING
        result = yield from self.tick_child()
        if result is SUCCESS:
            self.reset_child()
            return FAILURE
        if result is FAILURE:
            self.reset_child()
            return SUCCESS
        return result


class ForceSuccess(DecoratorNode):
    """SUCCESS whenever the child completes."""

    def bt_tick(self):
        self.status = RUNNING
        result = yield from self.tick_child()
        if completed(result):
            self.reset_child()
            return SUCCESS
        return result


class ForceFailure(DecoratorNode):
    """FAILURE whenever the child completes."""

    def bt_tick(self):
        self.status = RUNNING
        result = yield from self.tick_child()
        if completed(result):
            self.reset_child()
            return FAILURE
        return result


class KeepRunningUntilFailure(DecoratorNode):
    """RUNNING while the child succeeds (restarting it), FAILURE when it fails."""

    def bt_tick(self):
        self.status = RUNNING
        result = yield from self.tick_child()
        if result is FAILURE:
            self.reset_child()
            return FAILURE
        if result is SUCCESS:
            self.reset_child()
            return RUNNING
        if result is RUNNING:
            return RUNNING
        return self.status  # a skipped child: BehaviorTree.CPP returns its own status (RUNNING)


class RetryUntilSuccessful(DecoratorNode):
    """Tick the child again after a failure, up to ``num_attempts`` times (-1: forever).

    A child that failed after running is retried within the same tick; one that failed
    at once makes the node return RUNNING with a wake-up, so the tree ticks it again
    within the same tick too (and stays interruptible)."""

    PORTS = {
        "num_attempts": PortSpec("num_attempts", type=int,
                                 description="Execute again a failing child up to N times. Use -1 to create an infinite loop."),
    }

    def __init__(self, name, child):
        super().__init__(name, child)
        self.tries = 0
        self.attempts_made = 0  # for feedback: attempts in the current run

    def bt_tick(self):
        max_attempts = int(self.port("num_attempts"))
        do_loop = self.tries < max_attempts or max_attempts == -1
        self.status = RUNNING
        while do_loop:
            prev = self.decorated.status
            result = yield from self.tick_child()
            if result is SUCCESS:
                self.tries = 0
                self.reset_child()
                return SUCCESS
            if result is FAILURE:
                self.tries += 1
                self.feedback_message = f"attempt {self.tries} of {max_attempts} failed"
                max_attempts = int(self.port("num_attempts"))  # a child may have changed it
                do_loop = self.tries < max_attempts or max_attempts == -1
                self.reset_child()
                if prev is IDLE and do_loop:
                    self.bt_context.emit_wake_up()
                    return RUNNING
            elif result is RUNNING:
                return RUNNING
            elif result is SKIPPED:
                self.reset_child()
                return SKIPPED
        self.tries = 0
        self.feedback_message = f"failed {max_attempts} attempts"
        return FAILURE

    def halt(self):
        self.tries = 0
        super().halt()


class Repeat(DecoratorNode):
    """Tick the child again after a success, ``num_cycles`` times in all (-1: forever);
    FAILURE as soon as it fails. Wakes the tree up like RetryUntilSuccessful."""

    PORTS = {
        "num_cycles": PortSpec("num_cycles", type=int,
                               description="Repeat a successful child up to N times. Use -1 to create an infinite loop."),
    }

    def __init__(self, name, child):
        super().__init__(name, child)
        self.count = 0

    def bt_tick(self):
        num_cycles = int(self.port("num_cycles"))
        do_loop = self.count < num_cycles or num_cycles == -1
        self.status = RUNNING
        while do_loop:
            prev = self.decorated.status
            result = yield from self.tick_child()
            if result is SUCCESS:
                self.count += 1
                do_loop = self.count < num_cycles or num_cycles == -1
                self.reset_child()
                if prev is IDLE and do_loop:
                    self.bt_context.emit_wake_up()
                    return RUNNING
            elif result is FAILURE:
                self.count = 0
                self.reset_child()
                return FAILURE
            elif result is RUNNING:
                return RUNNING
            elif result is SKIPPED:
                self.reset_child()  # the counter is kept
                return SKIPPED
        self.count = 0
        return SUCCESS

    def halt(self):
        self.count = 0
        super().halt()


class RunOnce(DecoratorNode):
    """Tick the child until it completes once; afterwards SKIPPED (``then_skip``, the
    default) or the status it returned that once."""

    PORTS = {
        "then_skip": PortSpec("then_skip", type=bool, default=True,
                              description="If true, skip after the first execution, otherwise return the same NodeStatus returned once by the child."),
    }

    def __init__(self, name, child):
        super().__init__(name, child)
        self.already_ticked = False
        self.returned = IDLE

    def bt_tick(self):
        skip = bool(self.port("then_skip"))
        if self.already_ticked:
            return SKIPPED if skip else self.returned
            yield  # pragma: no cover
        self.status = RUNNING
        result = yield from self.tick_child()
        if completed(result):
            self.already_ticked = True
            self.returned = result
            self.reset_child()
        return result


class Precondition(DecoratorNode):
    """Tick the child if the script ``if`` is true (checked until the child starts, not
    while it runs); otherwise return ``else`` (default FAILURE)."""

    PORTS = {
        "if": PortSpec("if", type=str),
        "else": PortSpec("else", type=Status, default=FAILURE, description="Return status if condition is false"),
    }

    def __init__(self, name, child):
        super().__init__(name, child)
        self.children_running = False

    def bt_tick(self):
        script = self.script(str(self.port("if")), "if")
        else_status = self.port("else")
        if not self.children_running:
            self.children_running = self.script_true(script, "if")
        if not self.children_running:
            return else_status
        result = yield from self.tick_child()
        if completed(result):
            self.reset_child()
            self.children_running = False
        return result


class Timeout(DecoratorNode):
    """Halt the child and FAIL if it is still RUNNING ``msec`` ms after it started
    (``msec="0"``: no limit, as in BehaviorTree.CPP). Time is the tree's clock."""

    PORTS = {
        "msec": PortSpec("msec", type=unsigned, description="After a certain amount of time, halt() the child if it is still running."),
    }

    def __init__(self, name, child):
        super().__init__(name, child)
        self.started = False
        self.child_halted = False
        self.timer = None
        self.timed_out = False  # for the outcome: this node's limit ended the run
        self.msec = 0

    def bt_tick(self):
        self.msec = int(self.port("msec"))
        if not self.started:
            self.started = True
            self.status = RUNNING
            self.child_halted = False
            self.timed_out = False
            if self.msec > 0:
                self.timer = self.bt_context.add_timer(self.msec / 1000.0, self._expired)
        if self.child_halted:
            self.started = False
            self.timed_out = True
            self.feedback_message = f"time limit of {self.msec / 1000.0:g} s reached"
            return FAILURE
        result = yield from self.tick_child()
        if completed(result):
            self.started = False
            self.bt_context.cancel_timer(self.timer)
            self.reset_child()
        return result

    def _expired(self) -> None:
        if self.decorated.status is RUNNING:
            self.child_halted = True
            self.reset_child()
            self.bt_context.emit_wake_up()

    def halt(self):
        self.started = False
        self.bt_context.cancel_timer(self.timer)
        super().halt()


class Delay(DecoratorNode):
    """Wait ``delay_msec`` ms (RUNNING), then tick the child. Time is the tree's clock."""

    PORTS = {"delay_msec": PortSpec("delay_msec", type=unsigned, description="Tick the child after a few milliseconds")}

    def __init__(self, name, child):
        super().__init__(name, child)
        self.started = False
        self.done = False
        self.aborted = False
        self.timer = None

    def bt_tick(self):
        msec = int(self.port("delay_msec"))
        if not self.started:
            self.done = False
            self.aborted = False
            self.started = True
            self.status = RUNNING
            self.timer = self.bt_context.add_timer(msec / 1000.0, self._expired)
        if self.aborted:
            self.aborted = False
            self.started = False
            return FAILURE
        if self.done:
            result = yield from self.tick_child()
            if completed(result):
                self.started = False
                self.aborted = False
                self.reset_child()
            return result
        self.feedback_message = f"waiting {msec} ms"
        return RUNNING

    def _expired(self) -> None:
        self.done = True
        self.bt_context.emit_wake_up()

    def halt(self):
        self.started = False
        self.bt_context.cancel_timer(self.timer)
        super().halt()


class SubTree(DecoratorNode):
    """A ``<SubTree ID="...">`` instance: its child is that tree's top node, its ports the
    remapping of the instance's blackboard."""

    NODE_TYPE = "SubTree"

    def __init__(self, name, child, subtree_id: str = ""):
        super().__init__(name, child)
        self.subtree_id = subtree_id

    def bt_tick(self):
        if self.status is IDLE:
            self.status = RUNNING
        result = yield from self.tick_child()
        if completed(result):
            self.reset_child()
        return result


DECORATORS = {
    "Inverter": Inverter,
    "ForceSuccess": ForceSuccess,
    "ForceFailure": ForceFailure,
    "KeepRunningUntilFailure": KeepRunningUntilFailure,
    "RetryUntilSuccessful": RetryUntilSuccessful,
    "Repeat": Repeat,
    "RunOnce": RunOnce,
    "Precondition": Precondition,
    "Timeout": Timeout,
    "Delay": Delay,
}

