"""A pull door with a closer held open from its doorway face (dora_bt.behaviours.doorface):
its geometry and its hand law in milliseconds, and one door end to end (real physics)."""

import math

import numpy as np
import pytest

from dora_bt.behaviours.doorface import FaceLaw, LeafFrame, face_approach, face_rotation, footprint_clear_of_leaf, \
    strip_bearing
from dora_bt.interface import Wrench

LEAF = LeafFrame(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))  # closed along +x, opens to +y


def test_the_strip_the_base_still_drives_through_bears_from_its_rear_and_side():
    # side 0.1 m from the hinge, rear 0.4 m before the plane, within a 0.8 m leaf's reach
    assert strip_bearing(0.1, 0.4, 0.8) == pytest.approx(math.atan2(0.4, 0.1))
    # a rear beyond the leaf's reach: the strip reaches as far as the leaf does
    assert strip_bearing(0.1, 2.0, 0.8) == pytest.approx(math.atan2(math.sqrt(0.8 ** 2 - 0.1 ** 2), 0.1))
    assert strip_bearing(0.1, -0.05, 0.8) == -math.inf  # past the plane: the leaf may close
    assert strip_bearing(0.9, 0.4, 0.8) == -math.inf  # beside the leaf's reach


def test_a_leaf_is_clear_of_the_robot_outline_only_outside_it_by_the_margin():
    extent = (-0.45, 0.45, -0.3, 0.3)  # behind, ahead, right, left of the base's centre
    yaw = -math.pi / 2  # heading through the doorway, towards -y
    base = np.array([0.4, 1.3])  # in front of a 0.8 m doorway, 0.85 m from the plane to its front
    assert footprint_clear_of_leaf(LEAF, math.radians(40), 0.8, 0.05, base, yaw, extent, 0.1)
    # at 90 deg the leaf's free edge (0, 0.8) stands 0.05 m off the base's front corner (0.1, 0.85)
    assert not footprint_clear_of_leaf(LEAF, math.radians(90), 0.8, 0.05, base, yaw, extent, 0.1)
    assert footprint_clear_of_leaf(LEAF, math.radians(90), 0.8, 0.05, base + [0.0, 0.2], yaw, extent, 0.1)


@pytest.mark.parametrize("a, yaw, pitch", [(0.7, 0.0, 0.0), (1.2, math.radians(65), math.radians(45))])
def test_the_hand_faces_the_doorway_face_turned_towards_the_hinge_and_down(a, yaw, pitch):
    d = face_approach(LEAF, a, yaw)
    assert float(d @ LEAF.n(a)) == pytest.approx(math.cos(yaw))  # pushes the way the leaf opens
    assert float(d @ LEAF.e(a)) == pytest.approx(-math.sin(yaw))  # turned towards the hinge
    R = face_rotation(d, pitch)
    assert R.T @ R == pytest.approx(np.eye(3), abs=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert R[2, 2] == pytest.approx(-math.sin(pitch))  # the approach points down
    assert R[:2, 2] / math.cos(pitch) == pytest.approx(d)
    assert R[2, 0] == pytest.approx(0.0, abs=1e-12)  # x horizontal


class _Arm:
    """An ideal arm for the law: the hand is where it was commanded last tick."""

    def __init__(self, T):
        self.T = T.copy()

    def hand_pose_commanded(self):
        return self.T

    def arm_contact_torque(self):
        return np.zeros(6)


def _wrench(f, t):
    return Wrench(np.asarray(f, dtype=float), np.zeros(3), np.eye(3), t)


def _law(a0=math.radians(40), r=0.7):
    offset = 0.06
    T = np.eye(4)
    T[:2, 3] = LEAF.point(r, a0, -offset - 0.05)  # 5 cm behind the face
    T[2, 3] = 0.9
    arm = _Arm(T)
    law = FaceLaw(arm, LEAF, T, a_start=a0, r=r, face_offset=offset, hold_angle=math.radians(95),
                  lost_angle=math.radians(60), force_limit=80.0)
    return arm, law


def _run(arm, law, leaf_angle, ticks, stiffness=3000.0, t0=0.0):
    """Ticks of the law against a leaf that stands at ``leaf_angle(t, hand)`` (rad): the
    contact a spring along the leaf's normal. Returns the time."""
    t = t0
    for _ in range(ticks):
        t += 0.01
        p = arm.T[:3, 3]
        a = leaf_angle(t, p)
        # how far the hand stands into the leaf's doorway face (beyond a few degrees, on its far side)
        depth = LEAF.radius(p) * (law.angle_of(p) - a)
        f = np.zeros(3)
        if 0.0 < depth < 0.03:
            f[:2] = -stiffness * depth * LEAF.n(a)  # the leaf pushes the hand back
        T, whole_body = law.update(t, arm.T, _wrench(f, t), 0.01)
        assert not whole_body
        arm.T = T.copy()
    return t


def test_the_law_seeks_the_face_pushes_the_leaf_open_and_holds_it_there():
    arm, law = _law()
    state = {"a": math.radians(42)}

    def leaf(t, p):
        # the leaf, pushed by the hand, turns with it (its closer keeps it on the fingers)
        a_hand = law.angle_of(p)
        state["a"] = max(min(state["a"], a_hand + 0.002), math.radians(42)) if law.mode in ("tare", "seek") \
            else a_hand + 0.002
        return state["a"]

    t = _run(arm, law, leaf, 100)
    assert law.mode == "seek" and law.tripped is None  # tared, moving in
    t = _run(arm, law, leaf, 3000, t0=t)
    assert law.tripped is None, law.tripped
    assert law.touched_at == pytest.approx(math.radians(42), abs=math.radians(2))
    assert law.mode == "hold"
    assert law.angle == pytest.approx(math.radians(95), abs=math.radians(0.5))
    assert law.peak_force < 40.0


def test_no_leaf_met_behind_where_it_was_seen_trips_the_law():
    arm, law = _law()
    _run(arm, law, lambda t, p: math.radians(10), 4000)  # the leaf swung shut meanwhile
    assert law.lost and "no leaf met" in law.tripped


def test_a_hand_driven_back_while_it_pushes_trips_the_law_and_holds_it_rigidly():
    arm, law = _law()
    state = {"a": math.radians(42)}
    t = _run(arm, law, lambda t, p: state["a"], 400)
    assert law.mode == "push"
    # the arm goes back (its links kept off a leaf closing onto them), with no force at the wrist
    for _ in range(100):
        t += 0.01
        arm.T[:2, 3] = LEAF.point(law.r_cmd, law.angle - 0.002, -law.face_offset - 0.01)
        law.update(t, arm.T, _wrench(np.zeros(3), t), 0.01)
        if law.tripped:
            break
    assert "drives the hand back" in law.tripped
    assert law.avoid_collisions is False  # held where it is, the arm's links not driven off the leaf
    T, _ = law.update(t + 0.01, arm.T, _wrench(np.zeros(3), t + 0.01), 0.01)
    assert T == pytest.approx(arm.T)


def test_the_follow_lowers_the_leaf_only_while_it_presses_on_the_fingers():
    arm, law = _law(a0=math.radians(94))
    arm.T = law.setpoint(math.radians(94), law.r_cmd)  # on the face
    law.mode, law.a_cmd = "follow", math.radians(94)
    law.ticks = 1000
    law.force.update(np.zeros(3), np.eye(3), 0.0, 0.0)
    for _ in range(law.force.tare_samples):
        law.force.update(np.zeros(3), np.eye(3), 0.0, 0.0)
    law.a_goal = law.a_floor = math.radians(20)
    a0 = law.a_cmd
    t = _run(arm, law, lambda t, p: math.radians(120), 50)  # a leaf held open beyond the hand
    assert law.a_cmd == pytest.approx(a0)  # no pressing, not yet a second: the hand waits
    t = _run(arm, law, lambda t, p: math.radians(120), 200, t0=t)
    assert law.a_cmd < a0  # then lowers slowly (a leaf the hinge's friction holds)
    assert a0 - law.a_cmd < law.free_rate * 2.0 + 1e-9


# open_and_pass campaign seed 121, episode 7: a 0.72 m pull leaf whose closer (3.6 N m/rad)
# beats its hinge's friction (2.4 N m) by 3 N m at 90 deg. Let go, it swung shut and came to
# rest at 37-40 deg; the base drove onto the doorway's line and nearer, the hand went round the
# free edge, pushed the leaf back open from behind to 64 deg, the base backed off, the hand
# pushed on to 95 deg and lowered the leaf behind the base as it passed.
CLOSER_PULL = (
    "--scene random --seed 1546459153 --start=4.4476858042916,1.633530263993737,1.5611073330028349 "
    "--door width=0.7239675685444026 --door height=1.9784679179119382 --door thickness=0.049002246365967485 "
    "--door mass=6.31469659061578 --door hinge=right --door opens=pull --door handle_height=1.0394738334247349 "
    "--door handle_length=0.14507079243197754 --door damping=26.51880696393881 --door friction=2.351499453287371 "
    "--door closer=3.642540960490794 --door latch=true --door release_angle=0.4296233399947639 "
    "--door lever_stiffness=4.013167059896359 --look wall=0.8191044365779321,0.8987877660289916,0.8228678313110428 "
    "--look casing=0.9113510814490193,0.8100899933414887,0.9566334705620463 "
    "--look leaf=0.16623068257162693,0.6466865933367479,0.5035124379638526 "
    "--look handle=0.41358194946669735,0.6443199345163962,0.13454840818060992 --noise depth_k=0.014569868885686631"
)


def test_a_pull_leaf_whose_closer_swings_it_shut_is_caught_from_its_doorway_face_and_passed(capsys):
    import json

    from dora_bt import cli
    from dora_bt.tree import TREES_DIR

    cli.main(["run", str(TREES_DIR / "open_and_pass.xml"), *CLOSER_PULL.split(), "--no-record", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True
    assert out["base_contact_ticks"] == 0
    assert out["peak_force_n"] <= 80.0
    assert out["door_angle_deg"] < 80.0  # let go behind the robot, it swings back
