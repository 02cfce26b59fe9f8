"""The kitchen: CabinetSpec, the counter's scene and its joints, the law for an unknown joint
(its path estimate, and a drawer opened under it in the physics), the fronts' perception,
the mission on a cabinet door, and the CLI's errors for bad cabinet input."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from dora_bt.control.articulated import AdaptiveJointController, JointConfig
from dora_bt.errors import InvalidSpec, UnknownName
from dora_bt.world import World, build_scene
from dora_bt.world.kitchen import CabinetSpec, random_kitchen


def dora(*args):
    return subprocess.run([sys.executable, "-m", "dora_bt.cli", *args], capture_output=True, text=True, timeout=300)


def one_error_line(proc) -> str:
    lines = [line for line in proc.stderr.splitlines() if line.strip() and "GLFW" not in line and "warnings.warn" not in line]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


# -- the spec ------------------------------------------------------------------------------

def test_cabinet_spec_validates():
    CabinetSpec()  # a drawer
    CabinetSpec(kind="cabinet_door", width=0.45, height=0.6, bottom=0.2, hinge="right")
    with pytest.raises(InvalidSpec, match="kind"):
        CabinetSpec(kind="fridge")
    with pytest.raises(InvalidSpec, match="width"):
        CabinetSpec(kind="cabinet_door", width=0.8, height=0.6, bottom=0.2)  # a leaf 0.3-0.6 m
    with pytest.raises(InvalidSpec, match="travel"):
        CabinetSpec(travel=0.7)
    with pytest.raises(InvalidSpec, match="handle_length"):
        CabinetSpec(width=0.3, handle_length=0.28)
    with pytest.raises(InvalidSpec, match="worktop"):
        CabinetSpec(height=0.3, bottom=0.7)
    with pytest.raises(UnknownName):
        CabinetSpec().with_overrides({"colour": "red"})
    with pytest.raises(InvalidSpec, match="hinge"):
        CabinetSpec(kind="cabinet_door", width=0.4, height=0.6, bottom=0.2, hinge="top")
    with pytest.raises(InvalidSpec, match="mount"):
        CabinetSpec(mount="ceiling")
    with pytest.raises(InvalidSpec, match="cabinet_door"):
        CabinetSpec(kind="drawer", mount="wall", bottom=1.4)
    with pytest.raises(InvalidSpec, match="over the worktop"):
        CabinetSpec(kind="cabinet_door", mount="wall", height=0.6, bottom=1.0)
    with pytest.raises(InvalidSpec, match="under the worktop"):
        CabinetSpec(kind="cabinet_door", height=0.6, bottom=0.5)
    assert CabinetSpec(kind="cabinet_door", mount="wall", height=0.6, bottom=1.4).handle_height == pytest.approx(1.46)


def test_random_kitchens_have_a_reachable_target_of_the_asked_kind():
    for seed in range(12):
        for kind in ("drawer", "cabinet_door"):
            k = random_kitchen(np.random.default_rng(seed), kind=kind)
            t = k.target_spec
            if t.mount == "wall":  # a wall cabinet's door, its handle at its bottom
                assert t.kind == "cabinet_door" and 1.4 <= t.handle_height <= 1.6
            else:
                assert t.kind == kind and 0.4 <= t.handle_height <= 0.86
            assert len(k.fronts) >= 8 and {f.kind for f in k.fronts} == {"drawer", "cabinet_door"}
            assert {f.mount for f in k.fronts} == {"base", "wall"}
    mounts = [random_kitchen(np.random.default_rng(s), kind="cabinet_door").target_spec.mount for s in range(40)]
    assert 8 <= mounts.count("wall") <= 32  # about half the cabinet-door targets hang on the wall
    wall = random_kitchen(np.random.default_rng(3), overrides={"mount": "wall", "hinge": "left"})
    assert (wall.target_spec.mount, wall.target_spec.kind, wall.target_spec.hinge) == ("wall", "cabinet_door", "left")
    k = random_kitchen(np.random.default_rng(3), overrides={"kind": "cabinet_door", "width": "0.35", "hinge": "right"})
    assert (k.target_spec.kind, k.target_spec.hinge) == ("cabinet_door", "right")
    assert k.target_spec.width == pytest.approx(0.35)


# -- the scene -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def kitchen_world():
    world = World(build_scene("kitchen", seed=4), seed=4)
    yield world
    world.close()


def test_the_kitchen_builds_and_its_joints_move(kitchen_world):
    import mujoco

    w = kitchen_world
    w.reset()
    names = w.scene.kitchen
    assert w.scene.doors, "the room keeps its door (the world's other scenes' truth stays)"
    kinds = {f.spec.kind for f in names.fronts}
    assert kinds == {"drawer", "cabinet_door"}
    drawer = next(f for f in names.fronts if f.spec.kind == "drawer")
    door = next(f for f in names.fronts if f.spec.kind == "cabinet_door")
    m, d = w.model, w.data
    # Pull each out with a steady generalised force: the drawer slides to its stop, the door turns.
    for front, force in ((drawer, 30.0), (door, 6.0)):
        dof = m.jnt_dofadr[m.joint(front.joint).id]
        for _ in range(600):  # 1.5 s
            d.qfrc_applied[dof] = force
            mujoco.mj_step(m, d)
        d.qfrc_applied[dof] = 0.0
    truth = w.truth.cabinet(drawer.index)
    assert truth.position == pytest.approx(drawer.spec.travel, abs=0.01) and truth.opened
    door_truth = w.truth.cabinet(door.index)
    assert math.radians(60) < door_truth.position <= math.radians(111)
    # The handle moved with the front, the closed pose did not.
    assert np.linalg.norm(truth.handle_point - truth.handle_point_closed) == pytest.approx(truth.position, abs=1e-3)


# -- the law's path estimate -------------------------------------------------------------------

@pytest.mark.parametrize("radius, prior", [(0.35, 0.0), (math.inf, 0.0), (0.5, -2.0), (math.inf, 1 / 0.4)])
def test_the_path_estimate_finds_the_joint_whatever_the_prior(radius, prior):
    """A hand on a circle (a door, counter-clockwise) or a line (a drawer): the curvature comes
    out of the chords, from a drawer's prior on a door and a door's (the wrong way) on a drawer."""
    c = AdaptiveJointController(JointConfig(), [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], prior)
    s = 0.0
    while s < (0.9 if math.isinf(radius) else radius * math.pi / 2):
        s += 0.0006
        p = [1.0, s, 0.0] if math.isinf(radius) else [1 - radius + radius * math.cos(s / radius),
                                                         radius * math.sin(s / radius), 0.0]
        out = c.update(p, np.zeros(3), 0.01)
    if math.isinf(radius):
        assert abs(out.kappa) < 0.01 and out.radius_est > JointConfig().prismatic_radius
    else:
        assert out.kappa == pytest.approx(1 / radius, rel=0.01)
        assert math.degrees(out.angle) == pytest.approx(90.0, abs=1.0)


def test_the_law_complies_across_its_direction():
    c = AdaptiveJointController(JointConfig(tare_samples=1), [0, 0, 0], [0, 1, 0])
    c.update([0, 0, 0], np.zeros(3), 0.01)  # tare
    for _ in range(100):
        out = c.update([0, 0, 0], np.array([10.0, 0.0, 0.0]), 0.01)
    # The environment pushes the hand along +x (across the +y opening): the hand goes with it.
    assert out.v_ref[0] > 0.01 and out.v_ref[1] > 0


# -- the drawer under the law, in the physics ----------------------------------------------------

def test_a_drawer_opens_under_the_law():
    from dora_bt.skills import ApproachPreGrasp, Grasp, MoveIn, run_skill
    from dora_bt.skills.articulated import FrontTarget, OpenFront, front_standoff_base_pose

    world = World(build_scene("kitchen", seed=3, cabinet=(("kind", "drawer"),)), seed=3)
    try:
        truth = world.truth.cabinet()
        # The target from the truth here (perception has its own test): the law knows no more.
        target = FrontTarget(p_handle_world=truth.handle_point_closed, bar_dir_world=np.cross([0, 0, 1], truth.normal),
                             n_out_world=truth.normal, kind="drawer", handle_length=truth.spec.handle_length)
        world.reset(base_pose=front_standoff_base_pose(target))
        robot = world.robot
        for skill in (ApproachPreGrasp(target, 0.15), MoveIn(target)):
            assert run_skill(robot, skill).status == "success"
        grasp = Grasp()
        assert run_skill(robot, grasp).status == "success"
        opening = OpenFront(target, grasp_width=grasp.grasp_width)
        result = run_skill(robot, opening)
        assert result.status == "success", result.message
        assert "at its stop" in result.message and opening.joint_kind == "prismatic"
        assert world.truth.cabinet().opened
        assert opening.peak_force_n < 80.0
    finally:
        world.close()


# -- perception ----------------------------------------------------------------------------------

def test_perception_measures_a_cabinet_door_and_its_hinge(kitchen_world):
    from dora_bt.behaviours.kitchen import LOOK_BASE_M, LOOK_CAMERA_OUT, LOOK_CAMERA_UP
    from dora_bt.perception.fronts import estimate_front
    from dora_bt.skills import MoveHand, run_skill
    from dora_bt.skills.articulated import look_pose

    w = kitchen_world
    w.reset()
    truth = w.truth.cabinet()
    assert truth.kind == "cabinet_door"
    n = truth.normal
    xy = truth.handle_point_closed[:2] + n[:2] * LOOK_BASE_M
    w.reset(base_pose=(xy[0], xy[1], math.atan2(-n[1], -n[0])))
    hint = truth.handle_point_closed + np.array([0.02, -0.01, 0.03])
    robot = w.robot
    T = look_pose(robot.hand_pose(), robot.rgbd().T_world_camera, hint, hint + n * LOOK_CAMERA_OUT + [0, 0, LOOK_CAMERA_UP])
    run_skill(robot, MoveHand(T, tol_m=0.01, tol_rad=0.03, timeout=6.0))
    frames = [robot.rgbd() for _ in range(3)]
    depth = np.stack([f.depth for f in frames])
    import dataclasses

    frame = dataclasses.replace(frames[-1], depth=np.where((depth > 0).all(0), depth.mean(0), 0).astype(np.float32))
    est = estimate_front(frame, hint)
    assert est is not None
    assert est.kind == "cabinet_door"
    assert np.linalg.norm(est.p_handle - truth.handle_point_closed) < 0.01
    assert np.linalg.norm((est.p_hinge - truth.hinge_point)[:2]) < 0.01
    assert est.width == pytest.approx(truth.spec.width, abs=0.015)
    np.testing.assert_allclose(est.normal, truth.normal, atol=0.02)


# -- the mission ----------------------------------------------------------------------------------

def test_the_kitchen_mission_opens_a_cabinet_door():
    """``dora-bt run --scene kitchen`` end to end: trees/open_kitchen.xml, perception to the release."""
    from dora_bt.runner import run_mission

    out = run_mission(scene="kitchen", seed=5, record=None)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["target_kind"] == "cabinet_door" and out["opened"] is True
    assert out["kind_measured"] == "cabinet_door" and out["joint_estimated"] == "revolute"
    assert out["peak_force_n"] < 80.0
    assert out["handle_error_m"] < 0.01


def test_the_kitchen_mission_opens_a_wall_cabinet_door():
    """A wall cabinet's door, its handle 1.4-1.6 m up across the worktop: the face searched
    above the worktop, the bar grasped from below (the approach pitched up), the base centred
    on the hand's quarter circle."""
    from dora_bt.runner import run_mission

    out = run_mission(scene="kitchen", seed=10, cabinet=(("mount", "wall"),), record=None)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["target_mount"] == "wall" and out["target_handle_height_m"] > 1.4
    assert out["target_kind"] == "cabinet_door" and out["opened"] is True
    assert out["kind_measured"] == "cabinet_door" and out["joint_estimated"] == "revolute"
    assert out["peak_force_n"] < 80.0
    assert out["handle_error_m"] < 0.01 and out["hinge_error_m"] < 0.02


# -- the CLI ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("args, words", [
    (["--cabinet", "kind=fridge"], ["kind", "fridge"]),
    (["--cabinet", "kind=cabinet_door", "--cabinet", "width=0.9"], ["width", "0.9"]),
    (["--cabinet", "travel=2"], ["travel"]),
    (["--cabinet", "depth=0.3"], ["depth"]),
    (["--cabinet", "travel=far"], ["travel", "far"]),
    (["--cabinet", "mount=ceiling"], ["mount", "ceiling"]),
    (["--cabinet", "mount=wall", "--cabinet", "kind=drawer"], ["kind", "wall"]),
])
def test_bad_cabinet_input_is_one_error_line(args, words):
    line = one_error_line(dora("run", "--scene", "kitchen", "--seed", "1", "--no-record", "--json", *args))
    assert line.startswith("dora-bt: error:")
    for word in words:
        assert word in line, line


def test_cabinet_input_needs_the_kitchen():
    line = one_error_line(dora("run", "--scene", "workshop", "--cabinet", "kind=drawer", "--no-record"))
    assert "--scene kitchen" in line


# -- the mixed scene: the seed picks the kind of target -------------------------------------------

def test_the_mixed_scene_draws_every_kind_and_builds_the_scene_that_has_it():
    from dora_bt.world.scenes import MIXED_KINDS, mixed_kind, resolve_scene

    kinds = {s: mixed_kind(s) for s in range(40)}
    assert set(kinds.values()) == set(MIXED_KINDS)
    assert max(list(kinds.values()).count(k) for k in MIXED_KINDS) <= 20  # no kind crowds the others out
    assert resolve_scene("random", 3) == ("random", ())  # the other scenes are themselves
    for kind in ("drawer", "cabinet_door", "lid"):
        seed = next(s for s, k in kinds.items() if k == kind)
        scene = build_scene("mixed", seed=seed)
        assert scene.name == resolve_scene("mixed", seed)[0]
        if kind == "lid":
            assert scene.name == "door-opening"
        else:
            assert scene.name == "kitchen" and scene.kitchen.target.spec.kind == kind
    with pytest.raises(UnknownName):
        resolve_scene("mixed", 1, (("kind", "drawer"),))


@pytest.mark.parametrize("kind", ["drawer", "door"])
def test_the_mixed_scene_runs_the_tree_for_its_kind(kind):
    """``dora-bt run --scene mixed --seed N`` picks the tree for the seed's kind and opens it."""
    from dora_bt.world.scenes import mixed_kind

    seed = next(s for s in range(100, 200) if mixed_kind(s) == kind)
    proc = dora("run", "--scene", "mixed", "--seed", str(seed), "--no-record", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["target_kind"] == kind and out["opened"] is True


def test_an_oblique_first_look_looks_again_square_on():
    """From a start off to the side the first look saw a wall cabinet's seams hidden behind the
    next door's edge (mixed campaign seed 202, episode 0): the front was taken for a drawer, the
    base followed the hand and the arm met the leaf, 119 N. The second look is square on to the
    face as measured; a front over the worktop opens arm only, whatever its kind."""
    from dora_bt.runner import Start, run_mission

    out = run_mission(scene="mixed", seed=4027311834, start=Start(1.6257, 0.9281, -0.0466), record=None)
    assert out["target_mount"] == "wall"
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["kind_measured"] == "cabinet_door" and out["peak_force_n"] < 80.0
