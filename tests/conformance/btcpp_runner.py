"""BehaviorTree.CPP side of the dora-bt conformance suite.

``run_btcpp(xml, ticks, period_ms)`` runs a corpus tree in BehaviorTree.CPP
4.8 (through the ``behaviortreepy`` binding) with the scripted leaves
``<Act name="LABEL:SCRIPT"/>`` and ``<Cond name="LABEL:SCRIPT"/>`` and
returns a per-tick trace; ``conformance.dora_runner.run_dora`` returns the
same format for dora-bt.

Output format::

    {"ticks": [{"ticked": [[label, status], ...],   # leaf calls, in call order
                "halted": [label, ...],             # sorted, each label once
                "root": "RUNNING"|"SUCCESS"|"FAILURE"|"SKIPPED"}, ...],
     "final_halt": [label, ...],                   # sorted
     "blackboard": {key: int|float|str, ...}}

Attribution: the record of tick ``i`` holds everything from the end of
``tick_once`` number ``i - 1`` to the end of ``tick_once`` number ``i``, so a
leaf halted by a BT.CPP timer thread (Timeout) while the runner sleeps between
ticks appears in the *next* tick's ``halted``.  ``final_halt`` holds what
happens from the end of the last tick through ``halt_tree()``.

Blackboard: read from the root blackboard after the final ``halt_tree()``.
BT.CPP scripts store integer literals (and ``true``/``false``, which the
script grammar turns into the integers 1/0) as int64, arithmetic results as
double, and quoted literals, ``SetBlackboard`` literal values and SubTree
literal remappings as std::string.  The binding offers no type query, so the
type is recovered from the conversions the binding allows: a std::string
entry refuses ``get_bool`` with a message naming ``std::string`` (reported as
``str``); a number formats through ``get_string`` as ``"%d"`` for integers
(reported as ``int``) and as ``std::to_string(double)`` (``"2.500000"``) for
doubles (reported as ``float``).  Keys whose entry exists but was never
written (``get_string`` raises) are left out.
"""

from __future__ import annotations

import threading
import time
import xml.etree.ElementTree as ET

import behaviortreepy as bt

_STATUS_NAMES = {
    bt.NodeStatus.RUNNING: "RUNNING",
    bt.NodeStatus.SUCCESS: "SUCCESS",
    bt.NodeStatus.FAILURE: "FAILURE",
    bt.NodeStatus.SKIPPED: "SKIPPED",
    bt.NodeStatus.IDLE: "IDLE",
}
_LETTERS = {
    "R": (bt.NodeStatus.RUNNING, "RUNNING"),
    "S": (bt.NodeStatus.SUCCESS, "SUCCESS"),
    "F": (bt.NodeStatus.FAILURE, "FAILURE"),
}

# A leaf called more often than this within one tick_once means the tree loops
# forever inside BT.CPP (e.g. Repeat num_cycles=-1 over a synchronous
# success); the leaf then fails and the runner raises after the tick.
MAX_CALLS_PER_TICK = 1000


def parse_leaf_name(name: str, allowed: str) -> tuple[str, str]:
    """Split a scripted leaf's ``LABEL:SCRIPT`` name; raise ValueError if bad."""
    label, sep, script = name.rpartition(":")
    if not sep or not label or not script:
        raise ValueError(f"scripted leaf name {name!r} is not LABEL:SCRIPT")
    bad = set(script) - set(allowed)
    if bad:
        raise ValueError(
            f"scripted leaf {name!r}: script letters {sorted(bad)} not in {allowed!r}"
        )
    return label, script


def scripted_leaves(xml: str) -> dict[str, str]:
    """Validate the scripted leaves of a tree; return ``{label: script}``."""
    root = ET.fromstring(xml)
    scripts: dict[str, str] = {}
    for tag, allowed in (("Act", "RSF"), ("Cond", "SF")):
        for el in root.iter(tag):
            name = el.get("name")
            if name is None:
                raise ValueError(f"<{tag}> without a name")
            label, script = parse_leaf_name(name, allowed)
            if label in scripts:
                raise ValueError(f"duplicate scripted leaf label {label!r}")
            scripts[label] = script
    return scripts


class _Recorder:
    def __init__(self, scripts: dict[str, str]):
        self.scripts = scripts
        self.calls = {label: 0 for label in scripts}
        self.lock = threading.Lock()
        self.errors: list[str] = []
        self._new_record()

    def _new_record(self):
        self.ticked: list[list[str]] = []
        self.halted: set[str] = set()
        self.calls_this_tick = 0

    def take(self):
        """Return the (ticked, halted) collected so far and start a new record."""
        with self.lock:
            ticked, halted = self.ticked, sorted(self.halted)
            self._new_record()
        return ticked, halted

    def call(self, node):
        try:
            label, _ = parse_leaf_name(node.name(), "RSF")
            with self.lock:
                self.calls_this_tick += 1
                if self.calls_this_tick > MAX_CALLS_PER_TICK:
                    self.errors.append(
                        f"more than {MAX_CALLS_PER_TICK} leaf calls in one tick "
                        f"(BT.CPP loops forever?) at {label!r}"
                    )
                    return bt.NodeStatus.FAILURE
                script = self.scripts[label]
                k = self.calls[label]
                self.calls[label] = k + 1
                status, status_name = _LETTERS[script[min(k, len(script) - 1)]]
                self.ticked.append([label, status_name])
            return status
        except Exception as exc:  # the binding would swallow it: keep it
            with self.lock:
                self.errors.append(f"leaf callback failed: {exc!r}")
            return bt.NodeStatus.FAILURE

    def halt(self, node):
        try:
            label, _ = parse_leaf_name(node.name(), "RSF")
            with self.lock:
                self.halted.add(label)
        except Exception as exc:
            with self.lock:
                self.errors.append(f"leaf halt callback failed: {exc!r}")

    def raise_errors(self):
        with self.lock:
            errors, self.errors = self.errors, []
        if errors:
            raise RuntimeError("; ".join(errors))


def read_blackboard(blackboard) -> dict:
    """Read every initialised key of a BT.CPP blackboard with its stored type."""
    out = {}
    for key in sorted(blackboard.get_keys()):
        try:
            text = blackboard.get_string(key)
        except Exception:
            continue  # entry declared but never written
        try:
            blackboard.get_bool(key)
        except Exception as exc:
            if "std::string" in str(exc):
                out[key] = text
                continue
        # a number: int64 prints as "%d", double as std::to_string ("2.500000")
        try:
            out[key] = int(text)
        except ValueError:
            out[key] = blackboard.get_double(key)
    return out


def make_factory(recorder: _Recorder) -> bt.BehaviorTreeFactory:
    factory = bt.BehaviorTreeFactory()
    factory.register_simple_condition("Cond", recorder.call)
    factory.register_simple_stateful_action(
        "Act", recorder.call, recorder.call, recorder.halt
    )
    return factory


def build_tree(xml: str, blackboard=None):
    """Validate the scripted leaves and build the tree; return (tree, recorder)."""
    recorder = _Recorder(scripted_leaves(xml))
    factory = make_factory(recorder)
    if blackboard is None:
        tree = factory.create_tree_from_text(xml)
    else:
        tree = factory.create_tree_from_text(xml, blackboard)
    return tree, recorder


def _never_destroy(obj) -> None:
    """Keep ``obj`` alive until the process exits.

    BT.CPP's ``~Tree`` calls ``haltTree()``, which runs every node's
    ``_onHalted`` script again; a script that throws there (say it reads a key
    that was never written because the run failed early) escapes a destructor
    and std::terminate()s the whole interpreter.  After a failed run the tree
    is therefore leaked instead of destroyed.
    """
    import ctypes

    ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


_SCRIPT_WORDS = {"true", "false"}


def check_loads(xml: str) -> None:
    """Instantiate ``xml`` in BT.CPP (ports, scripts, subtrees) without ticking.

    The keys read by ``_onHalted`` scripts are pre-set to 0 so that the halt
    run by the tree's destructor cannot throw.
    """
    import re

    blackboard = bt.Blackboard.create()
    for el in ET.fromstring(xml).iter():
        script = el.get("_onHalted")
        if script:
            script = re.sub(r"'[^']*'|\"[^\"]*\"", "", script)
            for word in set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", script)):
                if word not in _SCRIPT_WORDS:
                    blackboard.set_int(word, 0)
    tree, _ = build_tree(xml, blackboard)
    del tree


def run_btcpp(xml: str, ticks: int, period_ms: int = 0) -> dict:
    """Run ``xml`` in BehaviorTree.CPP for ``ticks`` tick_once calls.

    Tick ``i`` (from 0) starts ``i * period_ms`` ms of wall time after the
    first one (absolute schedule, so timer deadlines do not drift), then the
    tree is halted once.  See the module docstring for the output format.
    """
    tree, recorder = build_tree(xml)
    records = []
    try:
        start = time.monotonic()
        for i in range(ticks):
            if i and period_ms:
                delay = start + i * period_ms / 1000.0 - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            status = tree.tick_once()
            ticked, halted = recorder.take()
            recorder.raise_errors()
            records.append(
                {"ticked": ticked, "halted": halted, "root": _STATUS_NAMES[status]}
            )
        tree.halt_tree()
        _, final_halt = recorder.take()
        recorder.raise_errors()
    except BaseException:
        _never_destroy(tree)
        try:
            tree.halt_tree()  # stop timers and running leaves; may throw again
        except Exception:
            pass
        raise
    return {
        "ticks": records,
        "final_halt": final_halt,
        "blackboard": read_blackboard(tree.root_blackboard()),
    }


def _format(result: dict) -> str:
    lines = []
    for i, rec in enumerate(result["ticks"]):
        calls = " ".join(f"{label}:{status[0]}" for label, status in rec["ticked"])
        lines.append(f"  t{i} {rec['root']:8} ticked=[{calls}] halted={rec['halted']}")
    lines.append(f"  final_halt={result['final_halt']} blackboard={result['blackboard']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the BT.CPP trace of corpus cases and check they are deterministic.

    ``cd tests && python -m conformance.btcpp_runner [--repeat N] [NAME ...]``
    """
    import argparse

    from conformance.corpus import CASES

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("names", nargs="*", help="substrings of case names")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    unstable = []
    for case in CASES:
        if args.names and not any(n in case.name for n in args.names):
            continue
        runs = [run_btcpp(case.xml, case.ticks, case.period_ms) for _ in range(args.repeat)]
        same = all(r == runs[0] for r in runs[1:])
        print(f"{case.name} ({case.ticks} ticks, {case.period_ms} ms)"
              f"{'' if same else '  NONDETERMINISTIC'}")
        print(_format(runs[0]))
        if not same:
            unstable.append(case.name)
            for r in runs[1:]:
                if r != runs[0]:
                    print("  differs:\n" + _format(r))
    if unstable:
        print(f"nondeterministic: {unstable}")
    return 1 if unstable else 0


if __name__ == "__main__":
    raise SystemExit(main())
