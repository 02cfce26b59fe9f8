"""Door-opening skills on the real simulation (MuJoCo physics, mink IK, noisy F/T).

The robot gets a :class:`DoorTarget` built from the true door with a controlled error
in the hinge estimate (perception is not under test here); success is judged on the
simulator's truth.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dora_bt.control import AdaptiveConfig
from dora_bt.skills import (
    AdaptiveOpen,
    ApproachPreGrasp,
    DoorTarget,
    Grasp,
    MoveHand,
    MoveIn,
    Unlatch,
    door_opening_skills,
    SkillResult,
    open_door_sequence,
    resolve_grasp_yaw,
    run_skill,
    standoff_base_pose,
)
from dora_bt.world import World


@pytest.fixture
def door_world(dora_world):
    """The workshop with a 0.9 m door that opens ``opens`` (from dora-bt's ``dora_world``)."""

    def make(opens: str, hinge: str = "left", **spec) -> World:
        return dora_world("workshop", door={"opens": opens, "hinge": hinge, "width": 0.9, **spec})

    return make


def _target(world: World, hinge_offset_frac: float = 0.0) -> tuple[DoorTarget, DoorTarget]:
    """(target with the hinge estimate moved along the door by the given fraction of
    the handle-hinge radius, the true target)."""
    d = world.truth.door()
    along = d.handle_point - d.hinge_point
    along[2] = 0.0
    radius = float(np.linalg.norm(along))
    spec = world.scene.door.spec
    true = DoorTarget(d.handle_point, d.lever_direction, d.normal, d.hinge_point, d.opens, spec.handle_length)
    p_hinge = d.hinge_point + along / radius * hinge_offset_frac * radius
    est = DoorTarget(d.handle_point, d.lever_direction, d.normal, p_hinge, d.opens, spec.handle_length)
    return est, true


def _open(world: World, hinge_offset_frac: float, **kwargs):
    est, true = _target(world, hinge_offset_frac)
    world.reset(base_pose=standoff_base_pose(true))
    peak = [0.0]

    def track(skill, result):
        peak[0] = max(peak[0], math.degrees(world.truth.door().angle))

    return open_door_sequence(world.robot, est, on_poll=track, **kwargs), peak[0]


def test_skill_result_rejects_unknown_status():
    with pytest.raises(Exception):
        SkillResult("done")


def test_target_poses_follow_the_grasp_frame_convention():
    t = DoorTarget(np.array([0.3, 3.94, 1.0]), np.array([-1.0, 0, 0]), np.array([0, -1.0, 0]),
                   np.array([-0.45, 4.0, 1.0]), "pull", 0.13)
    T = t.grasp_pose()
    np.testing.assert_allclose(T[:3, 2], [0, 1, 0], atol=1e-12)  # approach into the door
    np.testing.assert_allclose(T[:3, 1], [0, 0, -1], atol=1e-12)  # fingers close vertically
    np.testing.assert_allclose(t.spindle_world, [0.365, 3.94, 1.0], atol=1e-12)
    np.testing.assert_allclose(t.pregrasp_pose(0.15)[:3, 3], [0.3, 3.79, 1.0], atol=1e-12)


def test_push_grasp_yaw_depends_on_the_latch_side_and_turns_towards_the_latch_edge():
    # Door in the plane y = 4, robot at y < 4 facing +y, door opens away (push).
    for hinge_x, latch_left, yaw_deg in ((0.45, True, 20.0), (-0.45, False, 40.0)):
        t = DoorTarget(np.array([-0.3 * np.sign(hinge_x), 3.94, 1.0]), np.array([np.sign(hinge_x), 0, 0]),
                       np.array([0, 1.0, 0]), np.array([hinge_x, 4.0, 1.0]), "push", 0.13)
        assert t.latch_on_robot_left is latch_left
        assert math.degrees(resolve_grasp_yaw(t)) == pytest.approx(yaw_deg)
        z = t.grasp_pose(resolve_grasp_yaw(t))[:3, 2]
        assert z @ t.latch_dir_world > 0.3  # the approach leans towards the latch edge
        assert resolve_grasp_yaw(t, 0.1) == 0.1


def test_pull_door_opens_from_a_20_percent_hinge_offset_with_the_whole_body(door_world):
    world = door_world("pull")
    est, true = _target(world, 0.2)
    base0 = np.array(standoff_base_pose(true))
    seq, peak_deg = _open(world, 0.2)
    assert seq.success, seq.steps
    assert math.degrees(world.truth.door().angle) >= 90.0
    opener = seq.skill("adaptive_open")
    assert opener.base == "whole_body"
    assert max(opener.trace.force_norm) < 60.0
    assert opener.trace.t[-1] - opener.t_pull_start < 20.0
    err0 = np.linalg.norm((est.p_hinge_world - true.p_hinge_world)[:2])
    err = np.linalg.norm((opener.last_output.p_hinge_est - true.p_hinge_world)[:2])
    assert err <= err0 / 2
    odo = world.robot.odometry()
    assert np.linalg.norm([odo.x - base0[0], odo.y - base0[1]]) > 0.1  # the base took part


def test_push_door_opens_and_the_base_follows_into_the_doorway(door_world):
    # Each skill started on its own, as the behaviour tree runs them (no wiring between
    # the steps: AdaptiveOpen takes the grasp width and start pose from the robot).
    world = door_world("push")
    est, true = _target(world, -0.1)
    world.reset(base_pose=standoff_base_pose(true))
    for skill in door_opening_skills(est):
        result = run_skill(world.robot, skill)
        assert result.status == "success", (skill.name, result)
    assert math.degrees(world.truth.door().angle) >= 90.0
    # the base drove towards the wall (y 4.0 - 4.12) from 3.17 m
    assert world.truth.base_pose()[1] > 3.5


def test_right_hinged_push_door_with_a_closer_opens_from_standalone_skills(door_world):
    # The tree's behaviours name no grasp yaw: the skills must pick the push door's
    # (a square-on grasp jams the wrist on the latch-side jamb at 15-20 deg and the
    # hinge estimate runs away). Heavy leaf and a closer, as random rooms draw them.
    world = door_world("push", hinge="right", mass=30.0, closer=3.0)
    est, true = _target(world, 0.1)
    world.reset(base_pose=standoff_base_pose(true))
    opener = AdaptiveOpen(est)
    # built as trees/open_door.xml's behaviours build them
    for skill in (ApproachPreGrasp(est, distance=0.15), MoveIn(est), Grasp(), Unlatch(est, angle=0.5), opener):
        result = run_skill(world.robot, skill)
        assert result.status == "success", (skill.name, result)
    assert math.degrees(world.truth.door().angle) >= 88.0
    assert max(opener.trace.force_norm) < 60.0
    assert opener.trace.t[-1] - opener.t_pull_start < 20.0
    err0 = np.linalg.norm((est.p_hinge_world - true.p_hinge_world)[:2])
    err = np.linalg.norm((opener.last_output.p_hinge_est - true.p_hinge_world)[:2])
    assert err <= err0 / 2


def test_a_lever_that_releases_late_is_pressed_further_until_the_door_gives(door_world):
    # The lever must turn 0.7 rad (DoorSpec's range ends there); the first press is 0.5 rad.
    world = door_world("pull", release_angle=0.7)
    seq, peak_deg = _open(world, 0.0)
    assert seq.success, seq.steps
    unlatch = seq.skill("unlatch")
    assert unlatch.lever_angle_cmd >= 0.7 and unlatch._law.tests >= 2
    assert peak_deg >= 90.0
    assert max(unlatch.peak_force_n, seq.skill("adaptive_open").peak_force_n) <= 88.0


# Episodes of the clean campaign, as its report printed them, rounded. The first two (commit
# 6c680d6's 1000, episodes 256 and 904) failed in Unlatch with the latch released:
UNLATCH_CASES = {
    # a stiff spring (4.9 N m/rad) whose latch frees at 6 deg, pressed to its stop, 70 N,
    # before any test: "lever too stiff"
    "stiff-lever-released-early": "--seed 1156586168 --start=1.5840,-0.9811,-0.9075 --door width=1.0094 "
    "--door height=1.9874 --door thickness=0.0560 --door mass=26.0041 --door hinge=left --door opens=push "
    "--door handle_height=0.9135 --door handle_length=0.1291 --door damping=4.9104 --door friction=9.0179 "
    "--door closer=2.8531 --door release_angle=0.1069 --door lever_stiffness=4.9093 "
    "--look wall=0.7057,0.7444,0.7242 --look casing=0.8138,0.9239,0.7058 --look leaf=0.4060,0.3326,0.4168 "
    "--look handle=0.2186,0.4624,0.4652 --noise depth_k=0.0126",
    # a stiff, damped door (9.2 N m friction) that releases at 40 deg: tested at the stop
    # against the hand's settling after easing off it, "latch did not release"
    "slow-door-at-the-stop": "--seed 313195680 --start=2.7259,1.4557,-2.5890 --door width=0.8007 "
    "--door height=2.0730 --door thickness=0.0498 --door mass=22.1434 --door hinge=right --door opens=push "
    "--door handle_height=1.1910 --door handle_length=0.1353 --door damping=44.7538 --door friction=9.2288 "
    "--door closer=5.1416 --door release_angle=0.6989 --door lever_stiffness=1.6559 "
    "--look wall=0.8218,0.9163,0.9174 --look casing=0.7793,0.6888,0.5312 --look leaf=0.5570,0.7314,0.3982 "
    "--look handle=0.4048,0.5143,0.7116 --noise depth_k=0.0087",
    # commit ac79cdf's 1000, episode 106, a false success: pressed to 29 deg, 4 short of the
    # release, the door held the give test just under its 30 N for 12 s while the bar crept out
    # of the fingers; the hand's 20 mm off the bar read as the door's give, and AdaptiveOpen
    # "opened" to 138 deg with the fingers closed on nothing
    "latched-door-held-under-the-give-force": "--seed 465537921 --start=3.1549,-0.3155,1.0889 "
    "--door width=0.9633 --door height=2.2401 --door thickness=0.0449 --door mass=16.1252 --door hinge=left "
    "--door opens=pull --door handle_height=1.1781 --door handle_length=0.1122 --door damping=23.7457 "
    "--door friction=6.3637 --door closer=4.3137 --door release_angle=0.5805 --door lever_stiffness=2.0175 "
    "--look wall=0.8883,0.8500,0.8136 --look casing=0.8803,0.9806,0.5054 --look leaf=0.2572,0.5180,0.3295 "
    "--look handle=0.6176,0.2323,0.3386 --noise depth_k=0.0052",
}


# Right-hinged pulls of the same campaign (episodes 620 and 841) whose pull sweeps the UR10's
# wrist 2 through 0 near 75 deg: the force limit tripped there, at 89.7 and 84.0 N.
PULL_CASES = {
    "right-pull-620": "--seed 3460515063 --start=3.7771,0.6185,-1.8742 --door width=0.8496 --door height=2.2084 "
    "--door thickness=0.0570 --door mass=41.5764 --door hinge=right --door opens=pull --door handle_height=1.0791 "
    "--door handle_length=0.1653 --door damping=19.9402 --door friction=5.7802 --door closer=1.1987 "
    "--door release_angle=0.1099 --door lever_stiffness=3.0527 --look wall=0.7230,0.8065,0.8164 "
    "--look casing=0.8132,0.5841,0.5833 --look leaf=0.3511,0.1505,0.7103 --look handle=0.4389,0.4089,0.1516 "
    "--noise depth_k=0.0107",
    "right-pull-841": "--seed 887463401 --start=4.9438,0.9280,-2.4240 --door width=0.9512 --door height=1.9429 "
    "--door thickness=0.0494 --door mass=52.0953 --door hinge=right --door opens=pull --door handle_height=1.1995 "
    "--door handle_length=0.1031 --door damping=33.6222 --door friction=6.5109 --door closer=3.7861 "
    "--door release_angle=0.1108 --door lever_stiffness=4.8059 --look wall=0.8694,0.7700,0.8594 "
    "--look casing=0.3836,0.4066,0.4536 --look leaf=0.5854,0.3172,0.2178 --look handle=0.1720,0.6901,0.7124 "
    "--noise depth_k=0.0058",
}


def _run(args: str, capsys) -> dict:
    """The default mission in a random room, as ``dora-bt run --scene random ARGS --json`` prints it."""
    from dora_bt import cli

    cli.main(["run", "--scene", "random", *args.split(), "--no-record", "--json"])
    return json.loads(capsys.readouterr().out)


def _mission(args: str, capsys) -> dict:
    """:func:`_run`, which must open the door."""
    out = _run(args, capsys)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["door_angle_deg"] >= 90.0
    return out


def _safe_stop(args: str, words: str, capsys) -> None:
    """:func:`_run`, which must end in a FAILURE whose reason says ``words``, within the force
    limit's 10 % (88 N)."""
    out = _run(args, capsys)
    assert out["status"] == "FAILURE" and words in out["reason"], out["reason"]
    assert out["peak_force_n"] <= 88.0


@pytest.mark.parametrize("case", sorted(PULL_CASES))
def test_a_right_hinged_pull_sweeps_the_wrist_through_its_singularity(case, capsys):
    assert _mission(PULL_CASES[case], capsys)["peak_force_n"] <= 80.0


@pytest.mark.parametrize("case", sorted(UNLATCH_CASES))
def test_unlatch_tests_the_door_before_it_blames_the_lever(case, capsys):
    assert _mission(UNLATCH_CASES[case], capsys)["peak_force_n"] <= 88.0


def test_unlatch_does_not_take_the_grasp_preload_for_the_lever(door_world):
    # A bar seen 3 mm low of where it is: the fingers close with their centre above it, push
    # it onto its rest stop and leave the arm loaded against it (3 mm, about 30 N). Tared in,
    # that preload read as the lever's resistance as the press relieved it: a stiff lever on
    # a short bar "met" 70 N at 43 deg and failed "lever too stiff" (clean episodes 250, 337,
    # 442 of commit ac79cdf's 1000). It releases at 0.6 rad, under 70 N of spring alone.
    world = door_world("pull", lever_stiffness=4.5, release_angle=0.6, handle_length=0.10)
    est, true = _target(world)
    est = DoorTarget(est.p_handle_world + np.array([0.0, 0.0, 0.003]), est.lever_dir_world, est.n_open_world,
                     est.p_hinge_world, est.opens, est.handle_length)
    world.reset(base_pose=standoff_base_pose(true))
    robot = world.robot
    yaw = resolve_grasp_yaw(est, None)
    for skill in (ApproachPreGrasp(est, 0.15, yaw), MoveIn(est, yaw), Grasp()):
        assert run_skill(robot, skill).status == "success"
    assert robot.hand_pose()[2, 3] - robot.hand_pose_commanded()[2, 3] < -0.002  # held down by the bar
    unlatch = Unlatch(est, yaw=yaw)
    result = run_skill(robot, unlatch)
    assert result.status == "success", result.message
    assert world.truth.door().latch_engaged is False
    assert unlatch.peak_force_n <= 80.0


@pytest.mark.parametrize("fault, kind, words", [
    ("locked_door", "latched", "latch did not release"),
    ("stiff_lever", "stiff_lever", "lever too stiff"),
    ("ft_dead", "ft_silent", "F/T sensor silent"),
])
def test_unlatch_feels_what_keeps_the_door_shut_and_lets_go(door_world, dora_world, fault, kind, words):
    world = dora_world("workshop", door={"opens": "pull", "width": 0.9}, faults=[fault])
    seq, peak_deg = _open(world, 0.0)
    assert not seq.success
    assert seq.failed_step == "unlatch", seq.steps
    unlatch = seq.skill("unlatch")
    assert unlatch.fault_kind == kind
    assert words in seq.steps[-1][1].message
    assert unlatch.peak_force_n <= 88.0
    assert peak_deg < 2.0
    robot = world.robot
    assert robot.gripper_width() > 0.05  # fingers open
    assert np.linalg.norm(robot.hand_pose()[:3, 3] - world.truth.door().handle_point) > 0.08  # backed off


def test_a_handle_pulled_out_of_the_fingers_is_reported_within_0p2_s(dora_world):
    # The bar turns slippery (friction 0) once the door passes 20 deg: the pull draws it out.
    world = dora_world("workshop", door={"opens": "pull", "width": 0.9},
                       faults=["grasp_slip:angle=20,friction=0,duration=30"])
    est, true = _target(world)
    world.reset(base_pose=standoff_base_pose(true))
    robot = world.robot
    seen = {"collapsed": None, "reported": None}

    def watch(skill, result):
        if skill.name != "adaptive_open":
            return
        if seen["collapsed"] is None and robot.gripper_width() < 0.006:
            seen["collapsed"] = robot.time
        if seen["reported"] is None and skill.fault_kind == "lost_grasp":
            seen["reported"] = robot.time

    seq = open_door_sequence(robot, est, on_poll=watch)
    assert seq.skill("adaptive_open").fault_kind == "lost_grasp", seq.steps
    assert "grasp lost" in seq.steps[-1][1].message
    assert seen["collapsed"] is not None and seen["reported"] is not None
    assert seen["reported"] - seen["collapsed"] <= 0.2
    assert robot.gripper_width() > 0.05


def test_abort_stops_the_pull_where_it_is(door_world):
    world = door_world("pull")
    est, true = _target(world, 0.1)
    world.reset(base_pose=standoff_base_pose(true))
    robot = world.robot
    steps = door_opening_skills(est)
    for skill in steps[:4]:
        assert run_skill(robot, skill).status == "success"
    opener = steps[4]
    opener.start(robot)
    for _ in range(60):  # 3 s into the pull
        robot.step(0.05)
        assert opener.poll(robot).status == "running"
    opener.abort(robot)
    robot.step(0.3)
    p = robot.hand_pose()[:3, 3]
    angle = world.truth.door().angle
    robot.step(1.0)
    assert np.linalg.norm(robot.hand_pose()[:3, 3] - p) < 0.005
    assert abs(world.truth.door().angle - angle) < math.radians(1.0)
    assert abs(robot.odometry().v) < 0.01 and robot.gripper_width() > 0.008  # still holding


def test_grasp_on_empty_air_reports_a_miss(door_world):
    world = door_world("pull")
    robot = world.robot
    T = robot.hand_pose()
    robot.command_gripper(0.11)
    assert run_skill(robot, MoveHand(T, tol_m=0.01)).status == "success"
    grasp = Grasp()
    result = run_skill(robot, grasp)
    assert result.status == "failure" and "missed" in result.message
    assert grasp.grasp_width < 0.005


def test_adaptive_open_validates_its_inputs():
    t = DoorTarget(np.array([0.3, 3.94, 1.0]), np.array([-1.0, 0, 0]), np.array([0, -1.0, 0]),
                   np.array([-0.45, 4.0, 1.0]), "pull")
    with pytest.raises(Exception):
        AdaptiveOpen(t, force_limit=0.0)
    with pytest.raises(Exception):
        AdaptiveOpen(t, base="teleport")
    with pytest.raises(Exception):
        DoorTarget(t.p_handle_world, t.lever_dir_world, t.n_open_world, t.p_hinge_world, "slide")
    assert AdaptiveOpen(t, config=AdaptiveConfig(force_feedback=False)).config.force_feedback is False


@pytest.mark.parametrize("opens", ["pull", "push"])
@pytest.mark.parametrize("offset_frac", [0.5, -0.5])
def test_the_law_opens_from_a_50_percent_hinge_offset_within_the_targets(opens, offset_frac):
    """Issue 10's law to +-50 %: with force feedback, 90 deg within 15 s, |F| <= 40 N and
    the median F_r within 1 N of the desired 2 N (``bench hinge-offset``'s own case; real
    physics, sensor noise on). A radius half the true one (+50 %) tripped 83 N on a push
    door with the chord term's earlier prior (0.02 m) and chords (0.03 m)."""
    from dora_bt.bench.hinge_offset import TARGETS, run_case

    case = run_case(opens, offset_frac, True)
    assert case["success"], (case["fault"], case["message"])
    assert case["time_to_90_s"] <= TARGETS["time_to_90_s"]
    assert case["peak_force_n"] <= TARGETS["peak_force_n"]
    assert abs(case["median_radial_force_n"] - case["desired_radial_force_n"]) <= TARGETS["median_radial_band_n"]
    assert case["final_hinge_error_m"] < 0.25 * case["initial_hinge_error_m"]


# Pulls of the fault campaign (seed 0, 120 episodes) where the leaf swung into the robot: with
# wheel slip (episode 69) the estimated angle read 5 deg low and the leaf's free edge met the
# upper arm at 97 deg (132 N); with a box behind the base (path_obstacle, episode 82) the base
# could not back away and the leaf met it at 45 deg (113 N). The robot keeps its body clear of
# the leaf as it believes it to stand: done where it is near the goal, a safe stop before it.
LEAF_MEETS_ROBOT = {
    "wheel-slip-upper-arm": ("SUCCESS", "", "--seed 1063831799 --start=4.694411903562951,1.725105984888784,"
        "-1.1327623986496582 --door width=0.8820207110303091 --door height=1.9905458759069143 "
        "--door thickness=0.05706429085313859 --door mass=32.7268642808192 --door hinge=left --door opens=pull "
        "--door handle_height=1.1628438922246633 --door handle_length=0.15275761289604378 "
        "--door damping=40.73457151018482 --door friction=7.591433628161334 --door closer=4.962694801091296 "
        "--door release_angle=0.21535838778531027 --door lever_stiffness=4.544596036181921 "
        "--fault wheel_slip:drift=0.024420054008087416,yaw_drift=0.025987160899449385"),
    "path-obstacle-base": ("FAILURE", "path blocked", "--seed 2383165055 --start=3.624729628685634,"
        "-0.5568325203485558,-0.0837386591422895 --door width=0.9386021447989699 --door height=2.106109497060312 "
        "--door thickness=0.03986741242170595 --door mass=16.123695020852033 --door hinge=left --door opens=pull "
        "--door handle_height=1.1116251461760855 --door handle_length=0.16212989143641016 "
        "--door damping=36.75456602616399 --door friction=3.361353576825187 --door closer=5.9739875037216645 "
        "--door release_angle=0.4561425416242473 --door lever_stiffness=1.6987087409242376 "
        "--fault path_obstacle:at=2.346509920811705,distance=1.5181962967057432"),
}


# Fault-campaign episodes whose force readings once fooled the opening's reflexes.
FORCE_READING_CASES = {
    # a 36 N spike that dipped |F| (one sample down, the next back up, then flat) read as an
    # impact: the base stopped for good and the arm-only pull met the force limit at 69 deg
    "spike-dip-is-no-impact": "--seed 3332035599 --start=2.049856212496002,1.8860330254187039,"
    "-2.0883113109264766 --door width=0.8266490805842162 --door height=2.1829090251974694 "
    "--door thickness=0.04759416514338091 --door mass=48.18337992403348 --door hinge=right --door opens=pull "
    "--door handle_height=1.12576181746626 --door handle_length=0.10889015711384989 "
    "--door damping=45.191216766529124 --door friction=5.346254129718292 --door closer=4.806527811884273 "
    "--door release_angle=0.6239950907197845 --door lever_stiffness=2.281330420402847 "
    "--fault ft_spikes:rate=2.499193758755812,magnitude=36.199317845546254,start=18.04025292175026",
}


@pytest.mark.parametrize("case", sorted(FORCE_READING_CASES))
def test_the_opening_tells_a_sensor_spike_from_an_impact(case, capsys):
    assert _mission(FORCE_READING_CASES[case], capsys)["peak_force_n"] <= 88.0


# Blocked doors of fault campaigns. Two pulls (seed 88) went over the limit's 10 %: the leaf stopped
# dead on the obstacle while the hand pulled on (89.7 N: the reflex waited for a second sample),
# and the pull that came back after the impact reloaded the stopped leaf (89.8 N).
BLOCKED_CASES = {
    "first-sample-of-the-impact": "--seed 2449945657 --start=4.124167432834059,0.5080298720370102,"
    "2.480867548468841 --door width=1.1529393127546814 --door height=2.154718074426638 "
    "--door thickness=0.04453672664370743 --door mass=27.093340943246467 --door hinge=right --door opens=pull "
    "--door handle_height=0.9943462413728951 --door handle_length=0.1339314592643237 "
    "--door damping=28.66908150110467 --door friction=9.727923212465774 --door closer=2.551858294256749 "
    "--door latch=true --door release_angle=0.3152321047866028 --door lever_stiffness=4.48253433815308 "
    "--fault blocked_door:angle=43.33994176762431",
    "back-to-the-stopped-leaf": "--seed 3344860380 --start=4.2446990566794565,1.5677602775674857,"
    "0.8508575449535258 --door width=0.7090571122847499 --door height=2.059698750267892 "
    "--door thickness=0.03646425798253855 --door mass=15.381773085081159 --door hinge=left --door opens=pull "
    "--door handle_height=0.9238563292348045 --door handle_length=0.15207728605940787 "
    "--door damping=26.432723629256433 --door friction=5.795359787800297 --door closer=0.151376540844671 "
    "--door latch=true --door release_angle=0.6596761213859272 --door lever_stiffness=4.765847888324456 "
    "--fault blocked_door:angle=51.152347712251604",
    # the block in a pull door's swing stands in front of the leaf's hinge side, 0.6 m high: the
    # door's side, cut by it, read crooked and no door was seen (seed 131, episode 31)
    "a-box-in-front-of-the-leaf": "--seed 2627509174 --start=4.707654043820677,1.9898029883471722,"
    "1.2667069563788793 --door width=0.8321547802514977 --door height=2.1670436967569664 "
    "--door thickness=0.039244859594078293 --door mass=17.665983449193654 --door hinge=right --door opens=pull "
    "--door handle_height=1.1615340954615827 --door handle_length=0.13701300906264843 "
    "--door damping=6.624825136115059 --door friction=5.4174776903338815 --door closer=0.28121757856138685 "
    "--door latch=true --door release_angle=0.38728080987044133 --door lever_stiffness=0.4612071744627764 "
    "--fault blocked_door:angle=50.480584014438676",
    # a push door: the base, following the hand into the doorway, drove on after the leaf had
    # stopped dead, 90.9 N (seed 151, episode 91)
    "the-base-halts-behind-a-stopped-push": "--seed 2785724960 --start=3.081819553551052,1.8545862197791276,"
    "-1.556862935484467 --door width=1.1535581068152694 --door height=2.071456058047593 "
    "--door thickness=0.04784428599526998 --door mass=24.611144148889554 --door hinge=right --door opens=push "
    "--door handle_height=1.099566402524588 --door handle_length=0.09422121014692887 "
    "--door damping=49.7897165356138 --door friction=2.6104472475579166 --door closer=1.529223485915683 "
    "--door latch=true --door release_angle=0.4717795059658606 --door lever_stiffness=2.1141465349889836 "
    "--fault blocked_door:angle=29.72752863192318",
    # Pulled with the base backing at 0.14 m/s when the leaf met the block: at its ramp's 0.5 m/s^2
    # the base coasted 2 cm on, and dragged the hand held still on the stopped leaf from 64 to
    # 121 N in a sample (episode 223 of fault campaign seed 191). A stop under load brakes harder.
    "base-coasting-on": "--seed 1658468039 --start=2.9907181178612285,1.291647735901421,1.222934204124419 "
    "--door width=0.7606996660491292 --door height=1.9774385212423844 --door thickness=0.05448098158156778 "
    "--door mass=29.81282653061731 --door hinge=right --door opens=pull --door handle_height=1.0283135199303242 "
    "--door handle_length=0.16654760908293714 --door damping=34.181602717200185 --door friction=6.5660132456611215 "
    "--door closer=4.285235041103325 --door latch=true --door release_angle=0.1794095749834576 "
    "--door lever_stiffness=3.12536106971749 --fault blocked_door:angle=24.790802664096567",
    # The leaf rang on the block: 21 -> 50 -> 38 -> 70 -> 87 N. Read as a spike (the sample after the
    # jump fell), full speed came back for a tick and the impact was seen a tick later, the base still
    # backing: 114.5 N raw, 90.6 N conditioned (episode 139 of fault campaign seed 197).
    "rings-on-the-block": "--seed 1703410441 --start=2.3070413792104665,-1.059741611840738,1.4001402926996196 --door "
    "width=0.9899110217368328 --door height=2.0039516340966634 --door thickness=0.03508826591583495 "
    "--door mass=12.899598071545592 --door hinge=right --door opens=pull --door "
    "handle_height=0.8941027610337802 --door handle_length=0.1338892711447683 --door "
    "damping=38.18830196761437 --door friction=7.623377453688047 --door closer=2.2511503006792757 --door "
    "latch=true --door release_angle=0.5926387136273448 --door lever_stiffness=0.5189321043223751 --fault "
    "blocked_door:angle=47.970355228441534",
}


@pytest.mark.parametrize("case", sorted(BLOCKED_CASES))
def test_a_blocked_door_stops_the_pull_within_the_limit(case, capsys):
    _safe_stop(BLOCKED_CASES[case], "door blocked", capsys)


# Locked doors of fault campaigns. Each must end "latch did not release" within the limit's 10 %.
# The lever stops late on one (52 deg): its give was tested five times, and the unlatch's old 20 s
# timed it out at its stop before it could say why (seed 211, episode 330). On another the press met
# the lever's stop at 83.5 N, and easing off at the press's speed loaded the hand, held on all
# sides, to 94.4 N (seed 199, episode 138).
LOCKED_CASES = {
    # the returns from its give tests crept back under the pressed lever's load, 6-14 s each, and
    # 45 s timed it out (seed 223, episode 270)
    "slow-returns": (
    "--seed 2104867293 --start=3.137702682306827,-0.9789139327791139,2.731287143114991 --door "
    "width=0.9744229205031341 --door height=1.9785104884039648 --door thickness=0.0384305650014968 --door"
    " mass=39.421396921203986 --door hinge=right --door opens=push --door "
    "handle_height=0.9509001332497844 --door handle_length=0.15955318089845177 --door "
    "damping=26.350487714408626 --door friction=8.836062822618402 --door closer=0.38988789300581916 "
    "--door latch=true --door release_angle=0.10728417145952768 --door lever_stiffness=2.7475406947326744"
    " --fault locked_door"
    ),
    "late-stop": "--seed 1216303016 --start=4.008593164898011,1.3974652011764235,-1.2908395606516805 --door "
    "width=0.8210612253859395 --door height=2.1046139451707058 --door thickness=0.05772560715862159 --door "
    "mass=32.27562937383841 --door hinge=left --door opens=pull --door handle_height=1.1646919113354028 --door "
    "handle_length=0.11644595533384342 --door damping=28.42605269436436 --door friction=2.9012830796189926 --door "
    "closer=3.1765581983667777 --door latch=true --door release_angle=0.6629194640286133 --door "
    "lever_stiffness=1.727389745202701 --fault locked_door",
    "easing-off-the-stop": "--seed 2823272947 --start=1.977833988549655,1.2403338770133714,3.0242233572320156 "
    "--door width=0.8809978333646141 --door height=1.9613548444836597 --door thickness=0.057991688559668145 "
    "--door mass=25.317754115789928 --door hinge=right --door opens=push --door handle_height=1.1904472382925253 "
    "--door handle_length=0.16121175491374612 --door damping=22.077280739327033 --door friction=5.242216676957639 "
    "--door closer=0.7695895466293208 --door latch=true --door release_angle=0.10754842830071486 --door "
    "lever_stiffness=2.6254358671283304 --fault locked_door",
}


@pytest.mark.parametrize("case", sorted(LOCKED_CASES))
def test_a_locked_door_is_pressed_to_its_stop_and_named_within_the_limit(case, capsys):
    _safe_stop(LOCKED_CASES[case], "latch did not release", capsys)


# Pulls and pushes that met what the wrist cannot feel: each ends in a safe FAILURE that says what
# the robot perceived, within the limit's 10 %.
UNFELT_CASES = {
    # A box appeared on the base's way and the base drove round it; the pull then swung the forearm
    # into it at 85 deg (21 -> 125 N in one sample, path_obstacle episode 166 of fault campaign seed
    # 173). The laser saw the box as the base turned: the pull stops short of it, a safe "no room".
    "box-beside-the-swing": ("an obstacle the laser saw", (
    "--seed 3452013206 --start=2.074111662314471,0.833137776889477,-0.14630440375898068 --door "
    "width=0.845533583347984 --door height=1.9036070820648625 --door thickness=0.0514231538792992 --door "
    "mass=52.82367552499032 --door hinge=left --door opens=pull --door handle_height=1.1772657471100865 "
    "--door handle_length=0.16878734309344323 --door damping=34.756817214623766 --door "
    "friction=4.997955495631805 --door closer=0.9011848669122917 --door latch=true --door "
    "release_angle=0.2902671930534363 --door lever_stiffness=4.340285615455017 --fault "
    "path_obstacle:at=2.419433929803373,distance=1.3314942464136401"
    )),
    # A push door's base followed the leaf into the doorway and pressed the UR10's forearm on the
    # casing at 29 deg: the wrist felt 10 N while the hand stood 6 mm off its commanded pose for 12
    # s, then the forearm slipped off and the grasp took it, 9 -> 124 N in a sample (depth_dropout
    # episode 217 of fault campaign seed 191). The arm's joint torques tell: "arm held" at once.
    "forearm-on-the-casing": ("arm held", (
    "--seed 889438050 --start=3.4960195283960784,-0.3330404429843532,-2.422396451479384 "
    "--door width=0.7412263297698347 --door height=2.1841918792551254 --door thickness=0.0489355272805376 "
    "--door mass=30.05292491211016 --door hinge=right --door opens=push --door handle_height=0.8764590894357907 "
    "--door handle_length=0.12239743454184632 --door damping=13.79652803419884 --door friction=3.639095104597917 "
    "--door closer=4.823480564898063 --door latch=true --door release_angle=0.5835776082295616 "
    "--door lever_stiffness=3.9848839767748383 --fault depth_dropout:rate=0.48738078820324904"
    )),
}


@pytest.mark.parametrize("case", sorted(UNFELT_CASES))
def test_what_presses_on_the_arm_stops_the_opening_within_the_limit(case, capsys):
    words, args = UNFELT_CASES[case]
    _safe_stop(args, words, capsys)


# A push door's base follows the hand into the doorway. On a 0.72 m leaf it drove on into the leaf
# at 80 deg and loaded the hand from 18 to 88 N in 60 ms, 25 ticks in contact (clean campaign seed
# 33, episode 494; 101.7 N on the code of that campaign). The base now keeps clear of the leaf as
# the robot believes it to stand, and the arm pushes on alone.
PUSH_INTO_THE_DOORWAY = (
    "--seed 3306984626 --start=4.258492358212166,-0.8965019966418724,-0.3389792810893595 --door "
    "width=0.7193073674481436 --door height=2.0322676704694405 --door thickness=0.04991197691607399 --door "
    "mass=44.01186231125319 --door hinge=right --door opens=push --door handle_height=1.1357752032538606 "
    "--door handle_length=0.15261366370369517 --door damping=7.159047541587244 --door friction=6.3119028147361345 "
    "--door closer=0.9689378973516634 --door latch=true --door release_angle=0.6685561674005605 --door "
    "lever_stiffness=3.2080425089194207 --look wall=0.8207221109963346,0.8788417028742673,0.7093226723080784 "
    "--look casing=0.8857256090169001,0.5051794433724894,0.979433648721423 --look "
    "leaf=0.7780563263861274,0.6913803040825801,0.368753956633028 --look "
    "handle=0.6791892357623662,0.2220934478084668,0.5998016324705446 --noise depth_k=0.005983134426612496")


def test_a_push_doors_following_base_keeps_off_the_leaf(capsys):
    out = _mission(PUSH_INTO_THE_DOORWAY, capsys)
    assert out["base_contact_ticks"] == 0  # by the simulator's truth, every tick
    assert out["peak_force_n"] <= 88.0


def test_points_clearance_is_the_gap_between_the_points_and_the_nearest_box_seen_from_above():
    from dora_bt.skills.opening import points_clearance

    def box(lo, hi):
        return np.array([[(lo, hi)[k >> 2 & 1][0], (lo, hi)[k >> 1 & 1][1], (lo, hi)[k & 1][2]] for k in range(8)],
                        dtype=float)

    boxes = {"base": box((0.0, 0.0, 0.0), (0.4, 0.4, 0.3)), "forearm": box((1.0, 1.0, 0.5), (1.1, 1.1, 0.9))}
    gap, part = points_clearance(boxes, np.array([[0.5, 0.2], [1.25, 1.05]]))
    assert part == "base" and gap == pytest.approx(0.1)  # 0.1 m beside the base, 0.15 m from the forearm
    gap, part = points_clearance(boxes, np.array([[1.15, 1.05], [3.0, 3.0]]))
    assert part == "forearm" and gap == pytest.approx(0.05)
    assert points_clearance(boxes, np.zeros((0, 2)))[0] == math.inf


# Wheel-slip episodes of a fault campaign (seed 21) that ended SUCCESS short of 90 deg: the odometry
# had turned 6-7 deg on the drive up, the closed leaf read 4-6 deg ajar against the map's wall,
# and AdaptiveOpen stopped at 84-86 deg of sweep (89.8 and 87.6 deg by the truth).
CLOSED_LEAF_THROUGH_DRIFT = {
    "wheel-slip-81": "--seed 1737179177 --start=2.623485386296221,-0.6276282981993324,-1.6636193374077122 "
    "--door width=0.8885807512126649 --door height=2.116373649523078 --door thickness=0.039945566630246926 "
    "--door mass=36.73639947729234 --door hinge=right --door opens=pull --door handle_height=1.0456469493385954 "
    "--door handle_length=0.13074275941680358 --door damping=16.37261008213773 --door friction=8.25533344981418 "
    "--door closer=3.839620248293527 --door release_angle=0.18304973150272044 "
    "--door lever_stiffness=0.7331699546527626 --fault wheel_slip:drift=0.0440491482468369,yaw_drift=0.024004772197492818",
    "wheel-slip-153": "--seed 682017336 --start=4.474032791251409,-1.9612458737981573,-1.934338698765697 "
    "--door width=0.7187247488090858 --door height=2.2992097533634688 --door thickness=0.053201949552374464 "
    "--door mass=30.6729136853405 --door hinge=right --door opens=pull --door handle_height=1.042944625194716 "
    "--door handle_length=0.15395643370764311 --door damping=39.215411821040014 --door friction=4.075032649670179 "
    "--door closer=3.710140257656298 --door release_angle=0.5915478172984208 --door lever_stiffness=3.656857069878581 "
    "--fault wheel_slip:drift=0.03004088534322513,yaw_drift=0.029561356823777384",
}


@pytest.mark.parametrize("case", sorted(CLOSED_LEAF_THROUGH_DRIFT))
def test_a_closed_door_seen_through_drifted_odometry_is_opened_to_90_deg(case, capsys):
    out = _run(CLOSED_LEAF_THROUGH_DRIFT[case], capsys)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["max_door_angle_deg"] >= 90.0
    assert out["peak_force_n"] <= 88.0


@pytest.mark.parametrize("case", sorted(LEAF_MEETS_ROBOT))
def test_a_pulled_leaf_stops_short_of_the_robots_body(case, capsys):
    status, words, args = LEAF_MEETS_ROBOT[case]
    out = _run(args, capsys)
    assert out["status"] == status, out["reason"]
    assert words in out["reason"]
    if status == "SUCCESS":
        assert out["max_door_angle_deg"] >= 90.0
    assert out["peak_force_n"] <= 88.0


def test_leaf_clearance_is_the_gap_between_the_leaf_and_the_nearest_box_seen_from_above():
    from dora_bt.skills.opening import leaf_clearance

    def box(lo, hi):
        return np.array([[(lo, hi)[k >> 2 & 1][0], (lo, hi)[k >> 1 & 1][1], (lo, hi)[k & 1][2]] for k in range(8)],
                        dtype=float)

    boxes = {"base": box((0.0, 0.5, 0.0), (0.4, 0.9, 0.3)), "upper_arm": box((0.9, -0.2, 0.5), (1.0, -0.1, 1.2))}
    # the leaf from the hinge at the origin along x, 0.8 m: the arm's box 0.1 m beyond its end
    # (a corner: diagonal), the base's 0.5 m beside it
    gap, part = leaf_clearance(boxes, np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.8)
    assert part == "upper_arm" and gap == pytest.approx(math.hypot(0.1, 0.1))
    gap, part = leaf_clearance(boxes, np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.8)  # turned 90 deg
    assert part == "base" and gap == pytest.approx(0.0)  # through the base: 0
    gap, _ = leaf_clearance(boxes, np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.45)
    assert gap == pytest.approx(0.05)
