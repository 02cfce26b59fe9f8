"""Doors left ajar (``DoorSpec.initial_angle``): perception measures the open leaf against
the map (its angle, the side it opens to, its hinge), and the default tree opens it the rest
of the way. Real rendering and physics; the simulator's truth only scores."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dora_bt import perception
from dora_bt.perception.ajar import measure_ajar
from dora_bt.runner import Start, run_mission
from dora_bt.skills.door_opening import DoorTarget
from dora_bt.world import DoorSpec


def _measure(dora_world, spec: DoorSpec, seed: int, start: Start):
    world = dora_world("random", door=spec, seed=seed, start=start)
    frame = world.robot.rgbd()
    estimate = None
    for det in perception.GeometricDoorDetector().detect(frame):
        estimate = perception.estimate_door_from_detection(frame, det)
        if estimate is not None:
            break
    assert estimate is not None, "the leaf was not found"
    return world, measure_ajar(estimate, world.robot.static_map())


@pytest.mark.parametrize("angle, opens, hinge, seed, start", [
    (12.0, "pull", "left", 41, Start(distance=3.5, lateral=0.4)),
    (35.0, "pull", "right", 42, Start(distance=4.0, lateral=-0.6)),
    (55.0, "pull", "left", 43, Start(distance=3.0, lateral=0.8)),
    (15.0, "push", "right", 44, Start(distance=3.0, lateral=-0.3)),
    (40.0, "push", "left", 45, Start(distance=3.5, lateral=0.2)),
])
def test_an_open_leaf_is_measured_against_the_map(dora_world, angle, opens, hinge, seed, start):
    world, ajar = _measure(dora_world, DoorSpec(initial_angle=angle, opens=opens, hinge=hinge), seed, start)
    truth = world.truth.door()
    assert ajar is not None
    assert ajar.angle_deg == pytest.approx(angle, abs=2.0)
    assert ajar.opens == opens and ajar.door.opens == opens
    assert ajar.door.hinge_side == hinge
    assert np.linalg.norm((ajar.door.hinge_point - truth.hinge_point)[:2]) < 0.03


def test_a_closed_leaf_is_not_ajar(dora_world):
    _, ajar = _measure(dora_world, DoorSpec(), 46, Start(distance=3.0, lateral=0.3))
    assert ajar is not None and ajar.angle_deg < 2.0


def test_the_closed_target_turns_back_about_the_hinge():
    a = math.radians(30.0)
    # A leaf in the plane y = 0, hinge at x = 0, latch towards +x, opening towards -y (pull, robot at -y).
    closed = DoorTarget(p_handle_world=np.array([0.8, -0.06, 1.0]), lever_dir_world=np.array([-1.0, 0.0, 0.0]),
                        n_open_world=np.array([0.0, -1.0, 0.0]), p_hinge_world=np.array([0.0, 0.0, 1.0]), opens="pull")
    # Open by 30 deg: about z by -30 deg takes +x towards -y.
    c, s = math.cos(-a), math.sin(-a)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = R
    opened = DoorTarget(**{**closed.moved(T).__dict__, "initial_angle": a})
    back = opened.closed()
    np.testing.assert_allclose(back.p_handle_world, closed.p_handle_world, atol=1e-9)
    np.testing.assert_allclose(back.n_open_world, closed.n_open_world, atol=1e-9)
    assert back.initial_angle == 0.0 and closed.closed() is closed


@pytest.mark.parametrize("angle, opens", [(25.0, "pull"), (20.0, "push")])
def test_the_default_tree_opens_a_door_ajar_the_rest_of_the_way(angle, opens):
    out = run_mission(None, door=DoorSpec(initial_angle=angle, opens=opens))
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["max_door_angle_deg"] >= 90.0
    assert (out["peak_force_n"] or 0.0) <= 88.0


def test_a_closed_leaf_seen_through_turned_odometry_is_not_ajar(dora_world):
    """Wheel slip turns the robot's frame: a closed leaf then looks turned from the map's
    wall too, but not about a hinge in it. measure_ajar leaves its side unknown."""
    import dataclasses

    world, ajar = _measure(dora_world, DoorSpec(), 47, Start(distance=3.0, lateral=-0.4))
    door = ajar.door
    yaw = math.radians(6.0)
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    o = door.camera_position
    turn = lambda p: o + R @ (np.asarray(p) - o)  # noqa: E731  (about the camera, as odometry drifts)
    drifted = dataclasses.replace(door, center=turn(door.center), normal=R @ door.normal,
                                  edges=np.array([turn(e) for e in door.edges]), hinge_point=turn(door.hinge_point))
    seen = measure_ajar(drifted, world.robot.static_map())
    assert seen.angle_deg == pytest.approx(6.0, abs=3.0)  # a closed leaf reads 0-2 deg from its wall
    assert seen.opens is None  # its hinge or its free edge stays off / on the wall: no side


def test_a_closed_leaf_is_measured_against_the_wall_the_laser_sees_in_the_same_frame(dora_world):
    """Odometry turned about the hinge itself (6 deg; wheel slip on the drive up): the hinge
    stays on the map's wall and the free edge stands 9 cm off it, so against the map the
    closed leaf reads ajar and is opened to 84 deg (wheel-slip episodes 81 and 153 of a fault
    campaign, 89.8 and 87.6 deg by the truth). The laser's returns, taken in the same drifted
    frame, show the wall turned with it: the leaf lies in it."""
    import dataclasses

    from dora_bt.perception.ajar import AJAR_DEG

    world, ajar = _measure(dora_world, DoorSpec(), 47, Start(distance=2.5, lateral=-0.4))
    door = ajar.door
    assert ajar.angle_deg < AJAR_DEG
    yaw = math.radians(6.0)
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    o = np.asarray(door.edges[door.hinge_index], dtype=float)
    turn = lambda p: o + R @ (np.asarray(p) - o)  # noqa: E731
    drifted = dataclasses.replace(door, center=turn(door.center), normal=R @ door.normal,
                                  edges=np.array([turn(e) for e in door.edges]), hinge_point=turn(door.hinge_point),
                                  camera_position=turn(door.camera_position))
    scan = world.robot.scan().points_world()
    scan = np.array([turn([x, y, 0.0])[:2] for x, y in scan])
    grid = world.robot.static_map()
    assert measure_ajar(drifted, grid).angle_deg == pytest.approx(6.0, abs=2.0)  # the map's wall: "ajar"
    assert measure_ajar(drifted, grid, scan_xy=scan).angle_deg < AJAR_DEG


# --- A push door too far open to grasp: pushed open by its leaf (PushLeaf) ----------------

from dora_bt.behaviours.perception import DetectHandle, ajar_plan  # noqa: E402
from dora_bt.skills.target import BASE_HALF_LENGTH, BASE_HALF_WIDTH, leaf_push_base_pose, standoff_base_pose  # noqa: E402


@pytest.mark.parametrize("angle, opens, push_leaf, expected", [
    (30.0, "push", True, "handle"),
    (50.0, "push", True, "leaf"),
    (50.0, "push", False, "refuse"),  # open_and_pass.xml keeps the refusal
    (85.0, "push", True, "leaf"),  # short of the 89 deg DoorwayClear takes for open
    (89.0, "push", True, "refuse"),
    (60.0, "pull", True, "handle"),
    (80.0, "pull", True, "refuse"),  # a pull door is never pushed
])
def test_which_way_a_door_ajar_is_opened(angle, opens, push_leaf, expected):
    by, why = ajar_plan(angle, opens, push_leaf, DetectHandle.AJAR_MAX_DEG, DetectHandle.LEAF_MAX_DEG)
    assert by == expected
    assert (why.startswith(f"door ajar: its leaf stands {angle:.0f} deg open ({opens})")) == (expected == "refuse")


def _leaf_target(angle_deg: float, width: float = 0.9) -> DoorTarget:
    """A push door in the plane y = 0, hinge at x = 0, opening towards +y (the robot at
    -y), its leaf ``angle_deg`` open; the contact 0.07 m from the free edge."""
    a = math.radians(angle_deg)
    u, d = np.array([math.cos(a), math.sin(a), 0.0]), np.array([-math.sin(a), math.cos(a), 0.0])
    r = width - 0.07
    return DoorTarget(p_handle_world=np.array([0.0, 0.0, 0.8]) + r * u - 0.04 * d, lever_dir_world=-u,
                      n_open_world=d, p_hinge_world=np.array([0.0, 0.0, 0.8]), opens="push",
                      initial_angle=a, by="leaf")


@pytest.mark.parametrize("angle", [42.0, 50.0, 60.0, 75.0])
@pytest.mark.parametrize("width", [0.7, 0.9, 1.2])
def test_the_leaf_push_stand_off_clears_the_leaf_and_parks_out_of_the_doorway(angle, width):
    target = _leaf_target(angle, width)
    x, y, yaw = leaf_push_base_pose(target)
    assert yaw == pytest.approx(math.pi / 2)  # straight through the doorway
    assert x == pytest.approx(width / 2, abs=0.005)  # in its middle
    # the front corner on the hinge side stays 0.08 m on the doorway's side of the leaf
    a = math.radians(angle)
    cx, cy = x - BASE_HALF_WIDTH, y + BASE_HALF_LENGTH
    assert cx * math.sin(a) - cy * math.cos(a) >= 0.08 - 1e-9
    # the planner's goal: in front of the doorway, 0.72 m from the closed leaf's face
    px, py, pyaw = standoff_base_pose(target)
    assert px == pytest.approx(x) and pyaw == pytest.approx(yaw)
    assert py <= -0.72 + 0.04 + 1e-6 and py <= y


def test_a_leaf_target_moves_and_closes_with_its_way():
    target = _leaf_target(50.0)
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.0]
    assert target.moved(T).by == "leaf" and target.closed().by == "leaf"
    with pytest.raises(Exception):
        DoorTarget(**{**target.__dict__, "opens": "pull"})  # a pull door is never pushed


@pytest.mark.parametrize("angle, hinge", [(50.0, "left"), (57.0, "right")])
def test_a_push_door_too_open_to_grasp_is_pushed_open_by_its_leaf(angle, hinge):
    out = run_mission(None, door=DoorSpec(initial_angle=angle, opens="push", hinge=hinge))
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["max_door_angle_deg"] >= 90.0
    assert out["peak_force_n"] is not None and out["peak_force_n"] <= 80.0


def test_a_leaf_that_does_not_give_stops_the_push_safely():
    """A block behind the leaf: the push force is held under the limit, then it fails
    naming the blocked door (or the force limit), the peak within 88 N."""
    from dora_bt.world.faults import parse_fault

    out = run_mission(None, door=DoorSpec(initial_angle=50.0, opens="push"),
                      faults=(parse_fault("blocked_door:angle=65,stiffness=5000"),))
    assert out["status"] == "FAILURE"
    assert "PushLeaf" in out["reason"] and ("door blocked" in out["reason"] or "force limit" in out["reason"]), out["reason"]
    assert out["max_door_angle_deg"] < 80.0
    assert (out["peak_force_n"] or 0.0) <= 88.0


# Views of ajar campaigns in which the leaf was never found, or read the wrong way; the robot's
# pose is where it stood, from the campaign's recorded frames.
@pytest.mark.parametrize("spec, seed, start, angle, opens", [
    # a pull door 12 deg ajar: most of the leaf within the wall's band, the rest too narrow for a
    # plane of its own (seed 313, episode 4)
    (DoorSpec(width=0.854, opens="pull", hinge="right", initial_angle=12.4), 1161453773,
     Start(distance=4.577, lateral=1.797, heading=-0.355), 12.4, "pull"),
    # a narrow push door 14 deg ajar: the jamb hides its hinge side, 0.61 m of it in view
    # (seed 311, episode 13)
    (DoorSpec(width=0.705, opens="push", hinge="left", initial_angle=14.0, closer=0.0), 2467127538,
     Start(distance=2.75, lateral=1.578, heading=-0.468), 14.0, "push"),
])
def test_a_leaf_turned_a_little_from_its_wall_is_found(dora_world, spec, seed, start, angle, opens):
    world = dora_world("random", door=spec, seed=seed, start=start)
    frame = world.robot.rgbd()
    # without the pass for a leaf turned out of its wall, and the narrower width allowed there,
    # the view shows no door
    assert not perception.GeometricDoorDetector(turned_deg=(90.0, 90.0), turned_min_width=0.6).detect(frame)
    found = perception.GeometricDoorDetector().detect(frame)
    assert found, "the leaf was not found"
    estimate = perception.estimate_door_from_detection(frame, found[0])
    ajar = measure_ajar(estimate, world.robot.static_map())
    assert ajar.opens == opens
    assert ajar.angle_deg == pytest.approx(angle, abs=3.0)


def test_a_leaf_turned_far_from_its_wall_is_ajar_though_its_hinge_edge_reads_off_the_wall(dora_world):
    """A pull door 58 deg ajar, seen from the stand-off: its hinge edge read 0.15 m off the wall's
    line, the margin that tells a door ajar from drifted odometry, and it was taken for a closed
    push door and pushed shut (seed 311, episode 5). Drift does not turn a leaf by 58 deg."""
    world = dora_world("random", door=DoorSpec(width=1.12, opens="pull", hinge="left", initial_angle=57.8, closer=0.0),
                       seed=2059118256, start=Start(distance=1.817, lateral=2.359, heading=-0.995))
    frame = world.robot.rgbd()
    estimate = perception.estimate_door_from_detection(frame, perception.GeometricDoorDetector().detect(frame)[0])
    ajar = measure_ajar(estimate, world.robot.static_map(), scan_xy=world.robot.scan().points_world())
    assert abs(ajar.hinge_offset) > 0.15  # what the old margin refused
    assert ajar.opens == "pull" and ajar.door.hinge_side == "left"
    assert ajar.angle_deg == pytest.approx(57.8, abs=3.0)


# A push door 36 deg ajar, missed at its handle and pushed by its leaf (seed 317, episode 21): the
# give test on the free leaf, its lever pressed to the stop, loaded the hand 69 -> 90 N; driving in,
# the base met the wall beside the narrow doorway, and the arm reaching for the leaf pressed on the
# other side (100 ticks of contact). Now the lever of a door ajar is pressed a little and its give
# not tested, the base keeps off what its laser sees, and the arm off the doorway's walls.
PUSHED_BY_ITS_LEAF = (
    "--seed 2092501333 --start=3.4573650811011793,-1.7782750653370565,-0.5165741174312437 --door "
    "width=0.7478635724448992 --door height=1.988355532451556 --door thickness=0.038586259848210874 --door "
    "mass=6.316673704395695 --door hinge=right --door opens=push --door handle_height=1.134697725569242 --door "
    "handle_length=0.10711116318408638 --door damping=37.900972677288124 --door friction=4.589670671686856 --door "
    "closer=5.029355277056081 --door latch=true --door release_angle=0.2697340216939856 --door "
    "lever_stiffness=2.3174383707050317 --door initial_angle=36.165797286932836 --look "
    "wall=0.7944284427861092,0.7801311450964028,0.7225346664904634 --look "
    "casing=0.3300498188656866,0.6789758011923415,0.6345452815926134 --look "
    "leaf=0.8452558444207755,0.7721302874597009,0.5335573237814055 --look "
    "handle=0.4618939921837618,0.7106516024102022,0.14328770881284741 --noise depth_k=0.01360935256252042"
)


def test_a_push_door_ajar_opens_without_the_base_or_the_arm_touching_the_doorway(capsys):
    import json

    from dora_bt import cli
    from dora_bt.skills.unlatching import Unlatch

    assert Unlatch.AJAR_UNLATCHED < math.radians(10.0)  # the ajar campaign's least angle
    cli.main(["run", "--scene", "random", *PUSHED_BY_ITS_LEAF.split(), "--no-record", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "SUCCESS" and out["door_opened"], out["reason"]
    assert out["base_contact_ticks"] == 0
    assert out["peak_force_n"] <= 88.0


@pytest.mark.parametrize("angle, lo, hi", [(0.0, 0.0, 0.05), (30.0, 0.0, 0.25), (60.0, 0.3, 0.6)])
def test_how_much_of_a_doorway_is_seen_through(dora_world, angle, lo, hi):
    """A push leaf turned open by a covers cos(a) of its doorway seen square on: none of a
    closed doorway is seen through, about half at 60 deg (DoorwayClear asks 90 %)."""
    from dora_bt.perception.ajar import doorway_seen_through

    world = dora_world("random", door=DoorSpec(initial_angle=angle, opens="push", closer=0.0), seed=48,
                       start=Start(distance=2.5))
    truth = world.truth.door()  # the doorway's place (the closed leaf's centre), for the test's set-up only
    view = doorway_seen_through(world.robot.rgbd(), truth.center, truth.normal, truth.width, truth.height)
    assert view.seen > 0.6  # the rest above or below the field of view
    assert lo <= view.clear <= hi, view


@pytest.mark.parametrize("angle, hinge, seed, lateral", [(70.0, "right", 51, 0.1), (78.0, "left", 52, -0.2),
                                                         (45.0, "left", 53, 0.3), (0.0, "right", 54, 0.0)])
def test_a_push_leaf_seen_edge_on_is_found_about_the_hinge_measured_before(dora_world, angle, hinge, seed, lateral):
    """From the stand-off, a push door's leaf 70-80 deg open is seen nearly edge on: no handle, and
    the detector's plane there read as a pull door hinged on the wrong side (ajar seed 323, episode 11: the opening stopped at the arm's reach
    at 78 deg, and the leaf attempt found nothing to push). About the hinge measured before, its
    depth points give its angle; a closed leaf reads less than the 10 deg DetectHandle pushes
    from. The prior here is the
    truth's closed door, its hinge moved 2 cm along the wall, as a measurement would have it."""
    from dora_bt.perception.ajar import leaf_about_hinge

    import mujoco

    world = dora_world("random", door=DoorSpec(opens="push", hinge=hinge, initial_angle=min(angle, 60.0), closer=0.0),
                       seed=seed, start=Start(distance=2.5, lateral=lateral))
    # DoorSpec takes a door up to 60 deg ajar; one pushed further (as a stopped opening leaves it)
    # is turned there in the simulator.
    hinge_joint = world.model.joint(world.scene.door.hinge_joint).id
    world.data.qpos[world.model.jnt_qposadr[hinge_joint]] = math.radians(angle)
    mujoco.mj_forward(world.model, world.data)
    truth = world.truth.door()
    assert math.degrees(truth.angle) == pytest.approx(angle, abs=0.1)
    frame = world.robot.rgbd()
    normal = np.asarray(truth.normal, dtype=float)
    latch = truth.handle_point_closed - truth.hinge_point
    latch = latch - (latch @ normal) * normal
    latch[2] = 0.0
    latch /= np.linalg.norm(latch)
    hinge_point = truth.hinge_point + 0.02 * latch
    radius = float(np.linalg.norm((truth.handle_point_closed - truth.hinge_point)[:2])) + 0.12
    # The truth's hinge point lies on the axis, and the axis on the push side's face of the leaf.
    found = leaf_about_hinge(frame, hinge_point, latch, normal, radius, face_offset=world.scene.door.spec.thickness)
    if angle == 0.0:
        assert found is None or found.angle_deg < DetectHandle.LAST_LEAF_MIN_DEG
    else:
        assert found is not None
        assert found.angle_deg == pytest.approx(angle, abs=2.0)


# A narrow push door 47 deg ajar whose hinge's friction holds the leaf (6.7 N m, a 57 kg leaf),
# pushed by its leaf (ajar campaign seed 331, episode 36): the impact reflex took the hand 4 mm
# off the leaf on every touch, it touched again 18-20 N harder in a tick, and so every 0.4 s; the
# push failed 'door blocked' at 48 deg with 42 N. Held at the hand instead, the push breaks the
# friction and the leaf opens.
HELD_BY_ITS_FRICTION = (
    "--seed 1265979201 --start=3.116596117003753,-0.42978660810737246,-0.6659109219202244 --door "
    "width=0.748440061028151 --door height=1.958291493258761 --door thickness=0.05335861308773837 --door "
    "mass=57.21432579305687 --door hinge=right --door opens=push --door handle_height=1.0689603610439624 --door "
    "handle_length=0.16828246460944088 --door damping=15.399576172871466 --door friction=6.734656583485692 --door "
    "closer=3.6181014222097803 --door latch=true --door release_angle=0.22905491951886386 --door "
    "lever_stiffness=3.791570630837116 --door initial_angle=46.625634822104466 --look "
    "wall=0.8171212167977414,0.8586847189898719,0.7307344478476362 --look "
    "casing=0.8887630852305408,0.300853430794576,0.6346988418357331 --look "
    "leaf=0.7109271696619553,0.7510858457601632,0.6328378190266796 --look "
    "handle=0.3176796071617225,0.6586149197584314,0.14606821281006185 --noise depth_k=0.01130766210322915"
)


def test_a_leaf_its_hinge_holds_is_pushed_past_its_friction(capsys):
    import json

    from dora_bt import cli

    cli.main(["run", "--scene", "random", *HELD_BY_ITS_FRICTION.split(), "--no-record", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "SUCCESS" and out["door_opened"], out["reason"]
    assert out["base_contact_ticks"] == 0
    assert out["peak_force_n"] <= 88.0


@pytest.mark.parametrize("angle, expected", [(84.0, "FAILURE"), (95.0, "SUCCESS")])
def test_a_push_leaf_stands_open_by_its_angle_about_the_hinge(dora_world, run_node, angle, expected):
    """DoorwayClear reads a push door's leaf about the hinge measured before, not only by how much
    of the doorway it sees through: from this view all of it is seen through at 84 deg. The door is
    measured closed with its handle (DetectHandle), then its leaf turned in the simulator."""
    import mujoco

    world = dora_world("random", door=DoorSpec(opens="push", hinge="right", closer=0.0), seed=58,
                       start=Start(distance=2.5, lateral=0.4))
    measured = run_node("DetectHandle", {"frames": 3, "door": perception.estimate_door(world.robot.rgbd())},
                        world=world, time_limit=2.0)
    assert measured.status == "SUCCESS", measured.outcome["reason"]
    hinge_joint = world.model.joint(world.scene.door.hinge_joint).id
    world.data.eq_active[world.model.equality(world.scene.door.latch_equality).id] = 0
    world.data.qpos[world.model.jnt_qposadr[hinge_joint]] = math.radians(angle)
    mujoco.mj_forward(world.model, world.data)
    result = run_node("DoorwayClear", {"door": measured.outputs["measured"]}, world=world, time_limit=1.0)
    assert result.status == expected, result.outcome["reason"]


def test_a_grasp_that_slips_off_a_door_already_open_ends_the_opening_as_done():
    """A door ajar is opened 5 deg further than a closed one, and a grasp may slip on the way: past
    the door's own 90 deg by the law's estimate that is no failed opening (the regrasp failed on the
    open door before). Here the bar's friction goes at 85 deg of a pull door left 30 deg ajar."""
    from dora_bt.world.faults import parse_fault

    out = run_mission(None, door=DoorSpec(initial_angle=30.0),
                      faults=(parse_fault("grasp_slip:angle=85,friction=0,duration=600"),))
    assert out["status"] == "SUCCESS" and out["door_opened"], out["reason"]
    assert out["max_door_angle_deg"] >= 90.0
