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
