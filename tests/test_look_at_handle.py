"""LookAtHandle: from the stand-off, the wrist camera measures the lever close up (real
rendering, real physics, a real py_trees tick loop)."""

import numpy as np
import pytest

from dora_bt import perception
from dora_bt.runner import Start, start_pose
from dora_bt.skills import DoorTarget, standoff_base_pose
from dora_bt.testing import make_test_world, run_node


@pytest.mark.parametrize("opens", ["push", "pull"])
def test_a_lever_measured_3_cm_off_along_the_door_is_found_where_it_is(opens):
    world = make_test_world("workshop", door={"opens": opens, "hinge": "right"})
    truth = world.truth.door()
    world.reset(base_pose=start_pose(world, Start(distance=2.5)))
    door = perception.estimate_door(world.robot.rgbd())
    assert door is not None
    along = np.cross([0.0, 0.0, 1.0], truth.normal)
    off = 0.03 * along  # as wheel slip leaves it: the robot's frame moved along the face
    length = world.scene.door.spec.handle_length
    measured = DoorTarget(truth.handle_point + off, truth.lever_direction, truth.normal, truth.hinge_point + off,
                          opens, length)
    world.reset(base_pose=standoff_base_pose(measured))
    result = run_node("LookAtHandle", {"target": measured, "door": door}, world=world)
    assert result.status == "SUCCESS", result.outcome["reason"]
    corrected = result.outputs["corrected"]
    middle = corrected.spindle_world + corrected.lever_dir_world * corrected.handle_length / 2
    assert np.linalg.norm(middle - truth.handle_point) < 0.01  # was 30 mm off
    assert np.linalg.norm((corrected.p_hinge_world - truth.hinge_point)[:2]) < 0.01  # moved with it
    assert corrected.handle_length == pytest.approx(length, abs=0.02)
    assert any("lever close up" in text for _, _, text in result.trace.events("LookAtHandle"))
