"""Behaviour tests of KnockBeforeOpening, with dora-bt's pytest fixtures (no conftest.py):
``dora_world`` builds a simulated world, ``run_node`` runs one node in it, ``run_tree`` a
whole tree, in a world or as pure logic."""

from pathlib import Path

import numpy as np
import pytest

from dora_bt.skills import DoorTarget
from my_robot_nodes import NODES, KnockBeforeOpening

TREE = Path(__file__).resolve().parent.parent / "trees" / "knock_then_open.xml"


def door_target(world, shift=0.0) -> DoorTarget:
    """The door as the robot would perceive it; here built from the simulator's truth
    (``shift`` m along the door normal), so that the test is of the knock alone."""
    truth = world.truth.door()
    return DoorTarget(
        p_handle_world=truth.handle_point + shift * truth.normal,
        lever_dir_world=truth.lever_direction,
        n_open_world=truth.normal,
        p_hinge_world=truth.hinge_point,
        opens="pull",
    )


def test_knocks_three_times_on_the_leaf(dora_world, run_node):
    world = dora_world(scene="workshop", seed=3)
    target = door_target(world)
    drive = run_node("NavigateToHandle", {"target": target}, world=world)
    assert drive.status == "SUCCESS", drive.outcome["reason"]
    knock = run_node(KnockBeforeOpening, {"target": target, "knocks": 3, "force": 8.0}, world=world)
    assert knock.status == "SUCCESS", knock.outcome["reason"]
    contacts = [text for _, _, text in knock.trace.events("KnockBeforeOpening") if "contact" in text]
    assert len(contacts) == 3, contacts
    assert 8.0 <= knock.outputs["peak_force"] < 150.0  # an impact: its peak is well above the 8 N that ends the tap
    assert world.truth.door().angle < np.deg2rad(1.0)  # knocking does not open a latched door


@pytest.mark.dora_slow
def test_knocks_once_then_opens_the_door(dora_world, run_tree):
    world = dora_world(scene="workshop", start=(3.0, 0.4, 0.2))
    result = run_tree(TREE, nodes=NODES, world=world, time_limit=120.0)
    assert result.outcome["status"] == "SUCCESS", result.outcome["reason"]
    assert result.outcome["door_opened"]
    assert result.trace.node("Knock").succeeded_before("AdaptiveOpen")
    assert result.trace.never("AdaptiveOpen", peak_force_above=60)
    assert result.trace.blackboard("knocked") == 1


def test_how_many_knocks_is_pure_logic(run_tree):
    tree = """<root BTCPP_format="4"><BehaviorTree ID="Polite">
        <Sequence>
          <Script code="knocks := late ? 1 : 3"/>
          <ScriptCondition code="knocks >= 1"/>
        </Sequence></BehaviorTree></root>"""
    result = run_tree(tree, blackboard={"late": True})
    assert result.outcome["status"] == "SUCCESS"
    assert result.trace.blackboard("knocks") == 1


@pytest.mark.demo_failure
def test_demo_a_failing_knock_leaves_a_recording(dora_world, run_node):
    """Fails on purpose: each tap gives up after 5 cm, short of the leaf, so the knock meets
    nothing. Run it with ``-m demo_failure --dora-record-failures out`` to see what is kept."""
    world = dora_world(scene="workshop", seed=3)
    target = door_target(world)
    assert run_node("NavigateToHandle", {"target": target}, world=world).status == "SUCCESS"
    knock = run_node(KnockBeforeOpening, {"target": target, "knocks": 1, "reach": 0.05}, world=world)
    assert knock.status == "SUCCESS", knock.outcome["reason"]
