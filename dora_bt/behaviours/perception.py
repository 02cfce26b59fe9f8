"""Perception behaviours: detect the door, re-measure from a better viewpoint when the
view is poor, detect the handle and hinge. One camera frame per tick (non-blocking);
estimates are fused over ``frames`` frames with median/MAD outlier rejection.
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.ports import PortInformation

import dataclasses

from .. import perception
from ..errors import DoraError
from ..perception.ajar import AJAR_DEG, doorway_seen_through, leaf_about_hinge, leaf_turn_deg, measure_ajar, wall_near
from ..perception.estimation import EstimatorConfig
from ..perception.holes import fill_speckle_holes
from ..navigation import PathFollower, PlanningError
from ..skills.target import DoorTarget
from .base import RobotBehaviour, Status, parameter
from .navigation import GuardedDrive, plan_base_path


class CameraBlind(DoraError):
    """The camera has shown nothing for longer than a behaviour waits."""


class _FrameCollector(RobotBehaviour):
    """Takes one RGB-D frame per tick and keeps the door estimates found in them.

    The detector is perception's geometric RGB-D detector (no learned weights). Depth
    speckle (single dropped pixels) is filled first (:func:`dora_bt.perception.holes.fill_speckle_holes`).
    A blind camera (a black frame with no depth at all) is waited for, not looked at:
    the behaviour stays RUNNING, the base still, for up to ``BLIND_WAIT_S`` and fails after."""

    BLIND_WAIT_S = 10.0

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self._blind_since: float | None = None
        self.frames = 3
        self.detector = perception.GeometricDoorDetector()
        self._estimates: list = []
        self._taken = 0
        self.last_frame = None
        self.latest = None  # the latest frame's door estimate, or None
        self.last_detection = None  # the detection the latest estimate came from
        self.last_detections: list = []  # 2-D detections of the latest frame, for the recorder

    def update(self) -> Status:
        try:
            return self._update()
        except CameraBlind as exc:
            self.feedback_message = str(exc)
            self.event(self.feedback_message)
            return Status.FAILURE

    def _update(self) -> Status:
        raise NotImplementedError

    def _reset_collection(self) -> None:
        self.frames = int(self.get_input("frames"))
        self._estimates, self._taken = [], 0

    def _collect(self) -> bool:
        """Take a frame (its estimate, or None, in ``self.latest``); True once ``frames`` frames are in."""
        self.robot.command_base(0.0, 0.0)  # hold still while looking
        frame = self.robot.rgbd()
        if not frame.depth.any() and int(frame.rgb.max()) < 8:
            # Blind (a blackout, a lens cover): this frame shows nothing, wait for the next.
            if self._blind_since is None:
                self._blind_since = self.robot.time
                self.event("camera blind (black frame, no depth): waiting")
            blind_for = self.robot.time - self._blind_since
            if blind_for > self.BLIND_WAIT_S:
                raise CameraBlind(f"camera blind: no image for {blind_for:.0f} s")
            self.feedback_message = f"camera blind for {blind_for:.1f} s: waiting"
            return False
        if self._blind_since is not None:
            self.event(f"camera back after {self.robot.time - self._blind_since:.1f} s")
            self._blind_since = None
        frame = dataclasses.replace(frame, depth=fill_speckle_holes(frame.depth))
        self.last_frame = frame
        doors = [d for d in self.detector.detect(frame) if d.label == "door"]
        self.last_detections = doors
        estimate = self.last_detection = None
        for det in doors:
            estimate = perception.estimate_door_from_detection(frame, det)
            if estimate is not None:
                self.last_detection = det
                break
        self._taken += 1
        self.latest = estimate
        if estimate is not None:
            self._estimates.append(estimate)
        return self._taken >= self.frames

    def _fused(self):
        if len(self._estimates) * 2 < self._taken:  # a door in fewer than half the frames: not trusted
            return None
        fused = perception.fuse_door_estimates(self._estimates)
        return None if fused is None else fused.estimate


class DetectDoor(_FrameCollector):
    """Look for a door in ``frames`` frames; SUCCESS with ``door`` (DoorEstimate, world),
    FAILURE when no door is seen (a valid outcome: the tree searches by turning)."""

    INPUT_PORTS = {"frames": parameter(int, 3, "frames to fuse")}
    OUTPUT_PORTS = {"door": PortInformation(data_type=perception.DoorEstimate, required=False, description="DoorEstimate (world)")}

    def initialise(self) -> None:
        self._reset_collection()

    def _update(self) -> Status:
        if not self._collect():
            if self._blind_since is None:
                self.feedback_message = f"frame {self._taken}/{self.frames}, {len(self._estimates)} with a door"
            return Status.RUNNING
        door = self._fused()
        if door is None:
            self.feedback_message = "no door in view"
            self.event(self.feedback_message)
            return Status.FAILURE
        self._set_output("door", door)
        self.event(
            f"door at ({door.center[0]:.2f}, {door.center[1]:.2f}, {door.center[2]:.2f}) m, "
            f"width {door.width:.2f} m, hinge {door.hinge_side}, opens {door.opens}"
        )
        return Status.SUCCESS


class RemeasureIfAtEdge(_FrameCollector):
    """If the view of ``door`` is not to be trusted (at the image border, oblique, far),
    drive to the viewpoint perception proposes and measure again; SUCCESS with the
    (possibly refined) ``door``; the estimate from afar where the door is not seen from
    there, or where the viewpoint cannot be reached (off the map, inside an obstacle).
    FAILURE when the drive there is blocked or takes longer than ``DRIVE_TIMEOUT_S``."""

    INPUT_PORTS = {
        "door": PortInformation(data_type=perception.DoorEstimate, description="DoorEstimate to check"),
        "frames": parameter(int, 3, "frames to fuse when re-measuring"),
    }
    OUTPUT_PORTS = {"refined": PortInformation(data_type=perception.DoorEstimate, required=False, description="re-measured DoorEstimate")}

    DRIVE_TIMEOUT_S = 60.0

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self._phase = "check"
        self._follower: PathFollower | None = None

    def initialise(self) -> None:
        self._reset_collection()
        self._phase, self._follower = "check", None

    def _update(self) -> Status:
        door = self.input_or_none("door")
        if door is None:
            self.feedback_message = "no door estimate to check"
            return Status.FAILURE
        if self._phase == "check":
            # Judge the estimate against a fresh frame from where it was taken.
            self._collect()
            odom = self.robot.odometry()
            view = perception.check_view(self.last_frame, door, self.last_detection, base_pose=(odom.x, odom.y, odom.yaw))
            self._reset_collection()
            if view.trusted:
                self._set_output("refined", door)
                self.event(f"view trusted ({view.viewing_angle_deg:.0f} deg, {view.distance:.1f} m): no re-measure")
                return Status.SUCCESS
            goal = view.proposed_pose
            self.event(f"view not trusted ({', '.join(view.reasons)}): re-measuring from ({goal[0]:.2f}, {goal[1]:.2f}) m")
            try:
                path = plan_base_path(self.robot, goal)
            except PlanningError as exc:
                # The estimate from afar stands (as where the door is lost from the new
                # viewpoint): DetectHandle measures the door again from close up anyway. A
                # door left ajar, seen obliquely, often proposes a viewpoint off the map.
                self.event(f"viewpoint unreachable: {exc}: keeping the estimate from afar")
                self._set_output("refined", door)
                return Status.SUCCESS
            self._follower = PathFollower(path, goal_yaw=goal[2])
            self._drive, self._t_drive = GuardedDrive(self.robot, goal, self._follower), self.robot.time
            self._phase = "drive"
        if self._phase == "drive":
            state, message = self._drive.guard()
            self._follower = self._drive.follower
            if state == "replanned":
                self.event(message)
            elif state is not None:
                self.feedback_message = message
                if state == "blocked":
                    self.event(message)
                    return Status.FAILURE
                return Status.RUNNING
            if self.robot.time - self._t_drive > self.DRIVE_TIMEOUT_S:
                self.feedback_message = f"viewpoint not reached in {self.DRIVE_TIMEOUT_S:.0f} s"
                self.event(self.feedback_message)
                return Status.FAILURE
            v, omega, done = self._follower.command(self.robot.odometry())
            self.robot.command_base(v, omega)
            if not done:
                self.feedback_message = "driving to the viewpoint"
                return Status.RUNNING
            self._phase = "look"
        if not self._collect():
            self.feedback_message = f"re-measuring, frame {self._taken}/{self.frames}"
            return Status.RUNNING
        refined = self._fused()
        if refined is None:
            # Seen from the side (a leaf left ajar, turned out of its casing, hides behind it
            # from in front of the leaf), the door may be out of sight: the estimate from
            # afar stands, and the door is measured again from close up anyway.
            self.event("door lost from the new viewpoint: keeping the estimate from afar")
            self._set_output("refined", door)
            return Status.SUCCESS
        self._set_output("refined", refined)
        self.event(f"re-measured door at ({refined.center[0]:.2f}, {refined.center[1]:.2f}) m")
        return Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.robot is not None:
            self.robot.command_base(0.0, 0.0)


GRASP_FROM_END = 0.03  # m, the grasp's distance from the bar's free end (at least its middle)


def target_at_handle(handle, n_open, p_hinge, opens: str, initial_angle: float = 0.0) -> DoorTarget:
    """The DoorTarget that grasps ``handle`` (a HandleEstimate). The grasp is towards the
    bar's free end, as a hand does: the lever's spring needs less force there (0.7 rad of
    a 3 N m/rad lever: 57 N at the middle of a 9 cm bar, 47 N 2 cm from its end), with the
    pads (22 mm wide) still on the bar."""
    length = float(np.clip(handle.length, 0.05, 0.3))
    spindle = handle.grasp_point - handle.lever_direction * length / 2
    grasp = spindle + handle.lever_direction * max(length / 2, length - GRASP_FROM_END)
    return DoorTarget(
        p_handle_world=grasp,
        lever_dir_world=handle.lever_direction,
        n_open_world=n_open,
        p_hinge_world=p_hinge,
        opens=opens,
        handle_length=length,
        p_spindle_world=spindle,
        initial_angle=initial_angle,
    )


# m: the hand pushes the leaf this far below the lever's spindle, clear of the bar (at 0.2 m the
# fingers caught it on the way in and shoved the base into the wall: ajar campaign seed 319, episode 24)
LEAF_PUSH_BELOW_HANDLE = 0.3
LEAF_PUSH_MIN_HEIGHT = 0.6  # m above the floor


def target_on_leaf(handle, door, initial_angle: float) -> DoorTarget:
    """The DoorTarget that pushes the open leaf of a push door ``door`` (its DoorEstimate
    measured against the map, :func:`dora_bt.perception.ajar.measure_ajar`) by its face
    (``by="leaf"``, :class:`dora_bt.skills.pushing.PushLeaf`): the contact is on the face
    the camera sees, at the radius of the lever's spindle (near the free edge),
    ``LEAF_PUSH_BELOW_HANDLE`` m below it."""
    n_view = np.asarray(door.normal_to_viewer, dtype=float)
    length = float(np.clip(handle.length, 0.05, 0.3))
    spindle = handle.grasp_point - handle.lever_direction * length / 2
    return _leaf_push_target(spindle, door.center, n_view, door.hinge_point, handle.lever_direction, length,
                             initial_angle)


def _leaf_push_target(spindle: np.ndarray, face_point: np.ndarray, n_face: np.ndarray, hinge_point: np.ndarray,
                      lever_dir: np.ndarray, length: float, angle: float) -> DoorTarget:
    """The push-by-the-leaf target: the lever's ``spindle`` taken onto the leaf's face the robot
    sees (the plane through ``face_point`` with normal ``n_face``, towards the robot),
    ``LEAF_PUSH_BELOW_HANDLE`` m below it; the leaf ``angle`` rad open."""
    contact = spindle - float((spindle - face_point) @ n_face) * n_face
    contact[2] = max(spindle[2] - LEAF_PUSH_BELOW_HANDLE, LEAF_PUSH_MIN_HEIGHT)
    hinge = np.array([hinge_point[0], hinge_point[1], contact[2]])
    return DoorTarget(p_handle_world=contact, lever_dir_world=lever_dir, n_open_world=-n_face, p_hinge_world=hinge,
                      opens="push", handle_length=length, initial_angle=angle, by="leaf")


def ajar_plan(angle_deg: float, opens: str, push_leaf: bool, most: dict, leaf_most: float) -> tuple[str, str]:
    """How a door measured ``angle_deg`` open (``opens``) is opened: ("handle", ""),
    ("leaf", "") (a push door beyond ``most['push']`` pushed by its leaf, when
    ``push_leaf``, up to ``leaf_most`` deg), or ("refuse", why)."""
    if angle_deg <= most[opens]:
        return "handle", ""
    if opens == "push" and push_leaf and angle_deg <= leaf_most:
        return "leaf", ""
    limit = leaf_most if opens == "push" and push_leaf else most[opens]
    return "refuse", (f"door ajar: its leaf stands {angle_deg:.0f} deg open ({opens}), more than "
                      f"the {limit:.0f} deg a {opens} door is opened from")


class DetectHandle(_FrameCollector):
    """From close up, measure the door again with its lever handle and hinge; SUCCESS
    with ``handle`` (HandleEstimate), ``hinge`` (point on the hinge axis, world) and
    ``target`` (the DoorTarget the manipulation behaviours act on).

    A door left ajar further than ``AJAR_MAX_DEG`` fails naming it, except, with
    ``push_leaf``, a push door up to ``LEAF_MAX_DEG``: its ``target`` then says
    ``by="leaf"`` (:func:`target_on_leaf`), for :class:`dora_bt.behaviours.PushLeaf`.
    ``leaf_above`` (deg) lowers the push door's ``AJAR_MAX_DEG``: ``open_door.xml`` pushes
    by the leaf, however far open, a push door ajar whose opening by the handle failed."""

    INPUT_PORTS = {
        "door": PortInformation(data_type=perception.DoorEstimate, description="DoorEstimate from afar"),
        "frames": parameter(int, 5, "frames to fuse"),
        "push_leaf": parameter(bool, False, "a push door too far open to grasp: target its leaf (by='leaf') instead of failing"),
        "leaf_above": parameter(float, 40.0, "with push_leaf: a push door open more than this (deg) is pushed by its leaf"),
        "last": PortInformation(data_type=DoorTarget, required=False,
                                description="with push_leaf: the target of the attempt before; a push door's leaf "
                                            "whose handle is not seen now is found about that target's hinge"),
    }
    OUTPUT_PORTS = {
        "handle": PortInformation(data_type=perception.HandleEstimate, required=False, description="HandleEstimate (world)"),
        "hinge": PortInformation(data_type=np.ndarray, required=False, description="hinge axis point (world, m)"),
        "target": PortInformation(data_type=DoorTarget, required=False, description="DoorTarget for manipulation"),
        "measured": PortInformation(data_type=perception.DoorEstimate, required=False,
                                    description="the door as measured with the handle (the frame of target)"),
    }

    AJAR_DEG = AJAR_DEG  # a leaf turned more than this from its wall is open, not closed
    # An open leaf turned further than this is not grasped at its handle. A push door's leaf
    # beyond 40 deg is seen from the doorway too obliquely: 4 of 11 grasped in the ajar
    # campaign (every one of 13 below 40 deg opened).
    AJAR_MAX_DEG = {"pull": 75.0, "push": 40.0}
    # A push door further open than this is not pushed either (open_door.xml's DoorwayClear takes
    # it for open from 89 deg)
    LEAF_MAX_DEG = 88.0
    # A leaf found about the last attempt's hinge (_leaf_of_last) is pushed from LAST_LEAF_MIN_DEG
    # (nearer its wall it is a plane the detector takes, or closed) up to LAST_LEAF_MAX_DEG (short
    # of the 90 deg that count as open); the search reaches LAST_LEAF_BEYOND m past the handle.
    LAST_LEAF_MIN_DEG, LAST_LEAF_MAX_DEG, LAST_LEAF_BEYOND = 10.0, 88.0, 0.12
    LEAF_THICKNESS = EstimatorConfig.thickness_prior  # m: between a leaf's faces

    def initialise(self) -> None:
        self._reset_collection()
        self._handles = []

    def _update(self) -> Status:
        taken = self._taken
        done = self._collect()
        # Where to look for the lever: this frame's own door estimate, else the one from afar.
        handle = None
        if self._taken > taken:  # a new frame (not a blind one)
            handle = perception.estimate_handle(self.last_frame, self.latest or self.get_input("door"))
        if handle is not None:
            self._handles.append(handle)
        if not done:
            self.feedback_message = f"frame {self._taken}/{self.frames}, {len(self._handles)} with a handle"
            return Status.RUNNING
        # Hinge and opening side: from these frames if the whole leaf was in view, else from afar.
        door = self._fused() or self.get_input("door")
        fused_handle = perception.fuse_handle_estimates(self._handles) if self._handles else None
        if door is None or fused_handle is None or door.hinge_point is None or door.opens is None:
            target = self._leaf_of_last()
            if target is not None:
                self._set_output("target", target)
                return Status.SUCCESS
            self.feedback_message = "no handle/hinge found"
            self.event(self.feedback_message)
            return Status.FAILURE
        initial_angle, by = 0.0, "handle"
        # Against the wall as the laser sees it now (the frame the leaf was measured in): the
        # map's wall alone made a closed leaf seen through drifted odometry read ajar.
        ajar = measure_ajar(door, self.robot.static_map(), scan_xy=self.robot.scan().points_world())
        if ajar is not None and ajar.angle_deg > self.AJAR_DEG and ajar.opens is None:
            # Turned from the map's wall, but not about a hinge in it (or by too little to
            # tell which way): the robot's frame has turned (wheel slip), not the door.
            # NavigateToHandle measures the face again on arrival.
            self.event(f"leaf {ajar.angle_deg:.0f} deg from the map's wall, its hinge {ajar.hinge_offset:+.2f} m and "
                       f"its free edge {ajar.free_edge_offset:+.2f} m off it: taken for odometry drift, not a door ajar")
        elif ajar is not None and ajar.angle_deg > self.AJAR_DEG:
            push_leaf = bool(self.get_input("push_leaf"))
            most = dict(self.AJAR_MAX_DEG)
            if push_leaf:
                most["push"] = min(most["push"], float(self.get_input("leaf_above")))
            by, why = ajar_plan(ajar.angle_deg, ajar.opens, push_leaf, most, self.LEAF_MAX_DEG)
            if by == "refuse":
                self.feedback_message = why
                self.event(self.feedback_message)
                return Status.FAILURE
            door, initial_angle = ajar.door, float(np.radians(ajar.angle_deg))
            how = "by its handle" if by == "handle" else "by pushing its leaf (too far open to grasp)"
            self.event(f"door ajar: its leaf stands {ajar.angle_deg:.0f} deg open ({door.opens}, hinge {door.hinge_side}): "
                       f"opening it the rest of the way {how}")
        handle = fused_handle.estimate
        n_view = door.normal_to_viewer
        offset = handle.grasp_point - door.center
        along = np.cross([0.0, 0.0, 1.0], n_view)
        if not (-0.05 < offset @ n_view < 0.2 and abs(offset @ along) < door.width / 2):
            # Not on this door's face (through an open doorway, say): do not grasp at it.
            self.feedback_message = (
                f"handle found {offset @ n_view:.2f} m off the door plane and {offset @ along:.2f} m along it: not on the door"
            )
            self.event(self.feedback_message)
            return Status.FAILURE
        n_open = n_view if door.opens == "pull" else -n_view
        if by == "leaf":
            target = target_on_leaf(handle, door, initial_angle)
        else:
            target = target_at_handle(handle, n_open, door.hinge_point, door.opens, initial_angle)
        self._set_output("handle", handle)
        self._set_output("hinge", door.hinge_point)
        self._set_output("target", target)
        self._set_output("measured", door)
        self.event(
            f"handle at ({handle.grasp_point[0]:.3f}, {handle.grasp_point[1]:.3f}, {handle.grasp_point[2]:.3f}) m, "
            f"hinge {door.hinge_side}, door opens {door.opens}"
        )
        return Status.SUCCESS

    def _leaf_of_last(self) -> DoorTarget | None:
        """Where no handle is seen: a push door's leaf (``push_leaf``) found turned about the
        hinge of the attempt before (``last``), in the frames taken, as the target that pushes
        it open (``by="leaf"``); None where there is no such leaf, or it stands outside
        ``leaf_above`` (LAST_LEAF_MIN_DEG at least) .. LAST_LEAF_MAX_DEG. From the stand-off, a
        leaf pushed 65-85 deg open is seen nearly edge on: no handle, and what the detector takes
        there reads as a pull door hinged on the wrong side (ajar campaign seed 323, episode 11:
        the opening stopped at the arm's reach at 78 deg, and the leaf attempt found nothing to
        push)."""
        last = self.input_or_none("last")
        if last is None or last.opens != "push" or not self.get_input("push_leaf") or self.last_frame is None:
            return None
        closed = last.closed()
        radius = float(np.linalg.norm((closed.p_handle_world - closed.p_hinge_world)[:2])) + self.LAST_LEAF_BEYOND
        found = leaf_about_hinge(self.last_frame, closed.p_hinge_world, closed.latch_dir_world, closed.n_open_world, radius,
                                 face_offset=self.LEAF_THICKNESS)
        if found is None:
            return None
        low = max(float(self.get_input("leaf_above")), self.LAST_LEAF_MIN_DEG)
        if not low <= found.angle_deg <= self.LAST_LEAF_MAX_DEG:
            self.event(f"no handle seen; the leaf found {found.angle_deg:.0f} deg open about the hinge measured "
                       f"before: not pushed from there ({low:.0f}-{self.LAST_LEAF_MAX_DEG:.0f} deg)")
            return None
        turned = closed.turned_open(math.radians(found.angle_deg))
        self.event(f"no handle seen: the leaf found {found.angle_deg:.0f} deg open about the hinge measured before "
                   f"({found.inliers} depth points on it): pushing it open by its leaf")
        # The robot's face: a push door's hinge point lies on the leaf's far face.
        n_robot = -turned.n_open_world
        return _leaf_push_target(turned.spindle_world, turned.p_hinge_world + self.LEAF_THICKNESS * n_robot, n_robot,
                                 turned.p_hinge_world, turned.lever_dir_world, turned.handle_length, turned.initial_angle)


class DoorwayClear(RobotBehaviour):
    """Condition: SUCCESS when the door ``door`` (a DoorEstimate, measured with its handle: a
    leaf ajar is measured against the map, which gives its doorway) stands open, as the wrist
    camera sees it now. A push door: its leaf found about the measured hinge PUSH_OPEN_DEG or
    more open (:func:`dora_bt.perception.ajar.leaf_about_hinge`), or PUSH_OPEN_SEEN_DEG with
    ``min_clear`` of the doorway seen through. Otherwise, and where the leaf's points do not show
    it: through its doorway over ``min_clear`` of it (about 85 deg at 0.9 seen square on:
    :func:`dora_bt.perception.ajar.doorway_seen_through`), or its leaf found turned ``open_deg``
    or more from the map's wall, an edge by the doorway's hinge (a pulled leaf stands on the
    robot's side, between the camera and the doorway). FAILURE when it stands less open, or the
    doorway is not in view.

    A push door left ajar swings away from a hand that reaches for its lever: a grasp missed
    twice pushed two leaves open to 106 and 110 deg, and the mission failed on the door it had
    opened (ajar campaign seed 319, episodes 6 and 30); a pull door opened to 92 deg lost its
    grasp on the way to 95, and the regrasp refused a leaf '90 deg open' (episode 11).
    ``open_door.xml`` looks before it tries again."""

    NODE_TYPE = "Condition"
    INPUT_PORTS = {
        "door": PortInformation(data_type=perception.DoorEstimate, description="the door (DoorEstimate, world)"),
        "min_clear": parameter(float, 0.9, "the share of the doorway seen through that counts as open"),
        "open_deg": parameter(float, 87.0, "a leaf turned this far from its wall (deg) stands open"),
    }
    OUTPUT_PORTS: dict = {}
    MIN_SEEN = 0.5  # of the doorway's samples in view with a depth return
    HINGE_NEAR = 0.35  # m: the open leaf's edge from the doorway's hinge
    # A push door's leaf, where its depth points show it about the measured hinge, stands open
    # from PUSH_OPEN_DEG, or from PUSH_OPEN_SEEN_DEG with ``min_clear`` of its doorway seen through.
    # The doorway seen through alone is no measure of a push leaf's angle: from the stand-off,
    # 73-100 % of a doorway was seen through at 84 deg and 59-100 % at 90, depending on the view
    # (four views, turned in the simulator). The angle about the hinge reads about 1 deg low
    # (tests/test_ajar.py).
    PUSH_OPEN_DEG, PUSH_OPEN_SEEN_DEG = 89.0, 85.0
    LEAF_BEYOND = 0.05  # m searched beyond the door's width
    CLEAR_AGREE = 0.35  # of the doorway seen through beyond what the leaf found would leave

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self.detector = perception.GeometricDoorDetector()

    def update(self) -> Status:
        door = self.input_or_none("door")
        if door is None:
            self.feedback_message = "no door estimate"
            return Status.FAILURE
        self.robot.command_base(0.0, 0.0)
        grid = self.robot.static_map()
        center, normal = np.asarray(door.center, dtype=float), np.asarray(door.normal, dtype=float)
        ajar = measure_ajar(door, grid) if door.hinge_index is not None else None
        if ajar is not None and ajar.opens is not None:
            center, normal = ajar.doorway_center, ajar.wall_normal
        frame = self.robot.rgbd()
        view = doorway_seen_through(frame, center, normal, door.width, door.height)
        if door.opens == "push" and door.hinge_point is not None:
            about = self._push_leaf_angle(frame, door, center, normal)
            # A leaf a deg open hides about cos a of its doorway: what is found about the hinge
            # of a doorway seen through much more than that is not the leaf (a leaf pushed to 102
            # deg hid behind its jamb, and the casing beyond read 5 deg: seed 345, episode 28).
            if about is not None and view.seen >= self.MIN_SEEN and \
                    view.clear > 1.0 - math.cos(math.radians(min(about.angle_deg, 90.0))) + self.CLEAR_AGREE:
                self.event(f"{view.clear:.0%} of the doorway seen through: what stands {about.angle_deg:.0f} deg "
                           f"about its hinge is not the leaf")
                about = None
            if about is not None:
                # Far open, a push leaf hides behind its jamb and reads short (88 deg for one at 110:
                # seed 345, episode 32): with the doorway seen through, a few degrees less will do.
                open_ = about.angle_deg >= self.PUSH_OPEN_DEG or (
                    about.angle_deg >= self.PUSH_OPEN_SEEN_DEG and view.clear >= float(self.get_input("min_clear")))
                self.feedback_message = (f"the leaf found {about.angle_deg:.0f} deg open about its hinge: "
                                         f"{'the door stands open' if open_ else 'not open yet'}")
                self.event(self.feedback_message)
                return Status.SUCCESS if open_ else Status.FAILURE
        turned = self._open_leaf(frame, grid, door)
        if turned is not None:
            self.event(f"the leaf turned {turned:.0f} deg from its wall: the door stands open")
            return Status.SUCCESS
        if view.seen < self.MIN_SEEN:
            self.feedback_message = f"the doorway not in view ({view.seen:.0%} of it)"
            return Status.FAILURE
        clear = view.clear >= float(self.get_input("min_clear"))
        self.feedback_message = (f"{view.clear:.0%} of the doorway seen through: "
                                 f"{'the door stands open' if clear else 'the leaf is in the way'}")
        self.event(self.feedback_message)
        return Status.SUCCESS if clear else Status.FAILURE

    def _push_leaf_angle(self, frame, door, center: np.ndarray, normal: np.ndarray):
        """A push door's leaf about its measured hinge (:func:`leaf_about_hinge`), or None where
        its depth points do not show it. ``center`` and ``normal``: the doorway's middle and its
        wall's normal (either way)."""
        hinge = np.asarray(door.hinge_point, dtype=float)
        n_view = np.asarray(normal, dtype=float).copy()
        n_view[2] = 0.0
        if float((frame.T_world_camera[:3, 3] - center)[:2] @ n_view[:2]) < 0:
            n_view = -n_view  # towards the camera
        latch = (np.asarray(center, dtype=float) - hinge)[:2]
        latch = latch - float(latch @ n_view[:2]) * n_view[:2] / float(n_view[:2] @ n_view[:2])
        if not np.linalg.norm(latch) > 0.1:
            return None
        return leaf_about_hinge(frame, hinge, latch, -n_view[:2], float(door.width) + self.LEAF_BEYOND,
                                face_offset=EstimatorConfig.thickness_prior)

    def _open_leaf(self, frame, grid, door) -> float | None:
        """The turn (deg) of a leaf in ``frame`` turned ``open_deg`` or more from the map's wall
        with an edge within HINGE_NEAR of ``door``'s hinge; None where none is."""
        if door.hinge_point is None:
            return None
        hinge = np.asarray(door.hinge_point, dtype=float)[:2]
        wall = wall_near(grid, hinge)
        if wall is None:
            return None
        for det in self.detector.detect(frame):
            leaf = perception.estimate_door_from_detection(frame, det)
            if leaf is None:
                continue
            near = min(float(np.linalg.norm(np.asarray(e, dtype=float)[:2] - hinge)) for e in leaf.edges)
            turn = leaf_turn_deg(leaf, wall)
            if near <= self.HINGE_NEAR and turn >= float(self.get_input("open_deg")):
                return turn
        return None


class LookAtHandle(RobotBehaviour):
    """From the stand-off, look at the lever close up and grasp what is seen.

    The hand moves (arm only) to where the wrist camera looks at the lever from ``distance``
    m, straight along the door's normal or, where the arm cannot reach that, a little nearer
    along the way from the base to the lever (at most 45 deg off the normal); ``frames``
    frames are fused
    (:func:`dora_bt.perception.estimate_handle`), and ``corrected`` is ``target`` moved by
    as much as the lever's middle moved from where it was measured (the robot's frame
    drifted on the way: wheel slip; or the view from afar put the bar off the face). A
    pull door's target moves only when the shift is ``PULL_APPLY_M`` or more. The hand then goes back to where it was.
    :class:`DetectHandle` measured the lever from 2.5 m;
    the wrist camera at the stand-off sees only the leaf. A lever not found, or found more
    than ``max_shift`` m from where it was expected, leaves ``target`` as it was.

    Both trees run it between ``NavigateToHandle`` and ``Grasp`` (``target="{target}"
    door="{door_close}" corrected="{target}"``). It once left them: on the clean campaign
    the look's arm motion made marginal pulls trip the force limit near 80 deg (6 of the
    first 76 episodes failed), which was the UR10's wrist singularity
    (:data:`dora_bt.world.motion.BAR_ROLL_COST` lets the whole-body IK pass it). With both
    the first 100 clean episodes open; rerun on the fault campaign's 10 wheel-slip
    episodes, 8 open with it and 7 without."""

    INPUT_PORTS = {
        "target": PortInformation(data_type=DoorTarget, description="DoorTarget to check"),
        "door": PortInformation(data_type=perception.DoorEstimate, description="the DoorEstimate target came from"),
        "distance": parameter(float, 0.42, "the camera's distance from the lever (m)"),
        "frames": parameter(int, 3, "frames to fuse"),
        "max_shift": parameter(float, 0.15, "a lever seen farther than this from the target's is not taken (m)"),
    }
    OUTPUT_PORTS = {
        "corrected": PortInformation(data_type=DoorTarget, required=False, description="target, with the lever as seen close up"),
    }
    PULL_APPLY_M = 0.015  # m: a pull door's target moves only when the lever is this far off (drift)

    def initialise(self) -> None:
        from .. import skills

        self._target = self.input_or_none("target")
        self._door = self.input_or_none("door")
        self._frames_wanted = int(self.get_input("frames"))
        self._distance = float(self.get_input("distance"))
        self._max_shift = float(self.get_input("max_shift"))
        self._seen: list = []
        self._taken = 0
        self._move = None
        self._homing: float | None = None
        self._corrected = None
        if self._target is None or self._door is None:
            return
        t = self._target
        middle = t.spindle_world + t.lever_dir_world * t.handle_length / 2
        normal = -np.array([t.n_robot_world[0], t.n_robot_world[1], 0.0])
        normal /= np.linalg.norm(normal)
        # Along the way from the base to the lever, no more than 45 deg off the normal: the
        # pull stand-off stands 45 deg off it, and straight along it the arm fell 7 cm short
        # (the push stand-off, in the doorway, reaches only the straight look).
        towards = np.array([*(middle[:2] - self.robot.odometry().xy), 0.0])
        towards /= np.linalg.norm(towards)
        if towards @ normal < np.cos(np.radians(45.0)):
            side = towards - (towards @ normal) * normal
            towards = normal + side / max(np.linalg.norm(side), 1e-9)
            towards /= np.linalg.norm(towards)
        frame = self.robot.rgbd()
        self._T_before = self.robot.hand_pose()
        T_cam_hand = np.linalg.inv(np.linalg.inv(self._T_before) @ frame.T_world_camera)
        y = np.array([0.0, 0.0, -1.0])
        self._looks = []
        for z, distance in ((normal, self._distance), (towards, self._distance - 0.03), (towards, self._distance - 0.08)):
            T_cam = np.eye(4)
            T_cam[:3, :3] = np.column_stack([np.cross(y, z), y, z])
            T_cam[:3, 3] = middle - z * distance
            self._looks.append(T_cam @ T_cam_hand)
        self._skills = skills
        self._next_look()

    def _next_look(self) -> bool:
        if not self._looks:
            return False
        self._move = self._skills.MoveHand(self._looks.pop(0), tol_m=0.01, tol_rad=0.03, settle_s=0.2, timeout=5.0)
        self._move.start(self.robot)
        return True

    def _keep(self, why: str) -> Status:
        self.event(why)
        return self._home(self._target)

    def _home(self, corrected) -> Status:
        """Back to the hand's pose before the look (arm only), so that the grasp starts
        from the posture it would have started from. (Not command_arm_home: in the
        joint-space move home, 18 of the first 131 clean episodes' pulls then tripped the
        force limit near 80 deg.)"""
        self._corrected = corrected
        self._move = self._skills.MoveHand(self._T_before, tol_m=0.01, tol_rad=0.03, settle_s=0.1, timeout=5.0)
        self._move.start(self.robot)
        self._homing = self.robot.time
        return Status.RUNNING

    def update(self) -> Status:
        if self._target is None or self._door is None:
            self.feedback_message = "no target or door on the blackboard"
            return Status.FAILURE
        if self._move is not None and self._homing is None:
            result = self._move.poll(self.robot)
            if result.status == self._skills.RUNNING:
                self.feedback_message = f"looking at the lever: {result.message}"
                return Status.RUNNING
            self._move = None
            if result.status == self._skills.FAILURE:
                if self._next_look():
                    return Status.RUNNING
                return self._keep(f"the arm could not look at the lever ({result.message}): target as measured")
        if self._homing is not None:
            result = self._move.poll(self.robot)
            if result.status == self._skills.RUNNING:
                self.feedback_message = f"hand back to where it was: {result.message}"
                return Status.RUNNING
            self._move = None
            self._set_output("corrected", self._corrected)
            return Status.SUCCESS
        frame = self.robot.rgbd()
        self._taken += 1
        handle = perception.estimate_handle(dataclasses.replace(frame, depth=fill_speckle_holes(frame.depth)), self._door)
        if handle is not None:
            self._seen.append(handle)
        if self._taken < self._frames_wanted:
            self.feedback_message = f"frame {self._taken}/{self._frames_wanted}"
            return Status.RUNNING
        if not self._seen:
            return self._keep("lever not found close up: target as measured")
        handle = perception.fuse_handle_estimates(self._seen).estimate
        t = self._target
        middle = t.spindle_world + t.lever_dir_world * t.handle_length / 2
        shift = handle.grasp_point - middle
        if np.linalg.norm(shift) > self._max_shift:
            return self._keep(f"lever seen {np.linalg.norm(shift) * 100:.0f} cm from where it was measured: "
                              f"not taken, target as measured")
        n = np.array([t.n_open_world[0], t.n_open_world[1], 0.0])
        n /= np.linalg.norm(n)
        along = np.cross([0.0, 0.0, 1.0], n)
        # The target moves by as much as the lever's middle did; its length and direction
        # stay as measured from afar. Taken from the close, oblique view of the pull
        # stand-off, they made 5 of the first 131 clean pulls trip the force limit near
        # 80 deg, which open with the target merely moved.
        if t.opens == "pull" and np.linalg.norm(shift) < self.PULL_APPLY_M:
            # A pull door's grasp from afar is good (980 of 1000 clean episodes opened); with
            # the look's few mm of correction, 5 of the first 76 failed near 80 deg.
            return self._keep(f"lever close up within {np.linalg.norm(shift) * 1000:.0f} mm of where it was measured "
                              f"(pull door): target as measured")
        T = np.eye(4)
        T[:3, 3] = shift
        corrected = t.moved(T)
        self.event(f"lever close up: its middle {shift @ along * 1000:+.0f} mm along the door, "
                   f"{shift[2] * 1000:+.0f} mm up, {shift @ n * 1000:+.0f} mm off the face from where it was "
                   f"measured (seen {handle.length * 100:.1f} cm long, measured {t.handle_length * 100:.1f})")
        return self._home(corrected)

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self._move is not None and self.robot is not None:
            self._move.abort(self.robot)
