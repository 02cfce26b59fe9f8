"""Each behaviour alone in the real world: real frames, real physics, real ticks."""

import numpy as np
import py_trees
import pytest

from dora_bt.skills.door_opening import DoorTarget
from dora_bt.tree import TICK_DT, load_tree
from dora_bt.world import SensorNoise, World, build_scene

Status = py_trees.common.Status


@pytest.fixture(scope="module")
def world():
    w = World(build_scene("workshop"), seed=1)
    yield w
    w.close()


def tree_from(tmp_path, body: str) -> py_trees.trees.BehaviourTree:
    path = tmp_path / "t.xml"
    path.write_text(f'<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T">{body}</BehaviorTree></root>')
    py_trees.blackboard.Blackboard.storage.clear()
    return py_trees.trees.BehaviourTree(load_tree(path))


def run(tree, world, seconds: float) -> Status:
    tree.setup(robot=world.robot)
    for _ in range(int(seconds / TICK_DT)):
        tree.tick()
        if tree.root.status != Status.RUNNING:
            break
        world.step(TICK_DT)
    return tree.root.status


def facing_door(world, distance=3.0, lateral=0.0, heading=0.0):
    t = world.truth.door()
    world.reset(base_pose=(t.center[0] + lateral, t.center[1] - distance, np.pi / 2 + heading))


def test_detect_door_succeeds_facing_a_door(world, tmp_path):
    facing_door(world)
    tree = tree_from(tmp_path, '<DetectDoor name="D" frames="3" door="{door}"/>')
    assert run(tree, world, 2.0) == Status.SUCCESS
    door = py_trees.blackboard.Blackboard.get("/door")
    truth = world.truth.door()
    assert np.linalg.norm(door.center - truth.center) < 0.03
    assert door.hinge_side == truth.hinge_side


def test_detect_door_fails_facing_a_wall(world, tmp_path):
    world.reset(base_pose=(0.0, 0.0, 0.0))  # facing the east wall
    tree = tree_from(tmp_path, '<DetectDoor name="D" frames="3" door="{door}"/>')
    assert run(tree, world, 2.0) == Status.FAILURE
    assert "no door" in tree.root.decorated.feedback_message


def test_navigate_reaches_its_goal(world, tmp_path):
    facing_door(world, distance=3.5, lateral=1.0, heading=0.3)
    tree = tree_from(
        tmp_path,
        '<Sequence name="S"><DetectDoor name="D" door="{door}"/><Navigate name="N" target="{door}" distance="2.0"/></Sequence>',
    )
    assert run(tree, world, 40.0) == Status.SUCCESS
    odom = world.robot.odometry()
    truth = world.truth.door()
    np.testing.assert_allclose(odom.xy, truth.center[:2] + 2.0 * truth.normal[:2], atol=0.05)
    assert abs(np.rad2deg(odom.yaw) - 90.0) < 3.0


def test_navigate_fails_cleanly_when_the_goal_is_inside_an_obstacle(world, tmp_path):
    facing_door(world)
    tree = tree_from(
        tmp_path,
        '<Sequence name="S"><DetectDoor name="D" door="{door}"/><Navigate name="N" target="{door}" distance="0.1"/></Sequence>',
    )
    assert run(tree, world, 5.0) == Status.FAILURE
    nav = next(n for n in tree.root.iterate() if n.name.endswith("N"))
    assert "obstacle" in nav.feedback_message
    assert abs(world.robot.odometry().v) < 1e-3


def test_grasp_reports_a_miss(tmp_path):
    world = World(build_scene("workshop"), noise=SensorNoise.off())
    truth = world.truth.door()
    world.reset(base_pose=(truth.center[0] + 0.2, truth.center[1] - 1.2, np.pi / 2))
    # A handle believed 25 cm in front of the real one: the fingers close on air.
    target = DoorTarget(
        p_handle_world=truth.handle_point + 0.25 * truth.normal,
        lever_dir_world=truth.lever_direction,
        n_open_world=truth.normal,
        p_hinge_world=truth.hinge_point,
        opens="pull",
    )
    tree = tree_from(tmp_path, '<Grasp name="G" target="{target}"/>')
    py_trees.blackboard.Blackboard.set("/target", target)
    assert run(tree, world, 15.0) == Status.FAILURE
    assert "miss" in tree.root.decorated.feedback_message
    world.step(1.0)
    assert world.robot.gripper_width() > 0.05  # it let go (opened) again
    world.close()


def test_preempting_a_running_behaviour_stops_the_robot(world, tmp_path):
    facing_door(world, distance=3.5, lateral=1.0)
    tree = tree_from(
        tmp_path,
        '<Sequence name="S"><DetectDoor name="D" door="{door}"/><Navigate name="N" target="{door}" distance="1.5"/></Sequence>',
    )
    tree.setup(robot=world.robot)
    for _ in range(40):  # detect, then drive for a while
        tree.tick()
        world.step(TICK_DT)
    nav = next(n for n in tree.root.iterate() if n.name.endswith("N"))
    assert nav.status == Status.RUNNING
    assert abs(world.robot.odometry().v) > 0.1
    tree.root.stop(Status.INVALID)  # the parent preempts: RUNNING -> INVALID
    assert nav.status == Status.INVALID
    world.step(1.5)  # the base decelerates at its 0.5 m/s^2 limit
    odom = world.robot.odometry()
    assert abs(odom.v) < 0.01 and abs(odom.omega) < 0.01
