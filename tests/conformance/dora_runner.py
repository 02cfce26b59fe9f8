"""dora-bt side of the conformance suite: ``run_dora`` runs a corpus tree in dora-bt with
the same scripted leaves as ``btcpp_runner.run_btcpp`` and returns the same trace format.

The leaves are plain py_trees behaviours, registered as user nodes (``nodes=``), so the
test also exercises the path a user's node takes. dora-bt's clock is a manual one that
advances ``period_ms`` before every tick after the first: Sleep, Delay and Timeout run
on the tree's (in a mission: the robot's simulated) clock, where BehaviorTree.CPP runs
them on wall-clock timers.
"""

from __future__ import annotations

import py_trees

from dora_bt.bt import load_tree

Status = py_trees.common.Status
_LETTERS = {"R": Status.RUNNING, "S": Status.SUCCESS, "F": Status.FAILURE}


class _Trace:
    def __init__(self):
        self.calls: dict[str, int] = {}
        self.ticked: list[list[str]] = []
        self.halted: set[str] = set()

    def take(self) -> tuple[list, list]:
        ticked, halted = self.ticked, sorted(self.halted)
        self.ticked, self.halted = [], set()
        return ticked, halted


def _leaf_classes(trace: _Trace) -> dict[str, type]:
    class Scripted(py_trees.behaviour.Behaviour):
        """``LABEL:SCRIPT``: the k-th call returns SCRIPT[min(k, len - 1)]."""

        def update(self):
            label, _, script = self.name.rpartition(":")
            k = trace.calls.get(label, 0)
            trace.calls[label] = k + 1
            status = _LETTERS[script[min(k, len(script) - 1)]]
            trace.ticked.append([label, status.name])
            return status

        def terminate(self, new_status):
            if new_status == Status.INVALID:  # dora-bt halts a node only while it is RUNNING
                trace.halted.add(self.name.rpartition(":")[0])

    class Act(Scripted):
        pass

    class Cond(Scripted):
        NODE_TYPE = "Condition"

    return {"Act": Act, "Cond": Cond}


def _root_blackboard() -> dict:
    out = {}
    for key, value in py_trees.blackboard.Blackboard.storage.items():
        name = key[1:]
        if "/" in name or name.startswith("__"):
            continue  # SubTree scopes and port literals are not the root blackboard
        out[name] = value
    return out


def run_dora(xml: str, ticks: int, period_ms: int = 0) -> dict:
    trace = _Trace()
    now = [0.0]
    py_trees.blackboard.Blackboard.storage.clear()
    root = load_tree(xml, _leaf_classes(trace), clock=lambda: now[0])
    tree = py_trees.trees.BehaviourTree(root)
    records = []
    for i in range(ticks):
        if i:
            now[0] += period_ms / 1000.0
        tree.tick()
        ticked, halted = trace.take()
        result = root.bt_result
        records.append({"ticked": ticked, "halted": halted, "root": result.name})
    root.stop(Status.INVALID)  # BehaviorTree.CPP's Tree::haltTree
    _, final_halt = trace.take()
    return {"ticks": records, "final_halt": final_halt, "blackboard": _root_blackboard()}
