"""The tree language without a robot: loading, checking, users' nodes, ticking pure logic.

Everything here runs in milliseconds: no world is built.
"""

import subprocess
import sys
import textwrap

import py_trees
import pytest
from py_trees.ports import BehaviourWithPorts, PortInformation

from dora_bt.bt import SKIPPED, Behaviour, TreeProblems, TreeRuntimeError, check_tree, load_tree
from dora_bt.tree import DEFAULT_TREE
from dora_bt.tree import check_tree as dora_check_tree
from dora_bt.tree import load_tree as dora_load_tree

Status = py_trees.common.Status


def tree_xml(body: str, extra: str = "", main: bool = True) -> str:
    head = '<root BTCPP_format="4" main_tree_to_execute="Main">' if main else '<root BTCPP_format="4">'
    return f'{head}\n<BehaviorTree ID="Main">\n{body}\n</BehaviorTree>\n{extra}</root>\n'


class Count(BehaviourWithPorts):
    """A user node: adds ``step`` to ``total`` and writes it; SUCCESS."""

    INPUT_PORTS = {"step": PortInformation(int, default_value=1), "total": PortInformation(int, required=False)}
    OUTPUT_PORTS = {"out": PortInformation(int, required=False)}

    def update(self):
        total = self.get_input("total", default=0) if self.blackboard_client.exists("total") else 0
        self._set_output("out", total + self.get_input("step"))
        return Status.SUCCESS


class Wait(py_trees.behaviour.Behaviour):
    """RUNNING twice, then SUCCESS; counts halts."""

    halts = 0

    def initialise(self):
        self.n = 0

    def update(self):
        self.n += 1
        return Status.SUCCESS if self.n > 2 else Status.RUNNING

    def terminate(self, new_status):
        if new_status == Status.INVALID:
            Wait.halts += 1


NODES = {"Count": Count, "Wait": Wait}


def problems_of(xml: str, tmp_path, nodes=NODES, name="t.xml"):
    path = tmp_path / name
    path.write_text(xml)
    return [str(p) for p in check_tree(path, nodes)]


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.storage.clear()
    yield
    py_trees.blackboard.Blackboard.storage.clear()


# -- loading and ticking -------------------------------------------------------------


def test_a_pure_logic_tree_ticks_without_setup():
    """No robot, no setup(): load and tick (``dora-bt bench tree`` prints how long it takes)."""
    xml = tree_xml(
        """<Sequence>
             <Script code="total := 40"/>
             <Count step="2" total="{total}" out="{total}"/>
             <ScriptCondition code="total == 42"/>
           </Sequence>"""
    )
    root = load_tree(xml, NODES)
    tree = py_trees.trees.BehaviourTree(root)
    tree.tick()
    assert root.status == Status.SUCCESS
    assert py_trees.blackboard.Blackboard.storage["/total"] == 42


def test_main_tree_to_execute_is_optional_with_one_tree():
    root = load_tree(tree_xml("<AlwaysSuccess/>", main=False))
    py_trees.trees.BehaviourTree(root).tick()
    assert root.status == Status.SUCCESS


def test_several_trees_need_main_tree_to_execute(tmp_path):
    xml = tree_xml("<AlwaysSuccess/>", '<BehaviorTree ID="Other"><AlwaysFailure/></BehaviorTree>', main=False)
    (problem,) = problems_of(xml, tmp_path)
    assert problem.startswith(f"{tmp_path / 't.xml'}:1:") and "main_tree_to_execute" in problem


def test_subtree_remapping_literals_and_autoremap():
    xml = tree_xml(
        """<Sequence>
             <Script code="a := 1"/>
             <SubTree ID="Add" total="{a}" step="5" out="{b}"/>
             <Script code="shared := 10"/>
             <SubTree ID="AddShared" _autoremap="true"/>
           </Sequence>""",
        """<BehaviorTree ID="Add"><Count step="{step}" total="{total}" out="{out}"/></BehaviorTree>
           <BehaviorTree ID="AddShared"><Sequence><Count total="{shared}" out="{shared}"/><Script code="_private := 1"/></Sequence></BehaviorTree>
        """,
    )
    root = load_tree(xml, NODES)
    py_trees.trees.BehaviourTree(root).tick()
    storage = py_trees.blackboard.Blackboard.storage
    assert root.status == Status.SUCCESS
    assert storage["/b"] == 6  # 1 + the SubTree's literal "5", converted by Count's int port
    assert storage["/shared"] == 11  # autoremapped to the parent's entry
    assert "/_private" not in storage  # keys starting with _ are not autoremapped
    assert any(key.endswith("/_private") for key in storage)


def test_include_path_relative_to_the_including_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "lib.xml").write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="Lib"><Script code="included := 1"/></BehaviorTree></root>'
    )
    main = tmp_path / "main.xml"
    main.write_text(tree_xml('<SubTree ID="Lib" _autoremap="1"/>', '<include path="sub/lib.xml"/>'))
    root = load_tree(main)
    py_trees.trees.BehaviourTree(root).tick()
    assert py_trees.blackboard.Blackboard.storage["/included"] == 1


def test_repeat_forever_and_halting_a_user_node():
    Wait.halts = 0
    xml = tree_xml(
        """<ReactiveSequence>
             <ScriptCondition code="go"/>
             <Repeat num_cycles="-1"><Wait/></Repeat>
           </ReactiveSequence>"""
    )
    py_trees.blackboard.Blackboard.storage["/go"] = True
    root = load_tree(xml, NODES)
    tree = py_trees.trees.BehaviourTree(root)
    for _ in range(4):
        tree.tick()
        assert root.status == Status.RUNNING
    py_trees.blackboard.Blackboard.storage["/go"] = False
    tree.tick()
    assert root.status == Status.FAILURE
    assert Wait.halts == 1  # the condition flipped: the RUNNING Wait was halted once


def test_timeout_sleep_and_delay_run_on_the_trees_clock():
    now = [0.0]
    xml = tree_xml(
        """<Sequence>
             <Timeout msec="1000"><Sleep msec="400"/></Timeout>
             <Delay delay_msec="300"><Script code="done := true"/></Delay>
             <Timeout msec="500"><Sleep msec="2000"/></Timeout>
           </Sequence>"""
    )
    root = load_tree(xml, clock=lambda: now[0])
    tree = py_trees.trees.BehaviourTree(root)
    statuses = []
    for _ in range(20):
        tree.tick()
        statuses.append(root.status)
        if root.status != Status.RUNNING:
            break
        now[0] += 0.1
    # Sleep 0.4 s, Delay 0.3 s, then the last Sleep is cut by its 0.5 s Timeout.
    assert statuses[-1] == Status.FAILURE
    assert 1.2 <= now[0] <= 1.3
    assert py_trees.blackboard.Blackboard.storage["/done"] in (1, True)
    limit = next(n for n in root.iterate() if getattr(n, "timed_out", False))
    assert "time limit" in limit.feedback_message


def test_skip_if_on_a_composite_returns_skipped_and_keeps_it_idle():
    xml = tree_xml('<Sequence _skipIf="true"><Wait/></Sequence>')
    root = load_tree(xml, NODES)
    py_trees.trees.BehaviourTree(root).tick()
    assert root.bt_result is SKIPPED
    assert root.decorated.status == Status.INVALID


def test_user_node_module_from_the_command_line(tmp_path):
    module = tmp_path / "my_nodes.py"
    module.write_text(
        textwrap.dedent(
            '''
            import py_trees
            from py_trees.ports import BehaviourWithPorts, PortInformation

            class Knock(BehaviourWithPorts):
                """Knock ``times`` times."""
                INPUT_PORTS = {"times": PortInformation(int, default_value=3, description="knocks")}
                OUTPUT_PORTS = {}

                def update(self):
                    return py_trees.common.Status.SUCCESS
            '''
        )
    )
    tree = tmp_path / "knock.xml"
    tree.write_text(tree_xml('<Knock times="2"/>'))
    proc = subprocess.run([sys.executable, "-m", "dora_bt.cli", "check", str(tree), "--nodes", str(module)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    proc = subprocess.run([sys.executable, "-m", "dora_bt.cli", "nodes", "--nodes", str(module)],
                          capture_output=True, text=True, timeout=60)
    assert '<Action ID="Knock">' in proc.stdout
    assert '<input_port name="times" type="int" default="3">knocks</input_port>' in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "dora_bt.cli", "check", str(tree)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "unknown node <Knock>" in proc.stdout


def test_dora_load_tree_knows_dora_bt_behaviours_and_user_nodes():
    root = dora_load_tree(tree_xml('<Sequence><FaultIs fault="{f}" kind="x"/><Count/></Sequence>'), nodes=NODES)
    assert [n.bt_id for n in list(root.iterate())[:2]] == ["FaultIs", "Count"]
    assert dora_check_tree(DEFAULT_TREE) == []


# -- the checker: every problem with its file and line ---------------------------------


def test_check_malformed_xml(tmp_path):
    (problem,) = problems_of('<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Sequence>\n</BehaviorTree></root>', tmp_path)
    assert problem.startswith(f"{tmp_path / 't.xml'}:4:") and "malformed XML" in problem


def test_a_problem_in_a_subtree_used_twice_is_told_once(tmp_path):
    xml = ('<root BTCPP_format="4" main_tree_to_execute="Main">\n'
           '<BehaviorTree ID="Main"><Sequence><SubTree ID="Sub"/><SubTree ID="Sub"/></Sequence></BehaviorTree>\n'
           '<BehaviorTree ID="Sub"><Sequence>\n<Nope/>\n</Sequence></BehaviorTree></root>')
    (problem,) = problems_of(xml, tmp_path)
    assert ":4: error: unknown node <Nope>" in problem


def test_check_unknown_node_with_a_suggestion(tmp_path):
    (problem,) = problems_of(tree_xml("<Sequence>\n  <Fallbak>\n <AlwaysSuccess/></Fallbak>\n</Sequence>"), tmp_path)
    assert ":4: error: unknown node <Fallbak> (did you mean Fallback?)" in problem


def test_check_attribute_that_is_not_a_port(tmp_path):
    xml = tree_xml('<Sequence>\n<RetryUntilSuccessful\n   num_failures="3">\n<AlwaysSuccess/></RetryUntilSuccessful></Sequence>')
    problems = problems_of(xml, tmp_path)
    assert any(":5: error: <RetryUntilSuccessful> has no port 'num_failures'" in p for p in problems), problems


def test_check_literal_that_does_not_convert(tmp_path):
    problems = problems_of(tree_xml('<Sequence>\n<Count step="two"/>\n<Sleep msec="-5"/></Sequence>'), tmp_path)
    assert any(":4: error: port 'step' of <Count>: 'two' is not an integer" in p for p in problems), problems
    assert any(":5: error: port 'msec' of <Sleep>: '-5' is not an integer >= 0" in p for p in problems), problems


def test_check_missing_and_recursive_subtrees(tmp_path):
    xml = tree_xml(
        '<Sequence>\n<SubTree ID="Nowhere"/>\n<SubTree ID="Loop"/>\n</Sequence>',
        '<BehaviorTree ID="Loop">\n<Sequence><SubTree ID="Loop2"/></Sequence></BehaviorTree>\n'
        '<BehaviorTree ID="Loop2">\n<SubTree ID="Loop"/></BehaviorTree>\n',
    )
    problems = problems_of(xml, tmp_path)
    assert any(":4: error: SubTree 'Nowhere': no BehaviorTree with that ID" in p for p in problems), problems
    assert any("error: SubTree 'Loop' includes itself (Loop -> Loop2 -> Loop)" in p for p in problems), problems


def test_check_script_syntax_error_names_line_and_column(tmp_path):
    xml = tree_xml('<Sequence>\n  <Script code="x := (1 + "/>\n  <AlwaysSuccess _skipIf="a &amp;&amp; "/>\n</Sequence>')
    problems = problems_of(xml, tmp_path)
    assert any(":4:" in p and "code: script syntax error" in p for p in problems), problems
    assert any(":5:" in p and "_skipIf: script syntax error" in p for p in problems), problems
    col = next(p for p in problems if "code:" in p).split(":")[2]
    assert int(col) > 20  # past the attribute's opening quote, at the parse failure


def test_check_missing_include(tmp_path):
    problems = problems_of(tree_xml("<AlwaysSuccess/>", '<include path="nope.xml"/>\n'), tmp_path)
    assert any(":5: error: include 'nope.xml': no such file" in p for p in problems), problems


def test_check_children_counts(tmp_path):
    problems = problems_of(tree_xml("<Sequence>\n<Inverter/>\n<IfThenElse><AlwaysSuccess/></IfThenElse>\n<Sequence/></Sequence>"), tmp_path)
    assert any(":4: error: <Inverter> takes exactly 1 child, not 0" in p for p in problems), problems
    assert any(":5: error: <IfThenElse> takes 2 to 3 children, not 1" in p for p in problems), problems
    assert any(":6: error: <Sequence> takes 1 or more children, not 0" in p for p in problems), problems


def test_check_warns_about_a_key_no_node_writes(tmp_path):
    problems = problems_of(tree_xml('<Sequence>\n<Count total="{totl}"/>\n<Script code="y := x + 1"/></Sequence>'), tmp_path)
    assert any(":4: warning: {totl} is read here but no node writes it" in p for p in problems), problems
    assert any(":5: warning: {x} is read here but no node writes it" in p for p in problems), problems
    assert all("error" not in p for p in problems)


def test_check_takes_the_main_trees_model_ports_for_what_the_application_sets(tmp_path):
    # A key the application writes on the root blackboard before the first tick is declared as the
    # main tree's port in <TreeNodesModel>, as Groot2 writes a tree's interface.
    model = '<TreeNodesModel><SubTree ID="Main"><input_port name="totl"/></SubTree></TreeNodesModel>\n'
    problems = problems_of(tree_xml('<Sequence>\n<Count total="{totl}"/>\n<Script code="y := x + 1"/></Sequence>',
                                    model), tmp_path)
    assert not any("{totl}" in p for p in problems), problems
    assert any(":5: warning: {x} is read here but no node writes it" in p for p in problems), problems


def test_load_raises_the_first_error_as_one_line(tmp_path):
    path = tmp_path / "t.xml"
    path.write_text(tree_xml("<Sequence>\n<Nope/>\n</Sequence>"))
    with pytest.raises(TreeProblems) as info:
        load_tree(path)
    assert str(info.value) == f"{path}:4: unknown node <Nope>; `dora-bt nodes` lists the known ones"


class Mean(Behaviour):
    """Writes the mean of ``values`` (a ;-separated vector) plus ``offset``."""

    INPUT_PORTS = {"values": PortInformation(list[float]), "offset": PortInformation(float, default_value=0.0)}
    OUTPUT_PORTS = {"mean": PortInformation(float, required=False)}

    def update(self):
        values = self.get_input("values")
        self._set_output("mean", sum(values) / len(values) + self.get_input("offset"))
        return Status.SUCCESS


class Broken(py_trees.behaviour.Behaviour):
    def update(self):
        return {}["no such key"]


def test_vectors_and_script_numbers_reach_typed_ports():
    xml = tree_xml('<Sequence><Script code="off := 2"/><Mean values="1;2.5;5.5" offset="{off}" mean="{m}"/></Sequence>')
    root = load_tree(xml, {"Mean": Mean})
    py_trees.trees.BehaviourTree(root).tick()
    assert root.status == Status.SUCCESS
    assert py_trees.blackboard.Blackboard.storage["/m"] == pytest.approx(5.0)  # 3.0 + the script's integer 2


def test_a_behaviour_that_raises_names_its_node(tmp_path):
    path = tmp_path / "t.xml"
    path.write_text(tree_xml('<Sequence>\n<Broken name="Oops"/>\n</Sequence>'))
    root = load_tree(path, {"Broken": Broken})
    with pytest.raises(TreeRuntimeError) as info:
        py_trees.trees.BehaviourTree(root).tick()
    assert str(info.value) == f"node 'Oops' ({path}:4): KeyError: 'no such key'"


def test_the_dora_nodes_list_names_every_dora_bt_behaviour():
    from dora_bt.tree import DORA_NODES, dora_nodes

    behaviours = __import__("dora_bt.behaviours", fromlist=["*"])
    defined = {name for name, obj in vars(behaviours).items()
               if isinstance(obj, type) and issubclass(obj, py_trees.behaviour.Behaviour)
               and hasattr(obj, "INPUT_PORTS") and name != "RobotBehaviour"}
    assert set(DORA_NODES) == defined
    assert set(dora_nodes()) == defined


def test_replay_to_picks_a_fresh_tree_up_at_a_node():
    from dora_bt.bt.runtime import replay_to

    Wait.halts = 0
    xml = tree_xml('<Sequence><Script name="A" code="a := 1"/><Fallback name="F"><AlwaysFailure name="X"/>'
                   '<Wait name="B"/></Fallback><Script name="C" code="c := 1"/></Sequence>')
    root = load_tree(xml, NODES)
    results = {"A": Status.SUCCESS, "X": Status.FAILURE}
    assert sorted(replay_to(root, "B", results)) == ["A", "X"]
    tree = py_trees.trees.BehaviourTree(root)
    tree.tick()
    storage = py_trees.blackboard.Blackboard.storage
    assert "/a" not in storage  # A was not run again: it returned its recorded SUCCESS
    b = next(n for n in root.iterate() if n.name == "B")
    assert b.status == Status.RUNNING
    tree.tick()
    tree.tick()  # Wait runs three ticks
    assert root.status == Status.SUCCESS and storage["/c"] == 1
