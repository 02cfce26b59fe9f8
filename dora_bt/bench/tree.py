"""``dora-bt bench tree``: what the tree language costs, without a robot.

* loading and checking ``trees/open_door.xml`` (ms);
* one tick of a pure-logic tree of 40 nodes (Sequence, Fallback, ReactiveSequence,
  RetryUntilSuccessful, Inverter, Script, ScriptCondition, pre/post-conditions) (us);
* the same control flow built from py_trees' own composites, ticked by py_trees, for
  the ratio: what BehaviorTree.CPP's semantics cost over py_trees' (both measured here,
  in the same run);
* parsing and evaluating a small script (us).
"""

from __future__ import annotations

import json
import time

import py_trees

from ..bt import load_tree
from ..bt.scripting import DictEnvironment, parse_script
from ..tree import DEFAULT_TREE, check_tree
from ..tree import load_tree as load_dora_tree

Status = py_trees.common.Status

_BRANCH = """
    <Fallback>
      <Sequence>
        <ScriptCondition code="n &lt; 1000000 &amp;&amp; evens != -1"/>
        <Inverter><AlwaysFailure/></Inverter>
        <Script code="evens += 1"/>
      </Sequence>
      <RetryUntilSuccessful num_attempts="2"><AlwaysSuccess _onSuccess="odds += 1"/></RetryUntilSuccessful>
    </Fallback>"""
LOGIC_TREE = f"""<root BTCPP_format="4">
  <BehaviorTree ID="Logic">
    <Sequence>
      <Script code="n := 0; evens := 0; odds := 0"/>
      <ReactiveSequence>
        <ScriptCondition code="n >= 0"/>
        <Sequence>{_BRANCH * 5}
          <Script code="n += 1"/>
        </Sequence>
      </ReactiveSequence>
    </Sequence>
  </BehaviorTree>
</root>"""


def _py_trees_equivalent() -> py_trees.behaviour.Behaviour:
    """The same shape from py_trees' composites, with trivial leaves."""
    ok = lambda name: py_trees.behaviours.Success(name=name)  # noqa: E731
    branches = []
    for k in range(5):
        seq = py_trees.composites.Sequence(f"s{k}", memory=True, children=[
            ok("cond"), py_trees.decorators.Inverter("inv", py_trees.behaviours.Failure("f")), ok("script")])
        retry = py_trees.decorators.Retry("retry", ok("succ"), num_failures=2)
        branches.append(py_trees.composites.Selector(f"fb{k}", memory=True, children=[seq, retry]))
    body = py_trees.composites.Sequence("body", memory=True, children=[*branches, ok("inc")])
    reactive = py_trees.composites.Sequence("reactive", memory=False, children=[ok("guard"), body])
    return py_trees.composites.Sequence("root", memory=True, children=[ok("init"), reactive])


def _per_call(fn, seconds: float = 0.5) -> float:
    fn()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn()
        n += 1
    return (time.perf_counter() - t0) / n


def run(args) -> int:
    load_dora_tree(DEFAULT_TREE)  # import dora-bt's behaviours once, outside the timings
    figures = {
        "load_open_door_ms": 1e3 * _per_call(lambda: load_dora_tree(DEFAULT_TREE)),
        "check_open_door_ms": 1e3 * _per_call(lambda: check_tree(DEFAULT_TREE)),
        "load_logic_tree_ms": 1e3 * _per_call(lambda: load_tree(LOGIC_TREE)),
    }
    py_trees.blackboard.Blackboard.storage.clear()
    root = load_tree(LOGIC_TREE)
    dora = py_trees.trees.BehaviourTree(root)
    native = py_trees.trees.BehaviourTree(_py_trees_equivalent())
    figures["logic_tree_nodes"] = len(list(root.iterate())) - 1
    figures["tick_logic_tree_us"] = 1e6 * _per_call(dora.tick)
    figures["tick_py_trees_equivalent_us"] = 1e6 * _per_call(native.tick)
    figures["tick_cost_ratio_dora_over_py_trees"] = figures["tick_logic_tree_us"] / figures["tick_py_trees_equivalent_us"]
    script = parse_script("x > 1.5 && n == 3 ? 'go' : 'wait'")
    env = DictEnvironment({"x": 2.0, "n": 3})
    figures["parse_script_us"] = 1e6 * _per_call(lambda: parse_script("x > 1.5 && n == 3 ? 'go' : 'wait'"), 0.2)
    figures["evaluate_script_us"] = 1e6 * _per_call(lambda: script.evaluate(env), 0.2)
    assert root.status == Status.SUCCESS, "the logic tree must succeed"
    if args.json:
        print(json.dumps({k: round(v, 4) for k, v in figures.items()}))
    else:
        for k, v in figures.items():
            print(f"{k:40s} {v:10.3f}")
    return 0
