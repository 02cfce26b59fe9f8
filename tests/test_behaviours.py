"""Each behaviour alone in the real world: real frames, real physics, real ticks, through
the same pytest fixtures users have (``dora_world``, ``run_node``, ``run_tree``)."""

import numpy as np
import py_trees

from dora_bt.skills.door_opening import DoorTarget
from dora_bt.tree import TICK_DT, load_tree
from dora_bt.world import SensorNoise

Status = py_trees.common.Status


def tree(body: str) -> str:
    return f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}</BehaviorTree></root>'


def test_detect_door_succeeds_facing_a_door(dora_world, run_node):
    world = dora_world(seed=1)
    result = run_node("DetectDoor", {"frames": 3}, world=world, time_limit=2.0)
    assert result.status == "SUCCESS"
    truth = world.truth.door()
    assert np.linalg.norm(result.outputs["door"].center - truth.center) < 0.03
    assert result.outputs["door"].hinge_side == truth.hinge_side


def test_detect_door_fails_facing_a_wall(dora_world, run_node):
    world = dora_world(seed=1)
    world.reset(base_pose=(0.0, 0.0, 0.0))  # facing the east wall
    result = run_node("DetectDoor", {"frames": 3}, world=world, time_limit=2.0)
    assert result.status == "FAILURE"
    assert result.outcome["reason"] == "DetectDoor: no door in view"


def test_navigate_reaches_its_goal(dora_world, run_tree):
    world = dora_world(start=(3.5, -1.0, 0.3), seed=1)
    result = run_tree(
        tree('<Sequence name="S"><DetectDoor name="D" door="{door}"/><Navigate name="N" target="{door}" distance="2.0"/></Sequence>'),
        world=world,
        time_limit=40.0,
    )
    assert result.outcome["status"] == "SUCCESS"
    assert result.trace.node("D").succeeded_before("N")
    odom = world.robot.odometry()
    truth = world.truth.door()
    np.testing.assert_allclose(odom.xy, truth.center[:2] + 2.0 * truth.normal[:2], atol=0.05)
    assert abs(np.rad2deg(odom.yaw) - 90.0) < 3.0


def test_navigate_fails_cleanly_when_the_goal_is_inside_an_obstacle(dora_world, run_tree):
    world = dora_world(seed=1)
    result = run_tree(
        tree('<Sequence name="S"><DetectDoor name="D" door="{door}"/><Navigate name="N" target="{door}" distance="0.1"/></Sequence>'),
        world=world,
        time_limit=5.0,
    )
    assert result.outcome["status"] == "FAILURE"
    assert result.outcome["failed_node"] == "N" and "obstacle" in result.outcome["reason"]
    assert abs(world.robot.odometry().v) < 1e-3


def test_grasp_reports_a_miss(dora_world, run_node):
    world = dora_world(noise=SensorNoise.off())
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
    result = run_node("Grasp", {"target": target}, world=world, time_limit=15.0)
    assert result.status == "FAILURE"
    assert "miss" in result.outcome["reason"]
    world.step(1.0)
    assert world.robot.gripper_width() > 0.05  # it let go (opened) again


def test_preempting_a_running_behaviour_stops_the_robot(dora_world):
    world = dora_world(start=(3.5, -1.0, 0.0), seed=1)
    py_trees.blackboard.Blackboard.storage.clear()
    root = load_tree(
        tree('<Sequence name="S"><DetectDoor name="D" door="{door}"/><Navigate name="N" target="{door}" distance="1.5"/></Sequence>')
    )
    bt = py_trees.trees.BehaviourTree(root)
    bt.setup(robot=world.robot)
    for _ in range(40):  # detect, then drive for a while
        bt.tick()
        world.step(TICK_DT)
    nav = next(n for n in root.iterate() if n.name == "N")
    assert nav.status == Status.RUNNING
    assert abs(world.robot.odometry().v) > 0.1
    root.stop(Status.INVALID)  # the parent halts it: RUNNING -> INVALID, terminate() stops the motion
    assert nav.status == Status.INVALID
    world.step(1.5)  # the base decelerates at its 0.5 m/s^2 limit
    odom = world.robot.odometry()
    assert abs(odom.v) < 0.01 and abs(odom.omega) < 0.01


def test_back_up_towards_open_moves_away_from_the_walls(dora_world, run_node):
    """1.3 m from the door's wall, facing along it: backing along the heading keeps the base
    as near the wall; towards="open" backs into the room, where the map shows more room."""
    from dora_bt.navigation import clearance_map

    def room(world):
        grid = world.robot.static_map()
        i, j = grid.cell_of(world.robot.odometry().xy)
        return float(clearance_map(grid)[i, j])

    results = {}
    for towards in ("heading", "open"):
        world = dora_world(seed=1, start=(1.3, 0.0, 1.5708))  # 1.3 m from the door, turned to face along the wall
        before = room(world)
        result = run_node("BackUp", {"distance": 1.0, "towards": towards}, world=world, time_limit=20.0)
        assert result.status == "SUCCESS", result.outcome["reason"]
        results[towards] = (before, room(world))
    (b0, after_heading), (b1, after_open) = results["heading"], results["open"]
    assert after_open > after_heading + 0.3
    assert after_open > b1 + 0.3
