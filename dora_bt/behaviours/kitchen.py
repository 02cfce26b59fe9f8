"""Kitchen behaviours: look at a cabinet front, drive to it, grasp its handle and open it
(a drawer or a cabinet door, :class:`dora_bt.skills.articulated.OpenFront`).

The mission names its target with ``hint``: a rough point (a few cm) on the target
front's handle, as a person pointing at it or a semantic map would give it; everything
the motion uses (the face, the handle, the kind of front, the hinge) the robot measures
itself (:mod:`dora_bt.perception.fronts`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from py_trees.ports import PortInformation

from .. import skills
from ..control import AdaptiveConfig
from ..control.adaptive import scaled_to_radius
from ..errors import DoraError
from ..navigation import clearance_map
from ..perception.fronts import FrontEstimate, classify_front, estimate_front
from ..perception.holes import fill_speckle_holes
from ..skills.articulated import FrontTarget, OpenFront as OpenFrontSkill, ReleaseFront as ReleaseFrontSkill
from ..skills.articulated import front_standoff_base_pose, look_pose
from ..skills.target import DoorTarget, standoff_base_pose
from .base import RobotBehaviour, Status, parameter
from .manipulation import ForceSkillChain, SkillChain
from .navigation import Navigate

_HINT = PortInformation(data_type=np.ndarray, required=False,
                        description="a rough point (world, m) on the target front's handle: the mission's pointer")
_FRONT = {"target": PortInformation(data_type=FrontTarget, description="the front as measured (FrontTarget)")}

HINGE_LAW_ALPHA = 0.0005  # m/(N s): the hinge law's loop gain on the lid (bench hinge-offset's LID_ALPHA)
LOOK_BASE_M = 1.4  # m: the base's centre from the hint when looking at it (the camera 0.6 m ahead of it)
LOOK_CAMERA_OUT, LOOK_CAMERA_UP = 0.8, 0.35  # m: the camera's place, out from the hint and above it
# A second look, from farther out, when the first did not show both of the front's vertical
# seams: a 0.6 m door's hinge edge stands 0.5 m from its handle, beyond the first view's
# half width (0.42 m at 0.8 m).
LOOK_AGAIN_OUT, LOOK_AGAIN_UP = 1.15, 0.45
STANDOFF_MAX_OUT = 0.3  # m: how far a stand-off inside the map's margin moves out along the front's normal


def _towards_robot(robot, p_world) -> np.ndarray:
    d = np.array([*(robot.odometry().xy - np.asarray(p_world, dtype=float)[:2]), 0.0])
    return d / max(np.linalg.norm(d), 1e-9)


def hinge_target(front: FrontTarget) -> DoorTarget:
    """A hinged front as the hinge law's DoorTarget: a pull "door" with no latch, its bar
    along the front towards the hinge (as :meth:`dora_bt.world.sim.GroundTruth.lid`'s)."""
    to_hinge = front.p_hinge_world - front.p_handle_world
    to_hinge = to_hinge - (to_hinge @ front.n_out_world) * front.n_out_world
    to_hinge[2] = 0.0
    return DoorTarget(front.p_handle_world, to_hinge / max(np.linalg.norm(to_hinge), 1e-9), front.n_out_world,
                      front.p_hinge_world, "pull", front.handle_length)


def front_target(est: FrontEstimate) -> FrontTarget:
    """The FrontTarget of a measured front (a front of unknown kind is taken for a drawer:
    the law finds the joint from the motion either way)."""
    kind = est.kind or "drawer"
    return FrontTarget(p_handle_world=est.p_handle, bar_dir_world=est.bar_dir, n_out_world=est.normal, kind=kind,
                       p_hinge_world=est.p_hinge if kind == "cabinet_door" else None,
                       handle_length=float(np.clip(est.length, 0.03, 0.5)),
                       front_size=(est.width or 0.0, 0.0))


class NavigateToFront(Navigate):
    """Drive to look at the front ``hint`` points at (``mode="look"``: the base
    ``LOOK_BASE_M`` m from it, facing it), or to the stand-off for opening ``target``
    (``mode="standoff"``, :func:`dora_bt.skills.articulated.front_standoff_base_pose`;
    ``mode="hinge"``: a hinged front's for the hinge law, a pull door's,
    :func:`dora_bt.skills.standoff_base_pose`, where ``bench hinge-offset --object lid``
    parks)."""

    INPUT_PORTS = {
        "hint": _HINT,
        "target": PortInformation(data_type=FrontTarget, required=False, description="the front as measured"),
        "mode": parameter(str, "standoff", "'look' (at the hint), 'standoff' (to open target) or 'hinge' (to "
                                             "open a hinged target under the hinge law)"),
        "timeout": parameter(float, 60.0, "give up after this long (s of robot time)"),
    }
    OUTPUT_PORTS = {"goal": PortInformation(data_type=tuple, required=False, description="(x, y, yaw) base goal")}

    def read_settings(self) -> None:
        self.timeout = float(self.get_input("timeout"))
        self.mode = str(self.get_input("mode"))

    def initialise(self) -> None:
        self.read_settings()
        if self.mode == "look":
            self._error = ""
            hint = self.input_or_none("hint")
            if hint is None:
                self._follower, self._error = None, "no hint on the blackboard"
                return
        super().initialise()

    def input_or_none(self, port: str):
        if port == "target" and getattr(self, "mode", "standoff") == "look":
            return super().input_or_none("hint")
        return super().input_or_none(port)

    def goal_for(self, target, robot_xy) -> tuple[float, float, float]:
        if self.mode == "look":
            p = np.asarray(target, dtype=float)
            n = _towards_robot(self.robot, p)
            xy = p[:2] + n[:2] * LOOK_BASE_M
            return float(xy[0]), float(xy[1]), float(math.atan2(-n[1], -n[0]))
        if self.mode == "hinge" and target.p_hinge_world is not None:
            return standoff_base_pose(hinge_target(target))
        return self._clear_of_the_map(front_standoff_base_pose(target), target.n_out_world)

    def _clear_of_the_map(self, pose, n_out, step: float = 0.02, max_out: float = STANDOFF_MAX_OUT):
        """``pose`` moved out along the front's normal until the planner can reach it (the
        base's clearance on the static map): a wall cabinet's handle stands behind the base
        units' face, so its stand-off can fall inside the counter's margin."""
        grid = self.robot.static_map()
        clear = clearance_map(grid)
        need = self.robot.dims.base_radius + 0.05  # plan_base_path's clearance on the way
        n = np.asarray(n_out, dtype=float)[:2]
        for k in range(int(round(max_out / step)) + 1):
            xy = np.asarray(pose[:2]) + n * (k * step)
            i, j = grid.cell_of(xy)
            if 0 <= i < clear.shape[0] and 0 <= j < clear.shape[1] and clear[i, j] >= need:
                return float(xy[0]), float(xy[1]), pose[2]
        return pose  # the planner says why


class DetectFront(RobotBehaviour):
    """Look at the front ``hint`` points at (the arm turns the wrist camera onto it from
    ``LOOK_CAMERA_OUT`` m out and ``LOOK_CAMERA_UP`` m above), average the depth of
    ``frames`` frames (the robot still), and measure the front whose handle is nearest the
    hint: SUCCESS with ``target`` (a FrontTarget) and ``front`` (the FrontEstimate), after
    the arm has gone home; FAILURE when no handle is found near the hint."""

    INPUT_PORTS = {
        "hint": _HINT,
        "frames": parameter(int, 3, "frames whose depth is averaged"),
        "faces": parameter(int, 1, "vertical planes tried in turn for the one the hinted handle stands off"),
        "face_within": parameter(float, 0.0, "fit the face to the depth within this many m of the hint only "
                                             "(0: the whole view)"),
        "min_handle": parameter(float, 0.06, "the shortest handle bar (m)"),
        "edges": parameter(str, "seams", "the front's sides: 'seams' (between fronts in a row, by colour) or "
                                         "'outline' (where its face's depth ends: a front on its own, a box's lid)"),
    }
    OUTPUT_PORTS = {
        "target": PortInformation(data_type=FrontTarget, required=False, description="the front (FrontTarget)"),
        "front": PortInformation(data_type=FrontEstimate, required=False, description="the FrontEstimate"),
    }

    def initialise(self) -> None:
        self._hint = self.input_or_none("hint")
        self._frames_wanted = int(self.get_input("frames"))
        self._settings = dict(faces=int(self.get_input("faces")), min_handle=float(self.get_input("min_handle")),
                              edges=str(self.get_input("edges")),
                              face_within=float(self.get_input("face_within")) or None)
        if self._settings["edges"] not in ("seams", "outline"):
            raise DoraError(f"DetectFront edges must be 'seams' or 'outline', got {self._settings['edges']!r}")
        self._frames: list = []
        self._estimates: list = []
        self._phase = "look"
        self._move = None
        self._result = None
        if self._hint is None:
            return
        self._first = None
        self._look(LOOK_CAMERA_OUT, LOOK_CAMERA_UP)

    def _look(self, out: float, up: float, normal: np.ndarray | None = None) -> None:
        """Turn the camera onto the hint from ``out`` m out (along ``normal``, the measured
        face's, else towards the robot) and ``up`` m above it."""
        hint = np.asarray(self._hint, dtype=float)
        n = _towards_robot(self.robot, hint)
        if normal is not None:
            n = np.array([normal[0], normal[1], 0.0]) / max(float(np.linalg.norm(normal[:2])), 1e-9)
        frame = self.robot.rgbd()
        T = look_pose(self.robot.hand_pose(), frame.T_world_camera, hint, hint + n * out + np.array([0.0, 0.0, up]))
        self._move = skills.MoveHand(T, tol_m=0.01, tol_rad=0.03, settle_s=0.2, timeout=6.0)
        self._move.start(self.robot)
        self._phase, self._frames = "look", []

    def update(self) -> Status:
        if self._hint is None:
            self.feedback_message = "no hint on the blackboard"
            return Status.FAILURE
        if self._phase == "look":
            r = self._move.poll(self.robot)
            if r.status == skills.RUNNING:
                self.feedback_message = f"turning the camera to the front: {r.message}"
                return Status.RUNNING
            if r.status == skills.FAILURE:
                self.event(f"camera not quite where asked ({r.message}): looking from there")
            self._phase = "frames"
        if self._phase == "frames":
            self.robot.command_base(0.0, 0.0)
            frame = self.robot.rgbd()
            self._frames.append(dataclasses.replace(frame, depth=fill_speckle_holes(frame.depth)))
            if len(self._frames) < self._frames_wanted:
                self.feedback_message = f"frame {len(self._frames)}/{self._frames_wanted}"
                return Status.RUNNING
            depth = np.stack([f.depth for f in self._frames])
            valid = (depth > 0).all(axis=0)
            mean = np.where(valid, depth.mean(axis=0), 0.0).astype(np.float32)
            frame = dataclasses.replace(self._frames[-1], depth=mean)
            if self._first is not None:
                # The handle as measured close up; the kind, the hinge and the edges from afar.
                if self._settings["edges"] == "seams":
                    kind, hinge, edges = classify_front(frame, None, self._first.p_handle)
                else:  # the face the handle stands off, as on the first look (not the wall behind)
                    again = estimate_front(frame, self._first.p_handle, max_hint_m=0.05, **self._settings)
                    kind, hinge, edges = ((again.kind, again.p_hinge, again.front_s) if again is not None
                                          else (None, None, (None, None)))
                est = dataclasses.replace(self._first, kind=kind, p_hinge=hinge, front_s=edges)
                if kind is None:
                    self.event(f"front's edges still not both in view (seams at {edges}): taken for a drawer")
            else:
                est = estimate_front(frame, self._hint, **self._settings)
            if self._first is None and est is not None and est.kind is None:
                # A seam out of view, or hidden behind the next front's edge in an oblique view:
                # look again from farther out, square on to the face as measured, for the
                # front's edges only.
                self._first = est
                self.event(f"front's edges not both in view (seams at {est.front_s}): looking again from farther out, "
                           "square on")
                self._look(LOOK_AGAIN_OUT, LOOK_AGAIN_UP, normal=est.normal)
                return Status.RUNNING
            self._result = est
            self.robot.command_arm_home()
            self._phase = "home"
            self._t_home = self.robot.time
        if self._phase == "home":
            moving = float(np.max(np.abs(self.robot.joint_state().velocity)))
            if (self.robot.time - self._t_home < 0.5 or moving > 0.01) and self.robot.time - self._t_home < 8.0:
                self.feedback_message = "arm going home"
                return Status.RUNNING
        est = self._result
        if est is None:
            self.feedback_message = "no handle found near the hint"
            self.event(self.feedback_message)
            return Status.FAILURE
        target = front_target(est)
        self._set_output("target", target)
        self._set_output("front", est)
        p = est.p_handle
        kind = est.kind or "unknown (taken for a drawer)"
        width = f"{est.width:.2f} m wide" if est.width else "width not measured"
        self.event(f"front: {kind}, {width}, handle at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, {est.length * 100:.0f} cm"
                   + (f", hinge {target.radius:.2f} m from it" if target.kind == "cabinet_door" else ""))
        return Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self._move is not None and self.robot is not None:
            self._move.abort(self.robot)


class GraspFront(SkillChain):
    """Pre-grasp in front of the front's bar, move in, close; FAILURE on a miss, after
    opening the gripper and backing off."""

    INPUT_PORTS = {**_FRONT, "pregrasp_distance": parameter(float, 0.15, "pre-grasp stand-off in front of the bar (m)")}
    OUTPUT_PORTS: dict = {}

    def make_skills(self):
        target = self.get_input("target")
        return [skills.ApproachPreGrasp(target, distance=float(self.get_input("pregrasp_distance")), yaw=0.0,
                                        width=target.pregrasp_width),
                skills.MoveIn(target, yaw=0.0), skills.Grasp()]

    def update(self) -> Status:
        status = super().update()
        if status == Status.FAILURE and self._chain:
            skills.Release().start(self.robot)
        return status


class OpenFront(ForceSkillChain):
    """Open the grasped front: a drawer to its stop, a cabinet door to ``target_angle_deg``,
    the joint estimated from the hand's path (:class:`dora_bt.skills.articulated.OpenFront`);
    on the force limit or a lost grasp it lets go and fails. ``joint`` gets the law's
    verdict (``"prismatic"`` or ``"revolute"``).

    ``law="hinge"``: a small hinged front whose hinge perception measured (the thesis's box
    lid) opens under the thesis's hinge law instead (:class:`dora_bt.skills.AdaptiveOpen`,
    the arm alone, its gains scaled to the measured radius, loop gain ``alpha``), as
    ``dora-bt bench hinge-offset --object lid`` opens it: on the 0.12 m lid the joint law's
    set-point swung the grasp +-40 N at 5 Hz (peaks 57-75 N, one 89 N)."""

    INPUT_PORTS = {
        **_FRONT,
        "force_limit": parameter(float, 80.0, "let go and fail above this hand force (N)"),
        "target_angle_deg": parameter(float, 90.0, "open a door to this angle (deg)"),
        "law": parameter(str, "joint", "'joint' (the law for an unknown joint) or 'hinge' (the thesis's, about "
                                       "the measured hinge: a small front, the lid)"),
        "alpha": parameter(float, HINGE_LAW_ALPHA, "law='hinge': the loop gain (m/(N s))"),
    }
    OUTPUT_PORTS = {"joint": PortInformation(data_type=str, required=False, description="the joint the law found")}

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self.joint_kind = None

    def make_skills(self):
        self.joint_kind = None
        target = self.get_input("target")
        force_limit = float(self.get_input("force_limit"))
        angle = math.radians(float(self.get_input("target_angle_deg")))
        law = str(self.get_input("law"))
        if law not in ("joint", "hinge"):
            raise DoraError(f"OpenFront law must be 'joint' or 'hinge', got {law!r}")
        if law == "hinge":
            if target.p_hinge_world is None:
                raise DoraError("OpenFront law='hinge' needs a hinged front (perception found a drawer)")
            config = dataclasses.replace(scaled_to_radius(AdaptiveConfig(), target.radius),
                                         alpha=float(self.get_input("alpha")))
            return [skills.AdaptiveOpen(hinge_target(target), config=config, force_limit=force_limit,
                                        target_angle=angle, base="fixed")]
        return [OpenFrontSkill(target, force_limit=force_limit, target_angle=angle)]

    def on_poll(self, skill, result) -> None:
        super().on_poll(skill, result)
        if result.done:
            self.joint_kind = getattr(skill, "joint_kind", "revolute" if result.status == skills.SUCCESS else None)
            self._set_output("joint", self.joint_kind or "")


class ReleaseFront(SkillChain):
    """Open the fingers and back off along the approach axis, the whole body moving
    (:class:`dora_bt.skills.articulated.ReleaseFront`)."""

    INPUT_PORTS = {"backoff": parameter(float, 0.1, "back off along the approach axis (m)")}
    OUTPUT_PORTS: dict = {}

    def make_skills(self):
        return [ReleaseFrontSkill(backoff=float(self.get_input("backoff")))]
