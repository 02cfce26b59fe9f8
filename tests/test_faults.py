"""The fault model: each fault happens in the world as it says (real physics, real sensors),
and the default mission meets it as the fault's ``expected`` says: recovered, or a safe
FAILURE whose reason names what the robot perceived, with the force limit held."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from dora_bt.runner import run_mission
from dora_bt.world.faults import FAULTS, parse_fault


def test_every_fault_is_simulated_and_states_what_to_expect():
    from dora_bt.world.sim import IMPLEMENTED_FAULTS

    assert set(FAULTS) == IMPLEMENTED_FAULTS
    assert len(FAULTS) == 12
    for cls in FAULTS.values():
        assert cls.expected.startswith(("SUCCESS", "FAILURE"))
        fault = cls()
        assert parse_fault(fault.describe()) == fault  # the --fault text round-trips


@pytest.mark.parametrize("text, message", [
    ("camera_blakout", "unknown fault 'camera_blakout'"),
    ("ft_dead:when=3", "unknown parameter of fault ft_dead 'when'"),
    ("ft_dead:at=soon", "a number"),
    ("locked_door:x=1", "takes none"),
    ("blocked_door:angle=120", "[5, 85]"),
])
def test_a_bad_fault_is_one_line_and_exit_2(text, message):
    p = subprocess.run([sys.executable, "-m", "dora_bt.cli", "run", "--no-record", "--fault", text],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and message in p.stderr and "Traceback" not in p.stderr


# -- the world's side -----------------------------------------------------------------------

def test_camera_blackout_and_depth_dropout(dora_world):
    world = dora_world(faults=["camera_blackout:start=0.2,duration=0.3"])
    world.step(0.25)
    frame = world.robot.rgbd()
    assert not frame.rgb.any() and not frame.depth.any()
    world.step(0.3)
    assert world.robot.rgbd().rgb.any()
    world = dora_world(faults=["depth_dropout:rate=0.4"])
    clean = dora_world()
    lost = 1 - (world.robot.rgbd().depth > 0).mean()
    base = 1 - (clean.robot.rgbd().depth > 0).mean()
    assert lost - base == pytest.approx(0.4, abs=0.02)


def test_ft_bias_step_spikes_and_a_dead_sensor(dora_world):
    from dora_bt.world import SensorNoise

    quiet = SensorNoise.off()
    world = dora_world(faults=["ft_bias_step:at=0.5,force=30"], noise=quiet)
    world.step(0.4)
    before = world.robot.wrench().force
    world.step(0.2)
    assert world.robot.wrench().force - before == pytest.approx([0.0, 0.0, 30.0], abs=0.5)

    world = dora_world(faults=["ft_spikes:rate=10,magnitude=60"], noise=quiet)
    jumps, t = [], []
    for _ in range(300):  # 3 s at 100 Hz
        world.step(0.01)
        jumps.append(float(np.linalg.norm(world.robot.wrench().force)))
    f = np.array(jumps)
    spikes = np.flatnonzero(f > np.median(f) + 30)
    assert 15 <= len(spikes) <= 45  # 10 per second, some merged by the 30 ms spacing
    assert np.all(np.diff(spikes) >= 3)  # single samples, never two in a row

    world = dora_world(faults=["ft_dead:at=0.3"])
    world.step(0.35)
    dead = world.robot.wrench()
    world.step(0.5)
    again = world.robot.wrench()
    assert again.stamp == dead.stamp < 0.36 and np.array_equal(again.force, dead.force)


def _swing(world, torque: float, seconds: float) -> float:
    """Hold the lever down (a 3 N m torque on it) and push the door open with ``torque`` on
    its hinge; return the door's angle after ``seconds``, deg."""
    m = world.model
    door = world.scene.door
    world.data.qfrc_applied[m.jnt_dofadr[m.joint(door.lever_joint).id]] = 3.0
    world.data.qfrc_applied[m.jnt_dofadr[m.joint(door.hinge_joint).id]] = torque
    world.step(seconds)
    return math.degrees(world.truth.door().angle)


def test_locked_door_stiff_lever_and_slippery_bar(dora_world):
    world = dora_world(faults=["locked_door"])
    m = world.model
    lever = m.jnt_qposadr[m.joint(world.scene.door.lever_joint).id]
    world.data.qpos[lever] = 0.6  # pressed well past the 0.35 rad release
    world.step(0.1)
    assert world.truth.door().latch_engaged
    world = dora_world(faults=["stiff_lever:stiffness=40"])
    assert m.jnt_stiffness[m.joint(world.scene.door.lever_joint).id] != 40.0  # the other world's model is its own
    assert world.model.jnt_stiffness[world.model.joint(world.scene.door.lever_joint).id] == 40.0

    world = dora_world(faults=["grasp_slip:angle=10,friction=0.01,duration=0.5"])
    bar = world.model.geom(f"{world.scene.door.prefix}bar_f").id
    assert world.model.geom_friction[bar, 0] == 1.0
    _swing(world, 30.0, 0.05)
    while world.injector.state.slip_since is None and world.time < 3.0:
        world.step(0.05)
    assert math.degrees(world.truth.door().angle) >= 10.0
    low = world.model.geom_friction[bar, 0]
    world.step(0.6)
    assert low == pytest.approx(0.01) and world.model.geom_friction[bar, 0] == 1.0  # wiped after 0.5 s


def test_blocked_door_stops_at_its_angle_and_a_person_pushes_back(dora_world):
    world = dora_world(faults=["blocked_door:angle=40"])
    assert _swing(world, 40.0, 2.0) == pytest.approx(41.0, abs=2.5)
    free = dora_world()
    assert _swing(free, 40.0, 2.0) > 60.0

    world = dora_world(faults=["door_pushback:angle=20,torque=60,duration=1"])
    _swing(world, 15.0, 0.05)  # 15 N m opens it past 20 deg; then the person's 60 N m closes it again
    hinge = world.model.jnt_dofadr[world.model.joint(world.scene.door.hinge_joint).id]
    pushed, angles = [], []
    for _ in range(60):
        world.step(0.05)
        pushed.append(world.data.qfrc_applied[hinge])
        angles.append(math.degrees(world.truth.door().angle))
    free = dora_world()
    _swing(free, 15.0, 0.05)
    free.step(3.0)
    assert angles[-1] < math.degrees(free.truth.door().angle) - 10.0  # the push held it back
    assert min(pushed) == pytest.approx(15.0 - 60.0, abs=3.0)  # the push peaks at 60 N m against the 15
    assert pushed[-1] == pytest.approx(15.0)  # and is over


def test_wheel_slip_drifts_the_robots_frame_and_only_its_frame(dora_world):
    world = dora_world(faults=["wheel_slip:drift=0.1,yaw_drift=0.05"])
    robot = world.robot
    x0 = world.truth.base_pose()
    for _ in range(60):
        robot.command_base(0.5, 0.0)
        world.step(0.05)
    robot.command_base(0.0, 0.0)
    world.step(1.0)
    true_dist = float(np.hypot(*(np.array(world.truth.base_pose()[:2]) - x0[:2])))
    odom = robot.odometry()
    odom_dist = float(np.hypot(odom.x - x0[0], odom.y - x0[1]))
    assert true_dist > 1.0
    assert odom_dist == pytest.approx(1.1 * true_dist, rel=0.02)
    assert odom.yaw - x0[2] == pytest.approx(0.05 * 1.1 * true_dist, abs=0.01)
    # Everything the robot reads is in the drifted frame: the hand seen from the odometry
    # is where the odometry puts the base plus the arm's own kinematics.
    T_true = np.eye(4)
    T_true[:3, 3] = world.data.site_xpos[world._hand_site]
    hand = robot.hand_pose()
    D = world.injector.odom_to_true()
    assert np.allclose(D @ hand[:, 3], T_true[:, 3], atol=1e-9)
    assert not np.allclose(hand[:3, 3], T_true[:3, 3], atol=0.05)


def test_path_obstacle_appears_ahead_and_the_laser_sees_it(dora_world):
    world = dora_world(faults=["path_obstacle:at=0.5,distance=1.5"])
    before = world.robot.scan()
    world.step(0.6)
    after = world.robot.scan()
    ahead = np.abs(after.angles) < 0.05
    assert np.all(after.ranges[ahead] < before.ranges[ahead] - 1.0)
    assert after.ranges[ahead].mean() == pytest.approx(1.5 - 0.25 - 0.445, abs=0.05)  # box face, scanner at the front


# -- the robot's side: the default mission meets each fault ------------------------------------

EXPECTED = {
    # fault (its defaults unless given): (status, words the reason must hold)
    "camera_blackout:start=0,duration=5": ("SUCCESS", ""),
    "depth_dropout:rate=0.4": ("SUCCESS", ""),
    "ft_bias_step:at=22,force=35": ("SUCCESS", ""),
    "ft_spikes:rate=4,magnitude=80": ("SUCCESS", ""),
    "ft_dead:at=5": ("FAILURE", "F/T sensor silent"),
    # slippery for good: the regrasp slips too; slippery for a while: the regrasp after it holds
    "grasp_slip:angle=20,friction=0,duration=600": ("FAILURE", "grasp lost"),
    "grasp_slip:angle=20,friction=0,duration=5": ("SUCCESS", ""),
    "locked_door": ("FAILURE", "latch did not release"),
    "blocked_door:angle=45": ("FAILURE", "door blocked"),
    "door_pushback:angle=40,torque=30,duration=1.5": ("SUCCESS", ""),
    "wheel_slip:drift=0.05,yaw_drift=0.02": ("SUCCESS", ""),
    "path_obstacle:at=0,distance=2.0": ("FAILURE", "path blocked"),
    "stiff_lever:stiffness=40": ("FAILURE", "lever too stiff"),
}


@pytest.mark.parametrize("fault", list(EXPECTED))
def test_the_mission_meets_each_fault_as_expected_and_holds_the_force_limit(fault):
    status, words = EXPECTED[fault]
    out = run_mission(None, faults=(parse_fault(fault),))
    assert out["status"] == status, out["reason"]
    assert words in out["reason"]
    if status == "SUCCESS":
        assert out["max_door_angle_deg"] >= 90.0
    assert (out["peak_force_n"] or 0.0) <= 88.0


def _door(**fields):
    from dora_bt.world import DoorSpec

    return DoorSpec(**fields)
