"""The simulated world on real physics: scenes, arm, IK, base, camera, F/T, latch."""

import math

import numpy as np
import pytest

from dora_bt.errors import DoraError, InvalidSpec, UnknownName
from dora_bt.navigation import PathFollower, plan_path
from dora_bt.world import SCENES, DoorSpec, SensorNoise, World, build_scene
from dora_bt.world.robot import BASE_LENGTH, BASE_WIDTH


@pytest.fixture(scope="module")
def world():
    w = World(build_scene("workshop"), noise=SensorNoise.off())
    yield w
    w.close()


@pytest.fixture(autouse=True)
def _reset(request):
    if "world" in request.fixturenames:
        request.getfixturevalue("world").reset()


@pytest.mark.parametrize("name", SCENES)
def test_every_scene_compiles_and_steps(name):
    w = World(build_scene(name, seed=7))
    w.step(0.3)
    assert np.all(np.isfinite(w.data.qpos))
    assert w.time == pytest.approx(0.3, abs=1e-9)


def test_arm_holds_home_pose_for_two_seconds(world):
    p0 = world.robot.hand_pose()[:3, 3].copy()
    flange = world.data.body("ur_tool0").xpos.copy()
    world.step(2.0)
    assert np.linalg.norm(world.data.body("ur_tool0").xpos - flange) < 1e-3
    assert np.linalg.norm(world.robot.hand_pose()[:3, 3] - p0) < 1e-3


def test_ik_reaches_a_reachable_pose(world):
    T = world.robot.hand_pose()
    target = T.copy()
    target[:3, 3] += (0.15, 0.10, -0.20)  # world frame: sideways, forward, down
    c, s = np.cos(0.3), np.sin(0.3)
    target[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])  # roll about the approach axis
    world.robot.command_hand(target)
    world.step(3.0)
    reached = world.robot.hand_pose()
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 2e-3
    cos_angle = (np.trace(reached[:3, :3].T @ target[:3, :3]) - 1) / 2
    assert np.rad2deg(np.arccos(np.clip(cos_angle, -1, 1))) < 1.0


def test_a_protective_stop_brakes_the_base_harder_than_its_ramp():
    from dora_bt.world.motion import BaseController
    from dora_bt.world.robot import MAX_BASE_ACCEL, MAX_BASE_BRAKE

    def time_to_rest(brake: bool) -> float:
        base = BaseController()
        base.command(0.3, 0.0)
        while base.v < 0.3:
            base.update(0.0, 0.002)
        base.halt(brake=brake)
        t = 0.0
        while base.v > 0.0:
            base.update(0.0, 0.002)
            t += 0.002
        return t

    assert time_to_rest(False) == pytest.approx(0.3 / MAX_BASE_ACCEL, abs=0.003)
    assert time_to_rest(True) == pytest.approx(0.3 / MAX_BASE_BRAKE, abs=0.003)
    assert MAX_BASE_BRAKE > MAX_BASE_ACCEL


def test_a_base_parked_near_a_wall_plans_its_way_out(world):
    """The start may be as close to an obstacle as the base's turning radius: the path leaves
    through cells with that clearance (before, a start under 0.51 m never planned though the
    planner asked 0.43 m); under it the start is refused by name."""
    from dora_bt.navigation import PlanningError, clearance_map

    robot = world.robot
    grid = robot.static_map()
    clear = clearance_map(grid)
    radius = robot.dims.base_radius
    goal = np.array([0.0, 2.0])
    for x in np.arange(-3.6, -3.3, 0.01):  # towards the workshop's west wall (x = -4)
        c = clear[grid.cell_of((x, 0.0))]
        if c < radius:
            with pytest.raises(PlanningError, match="start"):
                plan_path(grid, (x, 0.0), goal, radius + 0.05, start_radius=radius)
        else:
            path = plan_path(grid, (x, 0.0), goal, radius + 0.05, start_radius=radius)
            np.testing.assert_allclose(path[-1], goal)


def test_base_drives_to_a_goal_three_metres_away(world):
    robot = world.robot
    start = robot.odometry()
    goal = np.array([start.x + 2.4, start.y - 1.8])  # 3 m away, behind and to the side
    path = plan_path(robot.static_map(), start.xy, goal, robot.dims.base_radius + 0.05)
    follower = PathFollower(path, goal_yaw=0.0)
    worst_slip = 0.0
    for _ in range(600):
        v, omega, done = follower.command(robot.odometry())
        if done:
            break
        robot.command_base(v, omega)
        robot.step(0.05)
        worst_slip = max(worst_slip, abs(robot.odometry().v_lateral))
    odom = robot.odometry()
    assert done
    assert np.linalg.norm(odom.xy - goal) < 0.05
    assert abs(np.rad2deg(odom.yaw)) < 3.0
    assert worst_slip <= 0.01


def test_world_point_projects_to_the_right_pixel_and_depth(world):
    frame = world.robot.rgbd()
    truth = world.truth.door()
    T_cam_world = np.linalg.inv(frame.T_world_camera)
    # The leaf's two vertical edges at the camera's height, on the robot-side face.
    h_cam = frame.T_world_camera[2, 3]
    uv = [frame.intrinsics.project(T_cam_world[:3, :3] @ (e[0], e[1], h_cam) + T_cam_world[:3, 3]) for e in truth.edges]
    (u_left, v), (u_right, _) = sorted(uv, key=lambda p: p[0])
    cols = np.nonzero(_leaf_mask(frame.rgb)[int(round(v))])[0]
    # Pixel k covers [k - 0.5, k + 0.5]: the leaf's outer pixel boundaries are its edges.
    assert abs((cols.min() - 0.5) - u_left) <= 1.0
    assert abs((cols.max() + 0.5) - u_right) <= 1.0
    # Depth at the leaf centre's pixel equals the optical-axis distance of the leaf face.
    p = T_cam_world[:3, :3] @ truth.center + T_cam_world[:3, 3]
    u, v = frame.intrinsics.project(p)
    z = frame.depth[int(round(v)), int(round(u))]
    assert abs(z - p[2]) < 1e-3


def _leaf_mask(rgb):
    # The workshop's leaf is brown: red clearly above blue.
    r, b = rgb[..., 0].astype(int), rgb[..., 2].astype(int)
    return (r - b) > 40


def test_ft_sensor_reads_the_gripper_weight(world):
    world.step(0.5)
    wrench = world.robot.wrench()
    m = world.model.body_subtreemass[world.model.body("gripper").id]
    weight = m * 9.81
    assert np.linalg.norm(wrench.force) == pytest.approx(weight, rel=0.02)
    # Convention: the environment's load on the hand, so gravity reads downwards.
    np.testing.assert_allclose(wrench.force_world / weight, [0, 0, -1], atol=0.02)


def test_noise_is_on_by_default_and_switchable():
    w = World(build_scene("workshop"), seed=3)
    a, b = w.robot.wrench().force, w.robot.wrench().force
    assert np.linalg.norm(a - b) > 0.05
    frame = w.robot.rgbd()
    assert (frame.depth == 0).mean() > 0.0005  # dropouts at depth edges
    _, true_depth = w.render_camera()
    valid = (frame.depth > 0) & (true_depth > 2.0) & (true_depth < 2.5)
    err = (frame.depth - true_depth)[valid]
    assert 0.5 * 0.01 * 2.25**2 < err.std() < 2 * 0.01 * 2.25**2  # sigma = 0.01 z^2


def _lever_body_force(world, force_world):
    lever = world.model.body(world.scene.door.lever_body).id
    world.data.xfrc_applied[lever, :3] = force_world


def test_latched_door_holds_a_50N_pull_and_swings_once_unlatched():
    w = World(build_scene("workshop"), noise=SensorNoise.off())
    truth = w.truth.door()
    _lever_body_force(w, 50.0 * truth.normal)  # pull the handle towards the opening side
    w.step(1.0)
    assert abs(np.rad2deg(w.truth.door().angle)) < 0.5
    assert w.truth.door().latch_engaged
    # Press the lever past its release angle: a torque about its joint.
    lever_dof = w.model.jnt_dofadr[w.model.joint(w.scene.door.lever_joint).id]
    w.data.qfrc_applied[lever_dof] = 2.0
    w.step(1.0)
    assert w.truth.door().lever_angle > w.scene.door.spec.release_angle
    assert not w.truth.door().latch_engaged
    assert np.rad2deg(w.truth.door().angle) > 5.0


@pytest.mark.parametrize("stiffness", [0.2, 0.5, 5.0])
def test_a_lever_rests_level_on_its_spring_whatever_its_stiffness(stiffness):
    """The return spring carries the lever's weight: a soft one (0.2 N m/rad, the bottom
    of DoorSpec's range) let the bars hang 25 deg, past many doors' release angle, and
    the door stood unlatched before the robot touched it."""
    door = DoorSpec(lever_stiffness=stiffness, release_angle=0.1, handle_length=0.18)
    w = World(build_scene("workshop", door=door), noise=SensorNoise.off())
    w.step(2.0)
    assert np.rad2deg(w.truth.door().lever_angle) < 1.0
    assert w.truth.door().latch_engaged
    # and it still turns with the stiffness it has: a 2 N m press takes it past release
    lever_dof = w.model.jnt_dofadr[w.model.joint(w.scene.door.lever_joint).id]
    w.data.qfrc_applied[lever_dof] = 2.0 + 0.3 * stiffness
    w.step(1.0)
    assert not w.truth.door().latch_engaged


def test_a_latch_that_snaps_back_catches_the_leaf_where_it_stands():
    """A lever let go while the leaf has given a few mm: the bolt catches the leaf there (the
    strike's play), it does not pull it shut in one step; and a checkpoint keeps where."""
    w = World(build_scene("workshop"), noise=SensorNoise.off())
    hinge_dof = w.model.jnt_dofadr[w.model.joint(w.scene.door.hinge_joint).id]
    lever_dof = w.model.jnt_dofadr[w.model.joint(w.scene.door.lever_joint).id]
    w.data.qfrc_applied[lever_dof] = 2.0  # pressed past the release angle
    w.step(0.5)
    assert not w.truth.door().latch_engaged
    # The leaf has given 0.3 deg (5 mm at the latch edge) and stands there.
    w.data.qpos[w.model.jnt_qposadr[w.model.joint(w.scene.door.hinge_joint).id]] = np.deg2rad(0.3)
    w.data.qvel[hinge_dof] = 0.0
    w.data.qfrc_applied[lever_dof] = 0.0  # let go of the lever: it springs back up
    angle = w.truth.door().angle
    saved = None
    for _ in range(200):
        w.step(0.005)
        if saved is None and w.truth.door().latch_engaged:
            saved = w.save_state()
        # What the hinge's constraint does to the leaf stays a catch, not a slam.
        assert abs(w.data.qfrc_constraint[hinge_dof]) < 20.0
    assert w.truth.door().latch_engaged
    assert np.rad2deg(w.truth.door().angle) == pytest.approx(np.rad2deg(angle), abs=0.2)
    caught = w.model.eq_data[w.model.equality(w.scene.door.latch_equality).id, 0]
    w.reset()
    assert w.model.eq_data[w.model.equality(w.scene.door.latch_equality).id, 0] == 0.0
    w.restore_state(saved)
    assert w.model.eq_data[w.model.equality(w.scene.door.latch_equality).id, 0] == caught > 0.0


@pytest.mark.parametrize(
    "field,value", [("width", 1.5), ("height", 1.0), ("hinge", "up"), ("opens", "slide"), ("handle_height", 2.0)]
)
def test_invalid_door_spec_names_the_field(field, value):
    with pytest.raises(InvalidSpec, match=field):
        DoorSpec(**{field: value})


def test_door_overrides_parse_and_reject_unknown_fields():
    spec = DoorSpec().with_overrides({"width": "1.0", "hinge": "right", "latch": "false"})
    assert (spec.width, spec.hinge, spec.latch) == (1.0, "right", False)
    with pytest.raises(UnknownName, match="colour"):
        DoorSpec().with_overrides({"colour": "red"})
    with pytest.raises(InvalidSpec, match="width"):
        DoorSpec().with_overrides({"width": "wide"})


@pytest.mark.parametrize("hinge,opens", [("left", "pull"), ("right", "push")])
def test_hinge_side_and_opening_direction(hinge, opens):
    """A door opens towards its normal, with its hinge where DoorSpec says."""
    w = World(build_scene("workshop", door=DoorSpec(hinge=hinge, opens=opens, latch=False)), noise=SensorNoise.off())
    t0 = w.truth.door()
    hinge_dof = w.model.jnt_dofadr[w.model.joint(w.scene.door.hinge_joint).id]
    w.data.qfrc_applied[hinge_dof] = 10.0
    w.step(0.5)
    t1 = w.truth.door()
    assert t1.angle > 0.1
    # The latch edge moved towards the normal; the hinge point stayed.
    free_edge = t0.edges[1]
    leaf = w.model.geom(f"{w.scene.door.prefix}leaf").id
    moved = w.data.geom_xpos[leaf] - t0.center
    assert np.dot(moved, t0.normal) > 0.05
    # Seen from the opening side (looking along -normal), "left" is +x of that view.
    view_left = np.cross(np.array([0.0, 0, 1]), -t0.normal)
    side = np.dot(t0.hinge_point - free_edge, view_left)
    assert (side > 0) == (hinge == "left")


def test_gripper_squeezes_with_the_commanded_force():
    """Grasp the lever bar (the skills' approach from their stand-off): the pads' normal
    forces are the commanded grip force."""
    import mujoco

    from dora_bt.skills.door_opening import ApproachPreGrasp, DoorTarget, MoveIn, run_skill, standoff_base_pose

    w = World(build_scene("workshop"), noise=SensorNoise.off())
    t = w.truth.door()
    target = DoorTarget(t.handle_point, t.lever_direction, t.normal, t.hinge_point, t.opens)
    w.reset(base_pose=standoff_base_pose(target))
    for skill in (ApproachPreGrasp(target), MoveIn(target)):
        assert run_skill(w.robot, skill).status == "success"
    pads = {w.model.geom("finger_l_pad").id, w.model.geom("finger_r_pad").id}
    for force in (20.0, 40.0):
        w.robot.command_gripper(0.0, force=force)
        w.step(1.0)
        normal = {}
        for k in range(w.data.ncon):
            c = w.data.contact[k]
            pad = c.geom1 if c.geom1 in pads else c.geom2 if c.geom2 in pads else None
            if pad is not None:
                f = np.zeros(6)
                mujoco.mj_contactForce(w.model, w.data, k, f)
                normal[pad] = normal.get(pad, 0.0) + f[0]
        assert set(normal) == pads  # both pads on the bar
        for value in normal.values():
            assert value == pytest.approx(force, rel=0.1)
    with pytest.raises(DoraError):
        w.robot.command_gripper(0.0, force=100.0)


def test_whole_body_ik_moves_the_base_along_its_heading_only(world):
    """A hand target 0.8 m beyond the arm's reach is reached by moving the base too,
    which never slips sideways (the no-sideways equality in the IK)."""
    T = world.robot.hand_pose()
    target = T.copy()
    target[:3, 3] += 0.8 * T[:3, 2] + np.array([0.0, 0.0, -0.1])  # along the approach axis, lower
    start = world.robot.odometry()
    world.robot.command_hand(target, whole_body=True)
    worst_slip = 0.0
    for _ in range(120):
        world.step(0.05)
        worst_slip = max(worst_slip, abs(world.robot.odometry().v_lateral))
    reached = world.robot.hand_pose()
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 5e-3
    assert np.linalg.norm(world.robot.odometry().xy - start.xy) > 0.3  # the base did move
    assert worst_slip <= 0.01


def test_a_saved_state_replays_exactly():
    w = World(build_scene("workshop"), seed=5)
    w.reset()
    w.robot.command_base(0.4, 0.3)
    w.robot.command_gripper(0.02, force=15.0)
    w.step(1.0)
    state = w.save_state()
    w.step(1.5)
    after = (w.data.qpos.copy(), w.robot.wrench().force.copy(), w.time)
    w.robot.command_base(-0.5, 0.0)  # a different future, then back to the checkpoint
    w.step(0.5)
    w.restore_state(state)
    assert w.time == pytest.approx(state.time)
    w.step(1.5)
    np.testing.assert_array_equal(w.data.qpos, after[0])
    np.testing.assert_array_equal(w.robot.wrench().force, after[1])  # the noise generator came back too
    w.close()


def test_one_render_pass_gives_what_two_passes_give():
    """render_camera draws RGB and reads depth from the same render when every geom is
    opaque: the pixels must be those of the Renderer's own RGB and depth passes."""
    w = World(build_scene("random", seed=3), noise=SensorNoise.off())
    for turn in (0.0, 0.6, 1.2):
        w.data.qpos[w._base_qpos[2]] += turn
        w.step(0.01)
        one = w.render_camera()
        assert w._one_pass
        w._one_pass = False
        two = w.render_camera()
        w._one_pass = None
        np.testing.assert_array_equal(one[0], two[0])
        np.testing.assert_array_equal(one[1], two[1])
    w.close()


def test_ik_solves_the_qp_mink_solves():
    """ArmIK.solve poses the QP on the moving dofs only and calls daqp itself: the same
    joint velocities as mink.solve_ik on the full problem, arm-only and whole-body, the
    base 1 m from the leaf so that some poses bring collision rows in."""
    from dora_bt.runner import Start, start_pose

    w = World(build_scene("workshop"), noise=SensorNoise.off())
    w.reset(base_pose=start_pose(w, Start(distance=1.0)))
    ik = w.ik
    rng = np.random.default_rng(0)
    with_rows = arm_rows = 0
    for trial in range(200):
        q = w._q_for_ik()
        q[w._arm_qpos] += rng.normal(0.0, 0.4, 6)
        q[w._base_qpos[:2]] += rng.normal(0.0, 0.15, 2)
        T = w.robot.hand_pose().copy()
        T[:3, 3] += rng.normal(0.0, 0.05, 3)
        c, s = np.cos(0.2 * rng.normal()), np.sin(0.2 * rng.normal())
        T[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        whole_body = trial % 3 != 0
        avoid = trial % 3 == 0 and trial % 2 == 0  # arm only, the arm's links kept off the leaf
        np.testing.assert_allclose(ik.solve(q, T, 0.01, whole_body, avoid=avoid),
                                   ik.solve_mink(q, T, 0.01, whole_body, avoid=avoid), atol=1e-7)
        if whole_body:
            _, h = ik.collision_limit.compute_qp_inequalities(ik.configuration, 0.01)
            with_rows += bool(np.isfinite(h).any())
        elif avoid:
            _, h = ik.arm_collision_limit.compute_qp_inequalities(ik.configuration, 0.01)
            arm_rows += bool(np.isfinite(h).any())
    assert with_rows >= 5
    assert arm_rows >= 1  # arm only, with the arm's collision rows in the QP
    w.close()


def test_a_hand_controller_that_leaves_the_frames_out_has_the_arm_avoid_the_leaves_alone():
    from dora_bt.world.sim import _avoid_of

    w = World(build_scene("workshop"), noise=SensorNoise.off())
    ik = w.ik
    def others(limit):  # the geoms the arm's links are kept off
        geoms = {int(g) for pair in limit.geom_id_pairs for g in pair}
        return {g for g in geoms if not w.model.body(w.model.geom_bodyid[g]).name.startswith("ur_")}, \
            len(limit.geom_id_pairs)

    (leaves, n_leaves), (both, n_both) = others(ik.arm_leaf_limit), others(ik.arm_collision_limit)
    leaf_geoms = {int(w.model.geom("door0_leaf").id)}
    assert leaves == leaf_geoms and leaf_geoms < both and n_leaves < n_both  # the walls and casings left out
    assert ik._arm_limit(True) is ik.arm_collision_limit and ik._arm_limit("leaves") is ik.arm_leaf_limit
    assert ik._arm_limit(False) is None

    class Avoids:
        avoid_collisions = True

    class LeavesAlone(Avoids):
        avoid_frames = False

    assert _avoid_of(Avoids()) is True and _avoid_of(LeavesAlone()) == "leaves" and _avoid_of(object()) is False
    w.close()


def test_depth_noise_is_its_numpy_formula():
    """_noisy_depth does its elementwise passes with cv2: bit for bit the numpy formula
    (sigma = k z^2, edges dropped, range cut) with the same random draws."""
    import cv2

    from dora_bt.world.sim import _noisy_depth

    def reference(depth, n, rng):
        z = depth.astype(np.float32)
        limit = np.maximum(0.03, n.edge_jump * z)
        jump = np.zeros(z.shape, dtype=np.uint8)
        jump[:, 1:] |= (np.abs(np.diff(z, axis=1)) > limit[:, 1:]).astype(np.uint8)
        jump[1:, :] |= (np.abs(np.diff(z, axis=0)) > limit[1:, :]).astype(np.uint8)
        jump = cv2.dilate(jump, np.ones((3, 3), np.uint8)).astype(bool)
        noisy = z + rng.standard_normal(z.shape, dtype=np.float32) * (n.depth_k * z * z)
        noisy[jump | (z < n.depth_range[0]) | (z > n.depth_range[1])] = 0.0
        return noisy

    w = World(build_scene("random", seed=4))
    for turn in (0.0, 0.8):
        w.data.qpos[w._base_qpos[2]] += turn
        w.step(0.01)
        _, depth = w.render_camera()
        np.testing.assert_array_equal(_noisy_depth(depth, w.noise, np.random.default_rng(1)),
                                      reference(depth, w.noise, np.random.default_rng(1)))
    w.close()


def test_body_boxes_bound_the_robot_where_its_odometry_and_joints_put_it(dora_world):
    world = dora_world("workshop", faults=["wheel_slip:drift=0.3,yaw_drift=0.3"])
    robot = world.robot
    robot.command_base(0.3, 0.2)
    robot.step(2.0)
    robot.stop()
    robot.step(0.5)
    boxes = robot.body_boxes()
    assert set(boxes) == {"base", "shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2"}
    odo = robot.odometry()
    # the base's box in its own frame (the odometry's, drifted away from the simulator's)
    c, s = math.cos(odo.yaw), math.sin(odo.yaw)
    local = (boxes["base"][:, :2] - odo.xy) @ np.array([[c, -s], [s, c]])
    np.testing.assert_allclose(np.abs(local).max(axis=0), [BASE_LENGTH / 2, BASE_WIDTH / 2], atol=0.01)
    # the hand (the wrist's last link, not among them) is beyond the wrist's boxes
    T = robot.hand_pose()
    wrist = boxes["wrist_2"]
    assert np.linalg.norm(wrist.mean(axis=0) - T[:3, 3]) < 0.3
    assert not np.allclose(world.truth.base_pose()[:2], odo.xy, atol=0.02)  # the frames did drift apart


def test_a_start_the_arm_would_sweep_into_a_wall_is_refused(capsys):
    """Turning in place sweeps the gripper too (0.77 m ahead of the base's centre at home): a start
    0.6 m from a wall once held the base 2-3 deg short of every search heading until the mission's
    time ran out (clean campaign seed 29, episode 72). It is refused, in one line."""
    from dora_bt import cli

    args = ("--scene random --seed 3956973507 "
            "--start=2.8800333772568694,-1.6415256630710502,-1.894377111330174 --door "
            "width=0.7005380943781648 --door height=1.900597764781135 --door thickness=0.05545336848446976 "
            "--door mass=40.22359723849756 --door hinge=right --door opens=pull --door "
            "handle_height=1.1344865711829195 --door handle_length=0.14191994324721363 --door "
            "damping=7.589023642097486 --door friction=9.096332297402569 --door closer=5.776162742929396 "
            "--door latch=true --door release_angle=0.14193174492216967 --door "
            "lever_stiffness=4.924325562516753 --look "
            "wall=0.7260891682136448,0.7335212745996535,0.8167211909753472 --look "
            "casing=0.7793104858724383,0.6600172131498421,0.5728510365574991 --look "
            "leaf=0.2660604297557282,0.7864191893698158,0.5929443717173071 --look "
            "handle=0.4632511056238001,0.7136725527602191,0.5395462666888428 --noise "
            "depth_k=0.008508792878087531")
    assert cli.main(["run", *args.split(), "--no-record", "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "m to turn in place" in err[0], err



def test_a_turn_the_base_cannot_make_fails_by_name_and_one_near_its_goal_is_done(dora_world, run_node):
    """A base held by something (here: its turning servo's command range shut) does not turn for
    ever: still for 3 s, the turn ends, done if within 5 deg of its goal, else FAILURE saying so."""
    world = dora_world(scene="workshop", start=(3.0, 0.0, 0.0), seed=2)
    yaw_act = int(world._base_act[2])
    world.model.actuator_ctrllimited[yaw_act] = 1
    world.model.actuator_ctrlrange[yaw_act] = (0.0, 0.0)
    held = run_node("TurnInPlace", {"angle": 0.5}, world=world, time_limit=10.0)
    assert held.status == "FAILURE"
    assert "the base does not turn: 29 deg to go" in held.outcome["reason"], held.outcome["reason"]
    assert held.outcome["sim_time_s"] < 5.0
    near = run_node("TurnInPlace", {"angle": 0.06}, world=world, time_limit=10.0)  # 3.4 deg: near enough
    assert near.status == "SUCCESS"
    events = near.trace.events()
    assert any("deg short: the base stopped turning" in text for _, _, text in events), events


def test_a_base_kept_out_comes_to_rest_short_of_what_its_laser_sees_and_backs_off_freely(world):
    """BaseKeepout, the damper of a base following the hand into a doorway: driven at a wall
    at 0.3 m/s, the base slows and comes to rest ``stop`` m short of it, untouched; backing
    away is not slowed."""
    from dora_bt.skills.opening import BaseKeepout

    robot = world.robot
    keepout = BaseKeepout(robot, robot.odometry().xy, 6.0, stop=0.03)
    assert robot.scan().ranges[len(robot.scan().ranges) // 2] > 2.0  # a wall ahead, 2.5 m off
    speeds = []
    for _ in range(400):  # 20 s
        v, w = keepout.scale(0.3, 0.0)
        speeds.append(v)
        robot.command_base(v, w)
        robot.step(0.05)
    assert 0.03 <= keepout.clearance < 0.06
    assert speeds[0] == 0.3 and speeds[-1] < 0.03
    assert not world.truth.base_touches_door()
    assert keepout.scale(-0.3, 0.0) == (-0.3, 0.0)


def test_a_goal_in_an_obstacles_margin_moves_back_along_its_heading(world):
    """Navigate's goal, a few cm inside the planner's margin of the wall it faces, moves back
    out of it (a push door's stand-off 5 mm inside it failed an opening before it began); one
    deeper in than GOAL_BACK_MAX stays, and the planner names it."""
    from dora_bt.behaviours.navigation import GOAL_BACK_MAX, goal_out_of_margin, plan_base_path
    from dora_bt.navigation import PlanningError, clearance_map

    robot = world.robot
    grid = robot.static_map()
    clear = clearance_map(grid)
    need = robot.dims.base_radius + 0.05
    x_edge = next(x for x in np.arange(-3.0, -4.0, -0.01) if clear[grid.cell_of((x, 0.0))] < need)
    goal = (x_edge - 0.05, 0.0, math.pi)  # facing the workshop's west wall, 5 cm in
    with pytest.raises(PlanningError, match="goal"):
        plan_base_path(robot, goal)
    moved, back = goal_out_of_margin(robot, goal)
    assert 0.04 <= back <= 0.1 and moved[2] == goal[2] and moved[0] > goal[0]
    plan_base_path(robot, moved)
    deep = (x_edge - GOAL_BACK_MAX - 0.1, 0.0, math.pi)
    assert goal_out_of_margin(robot, deep) == (deep, 0.0)
