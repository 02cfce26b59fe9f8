"""Perception on real rendered frames with the sensor noise on.

Scenes are built once per module; each test resets the world to the base pose it needs.
The ground truth is used only to place the robot where a test says and to score.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from dora_bt.errors import InvalidSpec
from dora_bt.perception import (
    DoorEstimate,
    GeometricDoorDetector,
    HandleEstimate,
    check_view,
    estimate_door,
    estimate_door_from_detection,
    estimate_handle,
    fuse_door_estimates,
    propose_base_pose,
)
from dora_bt.world import DoorSpec, World, build_scene

CENTER_TOL = 0.03  # m
NORMAL_TOL = 2.0  # deg
WIDTH_TOL = 0.03  # m
HINGE_TOL = 0.03  # m
HANDLE_TOL = 0.015  # m


def _angle_deg(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b), -1.0, 1.0))))


def _world(name="workshop", **kwargs) -> World:
    return World(build_scene(name, **kwargs), seed=0)


@pytest.fixture(scope="module")
def workshop() -> World:
    return _world()


@pytest.fixture(scope="module")
def push_right() -> World:
    return _world(door=DoorSpec(hinge="right", opens="push"))


@pytest.fixture(scope="module")
def detector() -> GeometricDoorDetector:
    return GeometricDoorDetector()


def _look(world: World, pose, seed: int = 0):
    """A frame from base ``pose``; the depth noise is drawn from ``seed`` so that a test's
    frames do not depend on which tests ran before it on the shared world."""
    world.reset(base_pose=pose)
    world.rng = np.random.default_rng(seed)
    return world.robot.rgbd()


def _facing(world: World, distance: float, lateral: float = 0.0, yaw_offset: float = 0.0, index: int = 0):
    """Base pose ``distance`` m in front of door ``index`` (on the robot's side),
    ``lateral`` m to the side, turned to face the leaf's centre plus ``yaw_offset``."""
    truth = world.truth.door(index)
    n = truth.normal if truth.opens == "pull" else -truth.normal
    side = np.cross([0.0, 0.0, 1.0], n)
    xy = truth.center[:2] + n[:2] * distance + side[:2] * lateral
    to = truth.center[:2] - xy
    return float(xy[0]), float(xy[1]), float(np.arctan2(to[1], to[0]) + yaw_offset)


def _assert_door(est: DoorEstimate, truth, center_tol=CENTER_TOL):
    assert est is not None
    assert np.linalg.norm(est.center - truth.center) < center_tol
    assert _angle_deg(est.normal, truth.normal) < NORMAL_TOL
    assert abs(est.width - truth.width) < WIDTH_TOL


def test_facing_the_door_at_3m(workshop):
    frame = _look(workshop, workshop.scene.start)
    truth = workshop.truth.door()
    est = estimate_door(frame)
    _assert_door(est, truth)
    assert est.height_measured and abs(est.height - truth.height) < 0.03
    assert est.opens == "pull" and est.hinge_side == "left"
    assert np.linalg.norm(est.hinge_point - truth.hinge_point) < HINGE_TOL
    # The edges, hinge edge and latch edge, at the leaf's mid-height.
    assert np.linalg.norm(est.hinge_edge - truth.edges[0]) < HINGE_TOL
    assert np.linalg.norm(est.latch_edge - truth.edges[1]) < HINGE_TOL
    assert check_view(frame, est, base_pose=workshop.scene.start).trusted


@pytest.mark.parametrize("which,lateral", [("workshop", 1.5), ("push_right", -2.2)])
def test_oblique_view_and_lateral_offset(which, lateral, detector, request):
    # 27 and 36 deg off the door's normal. A push door's recessed leaf hides its near
    # edge behind the casing's corner (5 cm at 36 deg): the estimate corrects for that.
    workshop = request.getfixturevalue(which)
    pose = _facing(workshop, 3.0, lateral=lateral)
    frame = _look(workshop, pose)
    dets = detector.detect(frame)
    assert len(dets) == 1
    est = estimate_door_from_detection(frame, dets[0])
    _assert_door(est, workshop.truth.door())
    view = check_view(frame, est, dets[0], base_pose=pose)
    angle = np.degrees(np.arctan2(abs(lateral), 3.0))
    assert abs(view.viewing_angle_deg - angle) < 2.0
    assert view.trusted == (angle < 30.0)


@pytest.mark.parametrize("hinge,opens", [("left", "pull"), ("right", "pull"), ("left", "push"), ("right", "push")])
def test_hinge_side_and_opening_direction(hinge, opens):
    world = _world(door=DoorSpec(hinge=hinge, opens=opens))
    truth = world.truth.door()
    est = estimate_door(_look(world, world.scene.start))
    _assert_door(est, truth)
    assert est.opens == opens
    assert est.hinge_side == hinge
    assert np.linalg.norm(est.hinge_point - truth.hinge_point) < HINGE_TOL
    # A push door's leaf is recessed behind the wall by the wall minus the leaf thickness.
    assert (est.recess > 0.05) == (opens == "push")


@pytest.mark.parametrize("which", ["workshop", "push_right"])
def test_handle_from_about_1m(which, request):
    workshop = request.getfixturevalue(which)
    door = estimate_door(_look(workshop, workshop.scene.start))
    assert door.handle is not None  # seen coarsely from 3 m: where to go for a close look
    errors = []
    for distance, lateral in ((0.8, 0.0), (1.0, 0.1), (1.2, -0.1)):
        # Camera ``distance`` m in front of the coarse handle (it is ~0.72 m ahead of the base).
        n = door.normal_to_viewer
        side = np.cross([0.0, 0.0, 1.0], n)
        xy = door.handle.grasp_point[:2] + n[:2] * (distance + 0.72) + side[:2] * lateral
        frame = _look(workshop, (xy[0], xy[1], float(np.arctan2(-n[1], -n[0]))))
        handle = estimate_handle(frame, door)  # (a push door's lever is on the recessed leaf)
        assert isinstance(handle, HandleEstimate)
        truth = workshop.truth.door()
        errors.append(np.linalg.norm(handle.grasp_point - truth.handle_point))
        assert np.dot(handle.lever_direction, truth.lever_direction) > 0.98
        assert abs(handle.standoff - 0.06) < 0.01
    assert np.median(errors) < HANDLE_TOL and max(errors) < 2 * HANDLE_TOL


def test_a_lever_of_the_leafs_colour_is_found_in_depth(workshop, push_right, monkeypatch):
    import dora_bt.perception.estimation as estimation

    monkeypatch.setattr(estimation, "_find_handle_blob", lambda *args, **kwargs: None)
    for world in (workshop, push_right):
        est = estimate_door(_look(world, world.scene.start))
        truth = world.truth.door()
        assert est.hinge_side == truth.hinge_side
        assert np.linalg.norm(est.hinge_point - truth.hinge_point) < HINGE_TOL
        assert np.linalg.norm(est.handle.grasp_point - truth.handle_point) < 0.05
        assert 0.0 < est.hinge_confidence <= 0.6  # less sure than a lever seen in colour


@pytest.mark.parametrize(
    "pose",
    [
        (0.0, 1.0, 0.0),  # the east wall, 3 m away
        (0.0, 0.0, -np.pi / 2),  # the south wall
        (-0.6, -1.2, np.pi),  # the table, the west wall behind it
        (2.3, -2.3, -np.pi / 4),  # the south-east corner
        (-2.0, 2.4, 2.45),  # close to the north-west corner, two walls
    ],
    ids=["east-wall", "south-wall", "table", "corner", "near-corner"],
)
def test_no_door_no_detection(workshop, detector, pose):
    frame = _look(workshop, pose)
    assert detector.detect(frame) == []
    assert estimate_door(frame, detector) is None


def _door_in_image(frame, truth, margin: float = 0.25) -> bool:
    """Whether any part of the leaf, its casing and ``margin`` m of wall around it
    projects into the image (or within 40 px of it)."""
    along = np.cross([0.0, 0.0, 1.0], truth.normal)
    s, z = np.meshgrid(
        np.linspace(-truth.width / 2 - margin, truth.width / 2 + margin, 15), np.linspace(0.0, truth.height + margin, 15)
    )
    p_world = truth.center - [0.0, 0.0, truth.center[2]] + s.reshape(-1, 1) * along + z.reshape(-1, 1) * [0.0, 0.0, 1.0]
    T = frame.T_world_camera
    p_cam = (p_world - T[:3, 3]) @ T[:3, :3]
    p_cam = p_cam[p_cam[:, 2] > 0.05]
    uv = frame.intrinsics.project(p_cam)
    K = frame.intrinsics
    return bool(np.any((uv[:, 0] > -40) & (uv[:, 0] < K.width + 40) & (uv[:, 1] > -40) & (uv[:, 1] < K.height + 40)))


NO_DOOR_VIEWS = int(os.environ.get("DORA_BT_NO_DOOR_VIEWS", "96"))
"""Views of the random-room no-door test; 1,600 (``DORA_BT_NO_DOOR_VIEWS=1600``, ~2 min)
gave no false detection either."""


def test_no_door_no_detection_in_random_rooms(detector):
    """Random rooms and looks, views with no part of the door or its casing in them: half
    facing a wall from 1-2 m (camera to wall), where a band of wall under a metre tall
    between two colour steps would pass for a close-up leaf were it not for the handle it
    must hold; half anywhere in the room, any heading."""
    seeds = range(100, 100 + max(1, NO_DOOR_VIEWS // 12))
    views = false = 0
    for seed in seeds:
        world = _world("random", seed=seed)
        truth = world.truth.door()
        half = truth.center[1] - 0.06  # the door's wall is the north one, y = +half
        rng = np.random.default_rng(seed)
        taken = tries = 0
        while taken < 12 and tries < 200:
            tries += 1
            if tries % 2:
                x, y = rng.uniform(-half + 0.7, half - 0.7, 2)
                yaw = rng.uniform(-np.pi, np.pi)
            else:
                yaw_wall = (0.0, np.pi, -np.pi / 2, np.pi / 2)[rng.integers(4)]  # E, W, S, N
                n = np.array([np.cos(yaw_wall), np.sin(yaw_wall)])
                xy = n * (half - rng.uniform(1.0, 2.0) - 0.72) + n[::-1] * rng.uniform(-half + 0.8, half - 0.8) * (n[::-1] != 0)
                x, y, yaw = xy[0], xy[1], yaw_wall + rng.uniform(-0.35, 0.35)
            frame = _look(world, (x, y, yaw), seed=tries)
            if _door_in_image(frame, truth):
                continue
            taken += 1
            false += bool(detector.detect(frame))
        views += taken
    assert views >= 0.9 * len(seeds) * 12
    assert false == 0, f"{false} false detections in {views} views"


@pytest.mark.parametrize(
    "seed,lateral", [(31, 0.0), (20, 0.3), (2, 0.0), (7, -0.3)], ids=["pull-right", "pull-left", "push-right", "push-left"]
)
def test_close_range_leaf_with_a_low_handle(seed, lateral, detector):
    """Camera ~1.3 m from the leaf (base 2 m): under a metre of it in view, cut by the
    image at the top and the bottom, the lever (0.85-0.92 m high) near the image's bottom
    edge. The handle is what makes it a leaf; the opening side comes from what stands
    beside its edges (the wall beyond the casing may be out of view)."""
    world = _world("random", seed=seed)
    truth = world.truth.door()
    assert truth.handle_point[2] < 0.93
    pose = _facing(world, 2.0, lateral=lateral)
    frame = _look(world, pose)
    dets = detector.detect(frame)
    assert len(dets) == 1
    est = estimate_door_from_detection(frame, dets[0])
    assert est is not None and not est.height_measured
    assert np.linalg.norm(est.center[:2] - truth.center[:2]) < 0.01  # the height is a prior
    assert _angle_deg(est.normal, truth.normal) < NORMAL_TOL
    assert abs(est.width - truth.width) < WIDTH_TOL
    assert est.opens == truth.opens and est.hinge_side == truth.hinge_side
    assert np.linalg.norm(est.hinge_point - truth.hinge_point) < HINGE_TOL
    assert np.linalg.norm(est.handle.grasp_point - truth.handle_point) < 0.05  # coarse: the standoff is a prior
    view = check_view(frame, est, dets[0], base_pose=pose)
    assert "top-unseen" in view.reasons
    if seed == 31:  # the proposed pose sees the whole leaf: trusted and accurate
        frame = _look(world, view.proposed_pose)
        est = estimate_door(frame, detector)
        assert check_view(frame, est, base_pose=view.proposed_pose).trusted
        _assert_door(est, truth)
        assert est.hinge_side == truth.hinge_side and est.opens == truth.opens


def test_door_detect_scene_both_doors(detector):
    world = _world("door-detect")
    for index, pose in ((0, world.scene.start), (1, None)):
        pose = pose or _facing(world, 3.0, index=index)
        frame = _look(world, pose)
        dets = detector.detect(frame)
        assert len(dets) == 1
        est = estimate_door_from_detection(frame, dets[0])
        truth = world.truth.door(index)
        _assert_door(est, truth)
        assert est.hinge_side == truth.hinge_side


def test_fusion_rejects_an_injected_outlier(workshop):
    truth = workshop.truth.door()
    estimates = []
    for k in range(5):
        pose = _facing(workshop, 3.0, lateral=0.1 * (k - 2))
        estimates.append(estimate_door(_look(workshop, pose, seed=k)))
    good = estimates[2]
    shift = np.array([0.25, 0.0, 0.0])
    outlier = dataclasses.replace(good, center=good.center + shift, edges=good.edges + shift)
    fused = fuse_door_estimates(estimates[:3] + [outlier] + estimates[3:])
    assert fused.rejected == (3,)
    assert fused.kept == (0, 1, 2, 4, 5)
    assert np.linalg.norm(fused.estimate.center - truth.center) < 0.01
    assert np.all(fused.center_std < 0.01)
    assert fused.estimate.hinge_side == "left" and fused.estimate.opens == "pull"
    # Without rejection the outlier would have pulled the mean by 0.25/6 = 4 cm.
    assert np.linalg.norm(np.mean([e.center for e in estimates + [outlier]], axis=0) - truth.center) > 0.03


def test_view_check_flags_an_edge_case_and_remeasuring_is_centred(workshop, detector):
    pose = _facing(workshop, 3.0, yaw_offset=0.25)  # the door at the image's side
    frame = _look(workshop, pose)
    dets = detector.detect(frame)
    assert dets
    est = estimate_door_from_detection(frame, dets[0])
    view = check_view(frame, est, dets[0], base_pose=pose)
    assert not view.trusted and "border" in view.reasons
    truth = workshop.truth.door()
    x, y, yaw = view.proposed_pose
    assert abs(x - truth.center[0]) < 0.1 and abs(yaw - np.pi / 2) < np.radians(3)
    assert 2.5 < truth.center[1] - y < 4.5  # in front of the door, on the robot's side
    frame = _look(workshop, view.proposed_pose)
    dets = detector.detect(frame)
    est = estimate_door_from_detection(frame, dets[0])
    assert check_view(frame, est, dets[0], base_pose=view.proposed_pose).trusted
    _assert_door(est, truth)


def test_view_check_flags_an_unseen_top_in_a_random_room(detector):
    world = _world("random", seed=2)
    truth = world.truth.door()
    pose = _facing(world, 2.5)  # the leaf's top is above the image
    frame = _look(world, pose)
    est = estimate_door(frame, detector)
    assert est is not None and not est.height_measured
    view = check_view(frame, est, base_pose=pose)
    assert "top-unseen" in view.reasons
    frame = _look(world, view.proposed_pose)
    est = estimate_door(frame, detector)
    assert check_view(frame, est, base_pose=view.proposed_pose).trusted
    _assert_door(est, truth)
    assert est.hinge_side == truth.hinge_side and est.opens == truth.opens


def test_propose_base_pose_faces_the_door(workshop):
    est = estimate_door(_look(workshop, workshop.scene.start))
    x, y, yaw = propose_base_pose(est, 2.0, camera_ahead=1.0)
    np.testing.assert_allclose([x, y, yaw], [est.center[0], est.center[1] - 3.0, np.pi / 2], atol=0.02)
    with pytest.raises(InvalidSpec):
        propose_base_pose(est, -1.0)


def test_estimates_validate_their_fields(workshop):
    est = estimate_door(_look(workshop, workshop.scene.start))
    with pytest.raises(InvalidSpec):
        dataclasses.replace(est, normal=np.array([0.0, -2.0, 0.0]))
    with pytest.raises(InvalidSpec):
        dataclasses.replace(est, hinge_side="up")
    with pytest.raises(InvalidSpec):
        dataclasses.replace(est, center_confidence=1.5)
    with pytest.raises(InvalidSpec):
        HandleEstimate(np.zeros(3), np.array([1.0, 0.0, 0.0]), length=-0.1, standoff=0.06, confidence=0.5)


def test_oblique_45_deg_is_flagged_and_remeasured(workshop, detector):
    pose = _facing(workshop, 3.0, lateral=-3.0)  # 45 deg off the door's normal
    frame = _look(workshop, pose)
    est = estimate_door(frame, detector)
    assert est is not None
    view = check_view(frame, est, base_pose=pose)
    assert "oblique" in view.reasons and view.viewing_angle_deg > 40.0
    frame = _look(workshop, view.proposed_pose)
    est = estimate_door(frame, detector)
    view = check_view(frame, est, base_pose=view.proposed_pose)
    assert view.trusted and view.viewing_angle_deg < 5.0
    _assert_door(est, workshop.truth.door())


def test_perception_imports_numpy_and_cv2_only():
    import ast
    from pathlib import Path

    import dora_bt.perception as perception

    allowed = {"numpy", "cv2", "dataclasses", "typing", "collections", "pathlib", "__future__", "ast"}
    for path in Path(perception.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level > 0:  # relative: only the package's own or its parent's errors/interface
                    assert node.level == 1 or node.module in ("errors", "interface"), (path.name, node.module)
                    continue
                names = [node.module]
            else:
                continue
            for name in names:
                assert name.split(".")[0] in allowed, (path.name, name)


def test_a_box_only_detection_is_measured_too(workshop, detector):
    """A YOLO-style box (no mask) around the casing, off by a few pixels: the plane comes
    from the box's inner part and the edges from colour, not from the box's corners."""
    from dora_bt.perception import Detection2D

    frame = _look(workshop, _facing(workshop, 3.5, lateral=0.5))
    det = detector.detect(frame)[0]
    box = Detection2D("door", 0.8, det.x0 - 12, max(det.y0 - 9, 0), det.x1 + 6, det.y1)
    est = estimate_door_from_detection(frame, box)
    _assert_door(est, workshop.truth.door())
    assert est.hinge_side == "left"
