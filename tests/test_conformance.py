"""Conformance: dora-bt against BehaviorTree.CPP 4.8 on the shared corpus.

Each case of ``conformance.corpus.CASES`` runs in BehaviorTree.CPP (through
``behaviortreepy``) and in dora-bt with the same scripted leaves; the traces
(leaf calls, halts and root status per tick, the final halt and the root
blackboard) must agree.  See ``conformance/btcpp_runner.py`` for the format.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import pytest

pytest.importorskip(
    "behaviortreepy", reason="behaviortreepy (BehaviorTree.CPP oracle) not installed"
)
from conformance.btcpp_runner import check_loads, run_btcpp
from conformance.dora_runner import run_dora
from conformance.corpus import CASES

# Every BT.CPP built-in the corpus must exercise (tags or pre/post attributes).
BUILTIN_NODES = {
    "Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback",
    "ReactiveFallback", "Parallel", "ParallelAll", "IfThenElse", "WhileDoElse",
    "Switch2", "Switch3", "Switch4", "Switch5", "Switch6",
    "Inverter", "ForceSuccess", "ForceFailure", "RetryUntilSuccessful", "Repeat",
    "KeepRunningUntilFailure", "RunOnce", "Precondition", "Timeout", "Delay",
    "AlwaysSuccess", "AlwaysFailure", "Sleep", "SetBlackboard", "Script",
    "ScriptCondition", "SubTree",
}  # fmt: skip
PRE_POST_ATTRIBUTES = {
    "_skipIf", "_failureIf", "_successIf", "_while",
    "_onSuccess", "_onFailure", "_onHalted", "_post", "_autoremap",
}  # fmt: skip

FLOAT_TOL = 1e-6


def _values_equal(a, b) -> bool:
    """Blackboard values: numbers (bool as 0/1) within tolerance, strings exact."""
    a_num = isinstance(a, (int, float))
    b_num = isinstance(b, (int, float))
    if a_num and b_num:
        return math.isclose(float(a), float(b), rel_tol=FLOAT_TOL, abs_tol=FLOAT_TOL)
    return type(a) is type(b) and a == b


def _norm_tick(rec: dict) -> dict:
    return {
        "ticked": [[str(label), str(status)] for label, status in rec["ticked"]],
        "halted": sorted(set(rec["halted"])),
        "root": str(rec["root"]),
    }


def _dump(rec) -> str:
    return json.dumps(rec) if rec is not None else "(none)"


def _first_difference(case, expected: dict, got: dict) -> str | None:
    exp_ticks = [_norm_tick(r) for r in expected["ticks"]]
    got_ticks = [_norm_tick(r) for r in got["ticks"]]
    header = f"case {case.name!r}: {case.pins}\n  xml: {case.xml}\n"
    for i in range(max(len(exp_ticks), len(got_ticks))):
        e = exp_ticks[i] if i < len(exp_ticks) else None
        g = got_ticks[i] if i < len(got_ticks) else None
        if e != g:
            lines = [header + f"  first difference at tick {i}:"]
            if i > 0:
                lines.append(f"    tick {i - 1} BT.CPP : {_dump(exp_ticks[i - 1])}")
                prev = got_ticks[i - 1] if i - 1 < len(got_ticks) else None
                lines.append(f"    tick {i - 1} dora-bt: {_dump(prev)}")
            lines.append(f"    tick {i} BT.CPP : {_dump(e)}")
            lines.append(f"    tick {i} dora-bt: {_dump(g)}")
            return "\n".join(lines)
    e_final = sorted(set(expected["final_halt"]))
    g_final = sorted(set(got["final_halt"]))
    if e_final != g_final:
        return header + (
            f"  final halt_tree() differs:\n    BT.CPP : {e_final}\n"
            f"    dora-bt: {g_final}"
        )
    e_bb, g_bb = expected["blackboard"], got["blackboard"]
    bad = sorted(
        k
        for k in set(e_bb) | set(g_bb)
        if k not in e_bb or k not in g_bb or not _values_equal(e_bb[k], g_bb[k])
    )
    if bad:
        rows = "\n".join(
            f"    {k!r}: BT.CPP {e_bb.get(k, '(missing)')!r}, "
            f"dora-bt {g_bb.get(k, '(missing)')!r}"
            for k in bad
        )
        return header + f"  final blackboard differs:\n{rows}"
    return None


# Deliberate difference: Sleep, Delay and Timeout run on BehaviorTree.CPP's wall-clock timer
# thread, on dora-bt's tree clock (the robot's simulated time in a mission). The runners make
# the two agree by sleeping period_ms of real time between BehaviorTree.CPP's ticks and
# advancing dora-bt's clock by as much; deadlines sit well between ticks.
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_conformance(case):
    expected = run_btcpp(case.xml, case.ticks, case.period_ms)
    got = run_dora(case.xml, case.ticks, case.period_ms)
    diff = _first_difference(case, expected, got)
    if diff:
        pytest.fail(diff, pytrace=False)


def test_case_names_unique():
    names = [c.name for c in CASES]
    assert len(names) == len(set(names))


def test_corpus_covers_builtin_nodes():
    tags, attrs = set(), set()
    for case in CASES:
        for el in ET.fromstring(case.xml).iter():
            tags.add(el.tag)
            attrs.update(el.attrib)
    assert not BUILTIN_NODES - tags, f"nodes never used: {BUILTIN_NODES - tags}"
    assert not PRE_POST_ATTRIBUTES - attrs, (
        f"attributes never used: {PRE_POST_ATTRIBUTES - attrs}"
    )


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case_loads_in_btcpp(case):
    check_loads(case.xml)
