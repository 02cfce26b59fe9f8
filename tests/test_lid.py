"""The thesis's box lid (door-opening scene) and its Table 3 grid (bench hinge-offset --object lid)."""

import math

import numpy as np
import pytest

from dora_bt.bench.hinge_offset import TARGETS, THESIS_TABLE3, lid_offsets, run_case
from dora_bt.errors import DoraError
from dora_bt.world import World, build_scene


def test_the_lid_is_a_hinged_target_with_a_bar_handle_and_its_truth_follows_the_joint():
    world = World(build_scene("door-opening"))
    lid = world.truth.lid()
    assert lid.angle == 0.0 and lid.opens == "pull" and not lid.latch_engaged
    radius = np.linalg.norm((lid.handle_point - lid.hinge_point)[:2])
    assert radius == pytest.approx(math.hypot(0.12, 0.035), abs=1e-6)  # 3 cm in from the edge, 3.5 cm off the face
    assert lid.normal @ (lid.handle_point - lid.hinge_point) > 0.03  # the bar stands off the face, opening side
    # Turning the joint moves the grasp point on its circle about the hinge, towards the normal.
    m, d = world.model, world.data
    d.qpos[m.jnt_qposadr[m.joint("lid_hinge").id]] = math.radians(60)
    import mujoco

    mujoco.mj_forward(m, d)
    moved = world.truth.lid()
    assert math.degrees(moved.angle) == pytest.approx(60)
    assert np.linalg.norm((moved.handle_point - moved.hinge_point)[:2]) == pytest.approx(radius, abs=1e-6)
    assert (moved.handle_point - lid.handle_point) @ lid.normal > 0.08


def test_a_scene_without_the_lid_says_so():
    with pytest.raises(DoraError, match="no lid"):
        World(build_scene("workshop")).truth.lid()


def test_the_grid_is_the_thesis_table3():
    assert sorted(lid_offsets(False)) == sorted(THESIS_TABLE3[True]) == sorted(THESIS_TABLE3[False])
    assert sum(THESIS_TABLE3[True].values()) == 7 and sum(THESIS_TABLE3[False].values()) == 4


@pytest.mark.parametrize("offset_m", [0.030, -0.030])
def test_the_lid_opens_from_the_thesis_largest_hinge_offset_with_force_feedback(offset_m):
    """Real physics: grasp, the adaptive law scaled to the lid, release; the thesis failed both."""
    case = run_case("pull", 0.0, True, obj="lid", offset_m=offset_m)
    assert case["object"] == "lid" and case["offset_m"] == pytest.approx(offset_m)
    assert case["success"], (case["fault"], case["message"])
    assert case["max_door_angle_deg"] >= 90.0
    assert case["time_to_90_s"] <= TARGETS["time_to_90_s"]
    assert case["peak_force_n"] <= TARGETS["peak_force_n"]
    assert abs(case["median_radial_force_n"] - case["desired_radial_force_n"]) <= TARGETS["median_radial_band_n"]


def test_without_force_feedback_the_lid_fights_the_arm():
    """Thesis 4.2.3: without feedback the arc is too tight or too wide and the force rises."""
    with_fb = run_case("pull", 0.0, True, obj="lid", offset_m=-0.024)
    without = run_case("pull", 0.0, False, obj="lid", offset_m=-0.024)
    assert without["peak_force_n"] > 2.0 * with_fb["peak_force_n"]
    assert abs(without["median_radial_force_n"] - 2.0) > 2.0 * abs(with_fb["median_radial_force_n"] - 2.0) + 1.0


# -- the lid mission: dora-bt run --scene door-opening (trees/open_lid.xml) ---------------------

def test_the_door_opening_scene_runs_the_lid_tree_and_the_door_trees_stay_on_the_door():
    from dora_bt.runner import opens_lid
    from dora_bt.tree import DEFAULT_TREE, LID_TREE, load_tree, scene_tree

    assert scene_tree("door-opening") == LID_TREE and scene_tree("workshop") == DEFAULT_TREE
    assert opens_lid("door-opening", load_tree(LID_TREE))
    assert not opens_lid("door-opening", load_tree(DEFAULT_TREE))  # the wall's door, as before
    assert not opens_lid("workshop", load_tree(LID_TREE))


def test_the_lid_mission_starts_from_the_lid():
    from dora_bt.runner import Start, make_world

    world = make_world("door-opening", start=Start(), target="lid")
    try:
        lid = world.truth.lid()
        x, y, yaw = world.truth.base_pose()
        assert (lid.handle_point_closed - [x, y, 0.0]) @ -lid.normal == pytest.approx(2.0, abs=0.01)  # 2 m, facing it
        assert math.cos(yaw - math.atan2(-lid.normal[1], -lid.normal[0])) == pytest.approx(1.0)
    finally:
        world.close()


def test_perception_measures_the_lid_its_handle_and_its_hinge():
    """From the look pose: the lid's face is the plane its handle stands off (the first plane,
    the kitchen's, is the wall behind it), its sides where the face's depth ends."""
    import dataclasses

    from dora_bt.behaviours.kitchen import LOOK_BASE_M, LOOK_CAMERA_OUT, LOOK_CAMERA_UP
    from dora_bt.perception.fronts import estimate_front
    from dora_bt.skills import MoveHand, run_skill
    from dora_bt.skills.articulated import look_pose

    world = World(build_scene("door-opening"), seed=1)
    try:
        truth = world.truth.lid()
        n = truth.normal
        xy = truth.handle_point_closed[:2] + n[:2] * LOOK_BASE_M
        world.reset(base_pose=(xy[0], xy[1], math.atan2(-n[1], -n[0])))
        hint = truth.handle_point_closed + np.array([-0.03, 0.02, 0.025])
        robot = world.robot
        T = look_pose(robot.hand_pose(), robot.rgbd().T_world_camera, hint,
                      hint + n * LOOK_CAMERA_OUT + [0, 0, LOOK_CAMERA_UP])
        run_skill(robot, MoveHand(T, tol_m=0.01, tol_rad=0.03, timeout=6.0))
        frames = [robot.rgbd() for _ in range(3)]
        depth = np.stack([f.depth for f in frames])
        frame = dataclasses.replace(frames[-1], depth=np.where((depth > 0).all(0), depth.mean(0), 0).astype(np.float32))
        assert estimate_front(frame, hint) is None  # the kitchen's settings: the wall's plane, no bar off it
        est = estimate_front(frame, hint, faces=3, min_handle=0.03, edges="outline")
        assert est is not None and est.kind == "cabinet_door"
        assert np.linalg.norm(est.p_handle - truth.handle_point_closed) < 0.01
        assert np.linalg.norm((est.p_hinge - truth.hinge_point)[:2]) < 0.01
        assert est.width == pytest.approx(truth.width, abs=0.01)
        np.testing.assert_allclose(est.normal, truth.normal, atol=0.02)
    finally:
        world.close()


def test_the_lid_mission_opens_the_lid_and_leaves_the_door_shut():
    """``dora-bt run --scene door-opening`` end to end: perception, grasp, the hinge law, release."""
    from dora_bt.runner import run_mission

    out = run_mission(scene="door-opening", seed=0, record=None)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["target_kind"] == "lid" and out["opened"] is True and out["max_lid_angle_deg"] >= 90.0
    assert out["kind_measured"] == "cabinet_door" and out["joint_estimated"] == "revolute"
    assert out["door_opened"] is False and out["max_door_angle_deg"] < 1.0
    assert out["peak_force_n"] < 80.0
    assert out["handle_error_m"] < 0.01 and out["hinge_error_m"] < 0.01


def test_bad_lid_mission_input_is_one_error_line():
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "dora_bt.cli", "run", "--scene", "door-opening", "--start", "2,4,0",
                           "--no-record", "--json"], capture_output=True, text=True, timeout=120)
    lines = [line for line in proc.stderr.splitlines() if line.strip() and "GLFW" not in line and "warnings.warn" not in line]
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("dora-bt: error:") and "lateral" in lines[0], lines[0]
