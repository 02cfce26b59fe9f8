"""``trees/open_door.xml`` in BehaviorTree.CPP itself (``behaviortreepy``), with the node IDs
and ports that ``dora-bt nodes`` prints.

The binding cannot declare ports for Python-registered nodes, so BehaviorTree.CPP would
refuse every attribute of a dora-bt node. The test therefore checks each such attribute
against the port list of ``dora-bt nodes``, and strips it before BehaviorTree.CPP
instantiates the tree; BehaviorTree.CPP's own nodes keep all their attributes and are
checked by BehaviorTree.CPP.
"""

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from dora_bt.tree import DEFAULT_TREE, TREES_DIR

bt = pytest.importorskip("behaviortreepy", reason="behaviortreepy (BehaviorTree.CPP 4.8 bindings, CPython 3.11 x86_64) is not installed")


@pytest.fixture(scope="module")
def model():
    proc = subprocess.run([sys.executable, "-m", "dora_bt.cli", "nodes"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    nodes = {}
    for node in ET.fromstring(proc.stdout).find("TreeNodesModel"):
        ports = {p.get("name") for p in node if p.tag.endswith("_port")}
        nodes[node.get("ID")] = (node.tag, ports)
    return nodes


def stripped_tree(model, path=DEFAULT_TREE) -> tuple[str, list[tuple[str, str]]]:
    """The tree (open_door.xml) with dora-bt nodes' attributes checked against their ports and removed."""
    root = ET.parse(path).getroot()
    dora_elements = []
    for element in root.iter():
        if element.tag not in model:
            continue
        ports = model[element.tag][1]
        for attribute in list(element.attrib):
            if attribute == "name":
                continue
            assert attribute in ports, f"<{element.tag} {attribute}=...> is not a port in dora-bt nodes: {sorted(ports)}"
            del element.attrib[attribute]
        dora_elements.append((element.tag, element.get("name")))
    return ET.tostring(root, encoding="unicode"), dora_elements


def factory_with(model, on_tick=None):
    factory = bt.BehaviorTreeFactory()
    on_tick = on_tick or (lambda node: bt.NodeStatus.SUCCESS)
    for node_id, (kind, _ports) in model.items():
        if kind == "Condition":
            factory.register_simple_condition(node_id, on_tick)
        else:
            factory.register_simple_stateful_action(node_id, on_tick, on_tick, lambda node: None)
    return factory


def test_btcpp_verifies_the_file_as_it_is(model):
    factory = factory_with(model)
    # BehaviorTree.CPP's VerifyXML: node IDs, children counts, SubTree IDs (the binding's
    # register_behavior_tree_from_file cannot take a path: it lacks pybind11's filesystem caster)
    factory.register_behavior_tree_from_text(DEFAULT_TREE.read_text())
    assert set(factory.registered_behavior_trees()) == {"OpenDoor", "SearchByTurning", "GraspAndOpen", "BackToTheDoor"}


def tick_once_in_btcpp(model, xml) -> list[str]:
    """BehaviorTree.CPP ticks the stripped tree once, every dora-bt node succeeding; the
    names of the nodes it ticked, in order."""
    ticked = []

    def on_tick(node):
        ticked.append(node.name())
        return bt.NodeStatus.SUCCESS

    tree = factory_with(model, on_tick).create_tree_from_text(xml)
    assert tree.tick_once() == bt.NodeStatus.SUCCESS
    return ticked


def test_btcpp_instantiates_and_ticks_it(model):
    xml, dora_elements = stripped_tree(model)
    assert len(dora_elements) >= 10
    ticked = tick_once_in_btcpp(model, xml)
    assert ticked == ["DetectDoor", "RemeasureIfAtEdge", "NavigateToDoor", "DetectHandle", "ApproachHandle",
                      "ByHandle", "LookAtHandle", "Grasp", "Unlatch", "AdaptiveOpen", "ReleaseHandle"]


def test_btcpp_pushes_the_leaf_when_the_target_is_not_by_the_handle(model):
    """IfThenElse: a target that is not opened by its handle (a push door too far open to
    grasp) goes to PushLeaf, not to the grasp."""
    xml, _ = stripped_tree(model)
    ticked = []

    def on_tick(node):
        ticked.append(node.name())
        return bt.NodeStatus.FAILURE if node.name() == "ByHandle" else bt.NodeStatus.SUCCESS

    tree = factory_with(model, on_tick).create_tree_from_text(xml)
    assert tree.tick_once() == bt.NodeStatus.SUCCESS
    assert ticked[4:] == ["ApproachHandle", "ByHandle", "PushLeaf", "ReleaseHandle"]


def test_the_mission_structure_runs_as_in_btcpp(model):
    """The mission's control flow with scripted outcomes, tick by tick in both engines: the
    first look fails and the robot turns; the first grasp misses and is retried; the first
    opening loses the grasp, the door was not ajar, the fault is seen; the way back to the
    stand-off is refused (the robot in the doorway), it backs out first, folds the arm, does
    not see the door again (and keeps it as it was), does not see through the doorway (the
    door not open yet), and the second attempt succeeds."""
    from conformance.btcpp_runner import run_btcpp
    from conformance.dora_runner import run_dora

    scripts = {
        "DetectDoor": "RRFRRS", "SearchTurn": "RRS", "RemeasureIfAtEdge": "RS", "NavigateToDoor": "RRS",
        "DetectHandle": "RS", "ApproachHandle": "RS", "LookAtHandle": "RS", "Grasp": "RFRS", "Unlatch": "RS", "AdaptiveOpen": "RRFRRS",
        "ByHandle": "S", "PushLeaf": "RS", "GraspWasLost": "S", "ReleaseHandle": "RS", "StepBack": "S",
        "PushDoorAjar": "F", "WasByHandle": "S", "ToTheStandOff": "F", "BackOut": "RS", "ThenToTheStandOff": "RS",
        "FoldTheArm": "RS", "DetectDoorAgain": "RF", "SeenThroughTheDoorway": "F", "SeenThroughAfterSlip": "F",
    }
    xml, _ = stripped_tree(model)
    root = ET.fromstring(xml)
    for element in root.iter():
        if element.tag in model:
            name = element.get("name")
            element.tag = "Cond" if model[element.tag][0] == "Condition" else "Act"
            element.attrib = {"name": f"{name}:{scripts[name]}"}
    xml = ET.tostring(root, encoding="unicode")
    expected = run_btcpp(xml, 40)
    got = run_dora(xml, 40)
    assert [t["root"] for t in got["ticks"]][-1] == "SUCCESS"
    for i, (e, g) in enumerate(zip(expected["ticks"], got["ticks"])):
        assert e == g, f"tick {i}: BT.CPP {e} dora-bt {g}"
    assert expected["final_halt"] == got["final_halt"]


def test_btcpp_verifies_instantiates_and_ticks_open_and_pass(model):
    path = TREES_DIR / "open_and_pass.xml"
    factory = factory_with(model)
    factory.register_behavior_tree_from_text(path.read_text())
    assert set(factory.registered_behavior_trees()) == {"OpenAndPass", "SearchByTurning", "GraspAndOpen"}
    xml, dora_elements = stripped_tree(model, path)
    assert ("PassThrough", "PassThrough") in dora_elements
    assert tick_once_in_btcpp(model, xml)[-2:] == ["AdaptiveOpen", "PassThrough"]


@pytest.mark.parametrize("tree, main, ticks", [
    ("open_kitchen.xml", "OpenKitchenFront", ["NavigateToLook", "DetectFront", "ApproachFront", "Grasp", "OpenFront",
                                              "ReleaseHandle"]),
    ("open_lid.xml", "OpenLid", ["NavigateToLook", "DetectLid", "ApproachLid", "Grasp", "OpenLid", "ReleaseHandle"]),
])
def test_btcpp_verifies_instantiates_and_ticks_the_front_trees(model, tree, main, ticks):
    path = TREES_DIR / tree
    factory = factory_with(model)
    factory.register_behavior_tree_from_text(path.read_text())
    assert set(factory.registered_behavior_trees()) == {main}
    xml, _ = stripped_tree(model, path)
    assert tick_once_in_btcpp(model, xml) == ticks
