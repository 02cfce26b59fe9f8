r"""Door opening as non-blocking skills on the :class:`dora_bt.interface.Robot`.

Each step of the motion is a :class:`Skill`: ``start(robot)`` commands it,
``poll(robot)`` never blocks: it reads the robot, at most moves a persisting set-point
along (the gripper's closing ramp, the lever's arc) and returns a :class:`SkillResult`
(``"running"``, ``"success"`` or ``"failure"``); ``abort(robot)`` stops it safely.
A py_trees behaviour maps ``initialise -> start``, ``update -> poll`` and
``terminate(INVALID) -> abort``. Skills never see the simulator's ground truth:
they get a :class:`DoorTarget` (filled from perception) and the robot's own sensors.

The steps, in order (:func:`door_opening_skills`)::

    ApproachPreGrasp  hand ``pregrasp_distance`` in front of the bar, fingers open
    MoveIn            hand onto the bar (the hand frame's origin on the bar's axis)
    Grasp             close; a miss is an (almost) empty-closed final width
    Unlatch           turn the lever down along its arc about the spindle
    AdaptiveOpen      the adaptive arc (dora_bt.control) at 100 Hz in the robot's loop,
                      the base following (AdaptiveOpen's ``base`` option)
    Release           open the fingers and back off along the approach axis

Grasp frame (interface conventions): hand z = approach = into the door face on the
robot's side, hand y = the fingers' closing axis = world down (the wrist camera then
sits above the housing), hand x = y x z, along the bar; for push doors the hand is
yawed 15-40 deg about the vertical (:func:`resolve_grasp_yaw`) so that the arm clears
the latch-side jamb as it follows the handle through the doorway.

Lever kinematics. The bar turns about the spindle axis (the leaf normal). With
``l`` the unit bar direction (spindle -> free end) and ``a = z_world x l``, a turn of
``theta`` (free end down) moves the grasp point to
``p_spindle + R_a(theta) (p_grasp - p_spindle)`` and turns the hand by the same
``R_a(theta)``: the gripper rolls with the lever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..control import (
    AdaptiveConfig,
    AdaptiveDoorController,
    ButterworthLowPass,
    ControlError,
    ControlOutput,
    ForceTare,
    GraspMonitor,
    GraspState,
)
from ..errors import InvalidSpec
from ..interface import Robot, Wrench

RUNNING, SUCCESS, FAILURE = "running", "success", "failure"
Z_WORLD = np.array([0.0, 0.0, 1.0])
GRIPPER_OPEN = 0.11  # m, the RG2's full stroke (clipped by the robot anyway)
# rad, see DoorTarget.grasp_pose and resolve_grasp_yaw; push doors by the side the latch
# edge is on, seen by the robot facing the door
DEFAULT_GRASP_YAW = {"pull": 0.0, "push_latch_right": math.radians(40.0), "push_latch_left": math.radians(20.0)}


@dataclass(frozen=True)
class SkillResult:
    """What one poll concluded: ``status`` is ``"running"``, ``"success"`` or ``"failure"``."""

    status: str
    message: str = ""

    def __post_init__(self):
        if self.status not in (RUNNING, SUCCESS, FAILURE):
            raise InvalidSpec("SkillResult", "status", self.status, "'running', 'success' or 'failure'")

    @property
    def done(self) -> bool:
        return self.status != RUNNING


def _unit(v, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.all(np.isfinite(v)) or n < 1e-9:
        raise InvalidSpec("DoorTarget", name, v, "a finite non-zero 3-vector")
    return v / n


@dataclass(frozen=True, eq=False)
class DoorTarget:
    """The door as the robot believes it to be (world frame, m; from perception).

    ``p_handle_world``: the grasp point on the bar on the robot's side (bar axis).
    ``lever_dir_world``: unit, along the bar from the spindle to its free end.
    ``n_open_world``: unit leaf normal pointing to the side the door opens towards
    (towards the robot for a pull door, away from it for a push door).
    ``p_hinge_world``: any point on the (vertical) hinge axis.
    ``opens``: ``"pull"`` or ``"push"``. ``handle_length`` (m): the bar's length; the
    spindle is taken at ``p_handle - lever_dir * handle_length / 2`` unless
    ``p_spindle_world`` is given.
    """

    p_handle_world: np.ndarray
    lever_dir_world: np.ndarray
    n_open_world: np.ndarray
    p_hinge_world: np.ndarray
    opens: str
    handle_length: float = 0.13
    p_spindle_world: np.ndarray | None = None

    def __post_init__(self):
        if self.opens not in ("pull", "push"):
            raise InvalidSpec("DoorTarget", "opens", self.opens, "'pull' or 'push'")
        if not 0.02 <= self.handle_length <= 0.4:
            raise InvalidSpec("DoorTarget", "handle_length", self.handle_length, "in [0.02, 0.4] m")
        for name in ("p_handle_world", "p_hinge_world"):
            v = np.asarray(getattr(self, name), dtype=float).reshape(3)
            if not np.all(np.isfinite(v)):
                raise InvalidSpec("DoorTarget", name, v, "a finite 3-vector")
            object.__setattr__(self, name, v)
        n = _unit(self.n_open_world, "n_open_world")
        n = n - (n @ Z_WORLD) * Z_WORLD  # hinges are vertical: the normal is horizontal
        object.__setattr__(self, "n_open_world", _unit(n, "n_open_world"))
        object.__setattr__(self, "lever_dir_world", _unit(self.lever_dir_world, "lever_dir_world"))
        if self.p_spindle_world is not None:
            object.__setattr__(self, "p_spindle_world", np.asarray(self.p_spindle_world, dtype=float).reshape(3))

    @property
    def n_robot_world(self) -> np.ndarray:
        """Unit normal of the leaf face the robot stands in front of (points at the robot)."""
        return self.n_open_world if self.opens == "pull" else -self.n_open_world

    @property
    def approach_world(self) -> np.ndarray:
        """Hand z at the grasp: into the door face."""
        return -self.n_robot_world

    @property
    def latch_on_robot_left(self) -> bool:
        """True when the latch edge is to the robot's left as it faces the door face it
        stands in front of (seen from above)."""
        return bool(np.cross(Z_WORLD, self.approach_world) @ self.latch_dir_world > 0)

    @property
    def spindle_world(self) -> np.ndarray:
        if self.p_spindle_world is not None:
            return self.p_spindle_world.copy()
        return self.p_handle_world - self.lever_dir_world * self.handle_length / 2

    @property
    def latch_dir_world(self) -> np.ndarray:
        """Unit horizontal vector in the door plane from the hinge towards the handle."""
        d = self.p_handle_world - self.p_hinge_world
        d = d - (d @ Z_WORLD) * Z_WORLD
        d = d - (d @ self.n_open_world) * self.n_open_world
        return _unit(d, "p_hinge_world (on the handle's vertical)")

    def grasp_pose(self, yaw: float = 0.0) -> np.ndarray:
        """T_world_hand with the hand frame's origin on the grasp point (module docstring).

        ``yaw`` (rad) turns the hand about the vertical through the grasp point, the
        approach towards the latch edge for ``yaw > 0`` (the wrist then stays clear of
        the latch-side jamb); the pads still close vertically on the bar.
        """
        z = self.approach_world
        y = -Z_WORLD
        x = np.cross(y, z)
        R = np.column_stack([x / np.linalg.norm(x), y, z])
        sense = 1.0 if np.cross(z, self.latch_dir_world) @ Z_WORLD > 0 else -1.0
        T = np.eye(4)
        T[:3, :3] = _rotation(Z_WORLD, sense * yaw) @ R
        T[:3, 3] = self.p_handle_world
        return T

    def pregrasp_pose(self, distance: float = 0.15, yaw: float = 0.0) -> np.ndarray:
        """The grasp pose backed off ``distance`` m along its own approach axis."""
        T = self.grasp_pose(yaw)
        T[:3, 3] = self.p_handle_world - T[:3, 2] * distance
        return T


def resolve_grasp_yaw(target: DoorTarget, yaw: float | None = None) -> float:
    """``yaw`` (rad), or when ``None`` the default for the door (:data:`DEFAULT_GRASP_YAW`).

    The grasp skills resolve their yaw here, so that a caller that names none (the
    tree's behaviours) grasps as :func:`door_opening_skills` does. Pull doors: 0.
    Push doors, by the side the latch edge is on as the robot faces the door
    (:attr:`DoorTarget.latch_on_robot_left`), since the arm is not symmetric:

    * latch on the right: 40 deg. Below about 25 deg the forearm meets the latch-side
      casing at 20-40 deg of opening (square-on, the force limit trips or the hinge
      estimate runs away while the hand is stuck).
    * latch on the left: 20 deg. The wrist clears the casing with 0-40 deg on a good
      hinge estimate (with one 30 % short, 15 deg brushed it: 57 N), and yaw costs
      grip: the palm meets the bar obliquely and wedges it along its axis (35 kg
      leaf: 9 mm slip at 40 deg, 3.3 mm at 25, 1.7 mm at 20).
    """
    if yaw is not None:
        return float(yaw)
    if target.opens == "pull":
        return DEFAULT_GRASP_YAW["pull"]
    return DEFAULT_GRASP_YAW["push_latch_left" if target.latch_on_robot_left else "push_latch_right"]


def standoff_base_pose(target: DoorTarget, distance: float | None = None, lateral: float | None = None,
                       turn: float | None = None) -> tuple[float, float, float]:
    """Where to park the base (x, y, yaw) before opening ``target`` (for navigation;
    the skills do not drive there themselves).

    ``distance`` m from the handle along the door normal, ``lateral`` m beside it
    towards the latch edge (negative: towards the hinge), heading at the door and
    turned ``turn`` rad towards the latch edge. Defaults, found on the 0.9 m door:

    * pull: 0.94 m, -0.12 m, 45 deg. At 90 deg the pulled face looks away from the
      latch side, so the arm must end up round the leaf's free edge: facing the door
      diagonally, the base backs away along its heading as the leaf comes
      (:class:`AdaptiveOpen`'s base servo) and the arm reaches the handle from the
      hinge side of the free edge.
    * push: 0.85 m, base centred in the doorway (leaving the opened leaf and its
      lever room), facing straight through, so that it can follow into the doorway.
    """
    n = target.n_robot_world
    latch = target.latch_dir_world
    radius = float(np.linalg.norm((target.p_handle_world - target.p_hinge_world)[:2]))
    if target.opens == "pull":
        d, lat, tu = 0.94, -0.12, math.radians(45.0)
    else:
        d, lat, tu = 0.85, -((radius - 0.13) / 2 - 0.05), 0.0
    d = d if distance is None else distance
    lat = lat if lateral is None else lateral
    tu = tu if turn is None else turn
    p = target.p_handle_world + n * d + latch * lat
    heading = -n * math.cos(tu) + latch * math.sin(tu)
    return float(p[0]), float(p[1]), float(math.atan2(heading[1], heading[0]))


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` rad about unit ``axis``."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(translation m, rotation rad) between two poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    c = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1) / 2
    return dp, float(math.acos(max(-1.0, min(1.0, c))))


class Skill:
    """A non-blocking step of a manipulation task (see the module docstring).

    Subclasses implement :meth:`_start` and :meth:`_poll`; ``timeout`` (s of robot
    time) turns a step that never finishes into a failure (and aborts it).
    """

    name = "skill"
    timeout: float = 20.0

    def __init__(self):
        self.t_start: float | None = None
        self.result: SkillResult | None = None

    def start(self, robot: Robot) -> None:
        self.t_start = robot.time
        self.result = SkillResult(RUNNING, "started")
        self._start(robot)

    def poll(self, robot: Robot) -> SkillResult:
        if self.t_start is None:
            raise InvalidSpec(type(self).__name__, "state", "not started", "start(robot) before poll(robot)")
        if self.result is not None and self.result.done:
            return self.result
        result = self._poll(robot)
        if result.status == RUNNING and robot.time - self.t_start > self.timeout:
            self.abort(robot)
            result = SkillResult(FAILURE, f"{self.name}: timed out after {self.timeout:.1f} s ({result.message})")
        self.result = result
        return result

    def abort(self, robot: Robot) -> None:
        """Stop the motion: the arm holds its commanded posture and the base stops."""
        robot.stop()

    def _start(self, robot: Robot) -> None:
        raise NotImplementedError

    def _poll(self, robot: Robot) -> SkillResult:
        raise NotImplementedError


class MoveHand(Skill):
    """Move the hand to a fixed pose (rate-limited Cartesian set-point) and settle.

    Success once the measured hand is within ``tol_m``/``tol_rad`` of the goal for
    ``settle_s``; ``whole_body`` lets the base move too.
    """

    name = "move_hand"

    def __init__(self, T_world_hand: np.ndarray, *, whole_body: bool = False, tol_m: float = 0.005,
                 tol_rad: float = 0.03, settle_s: float = 0.1, timeout: float = 15.0):
        super().__init__()
        self.T_goal = np.asarray(T_world_hand, dtype=float).copy()
        self.whole_body, self.tol_m, self.tol_rad, self.settle_s = whole_body, tol_m, tol_rad, settle_s
        self.timeout = timeout
        self._since: float | None = None

    def _start(self, robot: Robot) -> None:
        self._since = None
        robot.command_hand(self.T_goal, whole_body=self.whole_body)

    def _poll(self, robot: Robot) -> SkillResult:
        dp, dr = _pose_error(robot.hand_pose(), self.T_goal)
        msg = f"{self.name}: {dp * 1e3:.1f} mm, {math.degrees(dr):.1f} deg from the goal"
        if dp <= self.tol_m and dr <= self.tol_rad:
            if self._since is None:
                self._since = robot.time
            if robot.time - self._since >= self.settle_s - 1e-9:
                return SkillResult(SUCCESS, msg)
        else:
            self._since = None
        return SkillResult(RUNNING, msg)


class ApproachPreGrasp(MoveHand):
    """Fingers open, hand ``distance`` m in front of the bar along the door normal."""

    name = "approach_pregrasp"

    def __init__(self, target: DoorTarget, distance: float = 0.15, yaw: float | None = None, **kwargs):
        kwargs.setdefault("tol_m", 0.01)
        super().__init__(target.pregrasp_pose(distance, resolve_grasp_yaw(target, yaw)), **kwargs)

    def _start(self, robot: Robot) -> None:
        robot.command_gripper(GRIPPER_OPEN)
        super()._start(robot)


class MoveIn(MoveHand):
    """From the pre-grasp pose straight onto the bar (fingers around it)."""

    name = "move_in"

    def __init__(self, target: DoorTarget, yaw: float | None = None, **kwargs):
        kwargs.setdefault("tol_m", 0.006)
        super().__init__(target.grasp_pose(resolve_grasp_yaw(target, yaw)), **kwargs)


class Grasp(Skill):
    """Close the fingers at ``close_speed`` m/s and judge the grasp from the final width.

    The commanded width ramps down to 0 (the RG2's full 40 N) at about the RG2's own
    finger speed: slamming the fingers shut from 110 mm drives a pad through the bar
    in the simulation. Success when the width has settled (moved less than
    ``settle_tol`` m over ``settle_s``) at ``min_width`` m or more: an empty gripper
    closes to about 0, the 19 mm bar stops it at 0.014-0.019 m (pad compliance).
    ``grasp_width`` holds the settled width.
    """

    name = "grasp"

    def __init__(self, min_width: float = 0.008, close_speed: float = 0.1, settle_s: float = 0.3,
                 settle_tol: float = 5e-4, timeout: float = 4.0):
        super().__init__()
        self.min_width, self.close_speed = min_width, close_speed
        self.settle_s, self.settle_tol, self.timeout = settle_s, settle_tol, timeout
        self.grasp_width: float | None = None
        self._w0 = 0.0
        self._ref: tuple[float, float] | None = None

    def _width_cmd(self, robot: Robot) -> float:
        return max(0.0, self._w0 - self.close_speed * (robot.time - self.t_start))

    def _start(self, robot: Robot) -> None:
        self._w0 = robot.gripper_width()
        self._ref = (robot.time, self._w0)
        robot.command_gripper(self._w0)

    def _poll(self, robot: Robot) -> SkillResult:
        w_cmd = self._width_cmd(robot)
        robot.command_gripper(w_cmd)
        w = robot.gripper_width()
        t_ref, w_ref = self._ref
        if w_cmd > 0 or abs(w - w_ref) > self.settle_tol:
            self._ref = (robot.time, w)
            return SkillResult(RUNNING, f"grasp: closing, width {w * 1e3:.1f} mm")
        if robot.time - t_ref < self.settle_s:
            return SkillResult(RUNNING, f"grasp: settling, width {w * 1e3:.1f} mm")
        self.grasp_width = w
        if w < self.min_width:
            robot.command_gripper(GRIPPER_OPEN)
            return SkillResult(FAILURE, f"grasp: missed, fingers closed to {w * 1e3:.1f} mm "
                                        f"(< {self.min_width * 1e3:.0f} mm)")
        return SkillResult(SUCCESS, f"grasp: holding at {w * 1e3:.1f} mm")


class Unlatch(Skill):
    """Turn the lever down by ``angle`` rad about the spindle axis at ``rate`` rad/s,
    the gripper rolling with it, and keep it pressed (the set-point persists).

    The lever's release angle is not known to the robot: ``angle`` (default 0.5 rad)
    is past the usual 0.35 rad and short of the lever's stop. ``T_pressed`` is the
    hand pose at the end of the turn (the start of the pull).
    """

    name = "unlatch"

    def __init__(self, target: DoorTarget, angle: float = 0.5, rate: float = 0.6, tol_m: float = 0.008,
                 yaw: float | None = None, timeout: float = 5.0):
        super().__init__()
        self.target, self.angle, self.rate, self.tol_m, self.timeout = target, angle, rate, tol_m, timeout
        self.yaw = resolve_grasp_yaw(target, yaw)
        self.T_grasp: np.ndarray | None = None
        self.T_pressed: np.ndarray | None = None
        self.lever_angle_cmd = 0.0

    def pose_at(self, theta: float) -> np.ndarray:
        tg = self.target
        axis = np.cross(Z_WORLD, tg.lever_dir_world)
        R = _rotation(axis, theta)
        s = tg.spindle_world
        T = np.eye(4)
        T[:3, :3] = R @ self.T_grasp[:3, :3]
        T[:3, 3] = s + R @ (self.T_grasp[:3, 3] - s)
        return T

    def _start(self, robot: Robot) -> None:
        # Start from the commanded grasp pose, not the measured one: the set-point is
        # where the bar is believed to be, the measurement sags under the lever spring.
        self.T_grasp = self.target.grasp_pose(self.yaw)
        self.T_pressed = self.pose_at(self.angle)
        self.lever_angle_cmd = 0.0
        robot.command_hand(self.T_grasp)

    def _poll(self, robot: Robot) -> SkillResult:
        self.lever_angle_cmd = min(self.angle, self.rate * (robot.time - self.t_start))
        robot.command_hand(self.pose_at(self.lever_angle_cmd))
        dp, _ = _pose_error(robot.hand_pose(), self.T_pressed)
        msg = f"unlatch: lever at {math.degrees(self.lever_angle_cmd):.0f} deg (cmd), {dp * 1e3:.1f} mm to go"
        if self.lever_angle_cmd >= self.angle and dp <= self.tol_m:
            return SkillResult(SUCCESS, msg)
        return SkillResult(RUNNING, msg)


@dataclass
class OpenTrace:
    """Per control tick (100 Hz) of :class:`AdaptiveOpen`, world frame, SI units."""

    t: list = field(default_factory=list)
    p_hand: list = field(default_factory=list)
    p_cmd: list = field(default_factory=list)
    p_hinge_est: list = field(default_factory=list)
    v_ref: list = field(default_factory=list)
    v_ref_no_feedback: list = field(default_factory=list)
    f_radial: list = field(default_factory=list)
    force_norm: list = field(default_factory=list)
    door_angle_est: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


class _OpenLaw:
    """The :class:`dora_bt.world.HandController` run inside the robot's control loop."""

    def __init__(self, skill: "AdaptiveOpen", robot: Robot, T_start: np.ndarray, grasp_width: float):
        cfg = skill.config
        self.skill, self.robot = skill, robot
        tg = skill.target
        self.ctrl = AdaptiveDoorController(cfg, tg.p_hinge_world, T_start[:3, 3], tg.n_open_world, 0.0)
        self.R0 = T_start[:3, :3].copy()
        self.p_cmd = T_start[:3, 3].copy()
        self.T_hold: np.ndarray | None = None
        self.tare = ForceTare(cfg.tare_samples)
        self.filter = ButterworthLowPass(cfg.filter_cutoff_hz)
        # The pads creep into the bar by a few mm under the 40 N grip and the lever's
        # roll; a handle that slipped out lets the fingers collapse to ~0.
        drop = max(0.004, grasp_width - skill.lost_width)
        self.monitor = GraspMonitor(grasp_width, force_limit=skill.force_limit, width_drop=drop)
        self.fault: str | None = None
        self.fault_kind: str | None = None
        self.fault_time: float | None = None
        self.reached = False
        self.t_reached = math.inf
        # Travel of the hand along its path (m, horizontal): a 90 deg opening sweeps about
        # radius * pi/2 whatever the hinge estimate does; see AdaptiveOpen.
        self.radius0 = float(np.linalg.norm((T_start[:3, 3] - tg.p_hinge_world)[:2]))
        self.travel = 0.0
        self._p_prev = T_start[:3, 3].copy()

    def _stop(self, T_world_hand: np.ndarray, kind: str | None, message: str | None, t: float) -> None:
        # Hold where the hand *is*: the stiff arm would otherwise keep pressing.
        self.T_hold = T_world_hand.copy()
        if self.skill.base == "follow":
            self.robot.command_base(0.0, 0.0)
        if kind is not None and self.fault is None:
            self.fault_kind, self.fault, self.fault_time = kind, message, t

    def update(self, t: float, T_world_hand: np.ndarray, wrench: Wrench, dt: float):
        if self.T_hold is not None:
            return self.T_hold, self.skill.base == "whole_body"
        f_raw = wrench.force_world
        force = self.filter.update(self.tare.update(f_raw), dt)
        status = self.monitor.update(t, force, self.robot.gripper_width())
        if not status.ok:
            kind = "force_limit" if status.state is GraspState.FORCE_LIMIT else "lost_grasp"
            self._stop(T_world_hand, kind, status.message, t)
            return self.T_hold, self.skill.base == "whole_body"
        try:
            out = self.ctrl.update(T_world_hand[:3, 3], f_raw, dt)
        except ControlError as e:
            self._stop(T_world_hand, "control", str(e), t)
            return self.T_hold, self.skill.base == "whole_body"
        self.skill.last_output = out
        self.travel += float(np.linalg.norm((T_world_hand[:3, 3] - self._p_prev)[:2]))
        self._p_prev = T_world_hand[:3, 3].copy()
        self.p_cmd = self.p_cmd + out.v_ref * dt
        T = np.eye(4)
        T[:3, :3] = _rotation(Z_WORLD, out.hand_yaw_world) @ self.R0
        T[:3, 3] = self.p_cmd
        tr = self.skill.trace
        tr.t.append(t)
        tr.p_hand.append(T_world_hand[:3, 3].copy())
        tr.p_cmd.append(self.p_cmd.copy())
        tr.p_hinge_est.append(out.p_hinge_est)
        tr.v_ref.append(out.v_ref)
        tr.v_ref_no_feedback.append(out.v_ref_no_feedback)
        tr.f_radial.append(out.f_radial)
        tr.force_norm.append(float(np.linalg.norm(force)))
        tr.door_angle_est.append(out.door_angle_est)
        if out.door_angle_est >= self.skill.target_angle + self.skill.angle_margin:
            need = self.skill.min_travel_frac * self.radius0 * self.skill.target_angle
            if self.travel < need:
                # The estimate jumped (the hand stuck, its chords too short to mean much),
                # not the door: fail rather than report an open door.
                self._stop(T_world_hand, "estimate", f"door angle estimate {math.degrees(out.door_angle_est):.0f} deg "
                           f"but the hand travelled only {self.travel:.2f} m (< {need:.2f} m)", t)
                return self.T_hold, self.skill.base == "whole_body"
            self.reached = True
            self.t_reached = t
            self._stop(T, None, None, t)
        if self.skill.base == "follow":
            self._follow(T_world_hand)
        return T, self.skill.base == "whole_body"

    def _follow(self, T_world_hand: np.ndarray) -> None:
        """Base servo (no sideways motion) that keeps the hand between ``reach`` m
        ahead of the base centre and within ``bearing_max`` rad of its heading: backs
        off and turns as a pulled door comes, drives into the doorway behind a pushed
        one. The arm-only IK sees the moving base at the next tick.

        The bearing bound matters on pulled doors: the hand goes round the leaf's free
        edge and ends up beside the base, not ahead of it. Backing off along the heading
        alone (no bound) left the hand 0.5 m ahead and 0.75 m to the side on a 1.2 m
        door, the elbow straight at 90 deg and the force limit tripped (67-83 N on
        random rooms); turning the base once the bearing passes 40 deg keeps the arm
        bent (peaks 13-47 N on the same rooms)."""
        sk = self.skill
        odo = self.robot.odometry()
        c, s = math.cos(odo.yaw), math.sin(odo.yaw)
        d = T_world_hand[:2, 3] - odo.xy
        ahead, left = float(c * d[0] + s * d[1]), float(-s * d[0] + c * d[1])
        lo, hi = sk.reach
        v = sk.base_gain * (ahead - min(max(ahead, lo), hi))
        bearing = math.atan2(left, max(ahead, 0.05))
        w = sk.base_gain * (bearing - min(max(bearing, -sk.bearing_max), sk.bearing_max))
        self.robot.command_base(max(-sk.base_speed, min(sk.base_speed, v)),
                                max(-sk.base_turn_rate, min(sk.base_turn_rate, w)))


class AdaptiveOpen(Skill):
    """Open the door along the adaptive arc (thesis eq. 3-11, :mod:`dora_bt.control`).

    The law runs inside the robot's control loop (``robot.run_hand_controller``, 100 Hz),
    starting from the hand's pose after :class:`Unlatch` (``T_start``; else the
    measured pose). Per tick: the raw ``force_world`` goes to the law (it tares itself
    while the hand is held still for its first ``tare_samples`` ticks),
    ``p_cmd += v_ref dt``, and the hand is turned about world z by the swept angle.
    The lever stays pressed (the latch would snap back in below 0.5 deg).

    How the base takes part (``base``):

    * ``"auto"`` (default): ``"whole_body"`` for a pull door, ``"follow"`` for a push door.
    * ``"whole_body"``: the robot's whole-body IK (:class:`dora_bt.world.motion.ArmIK`):
      the posture target is the arm's posture at the start of the pull, the base's
      velocity costs more than the arm's, the base keeps off the leaf (collision
      avoidance) and the differential drive's no-sideways constraint holds. The base
      moves as the hand's arc needs and the arm stays bent. On the 20 random rooms'
      pull doors: peaks 8-35 N, final hinge error 1-2 mm (follow: 8-83 N, 1-26 mm).
      Not for push doors: the base must pass the casing, and mink's collision
      avoidance drops pairs of a body and its parent (the base's is the world, which
      holds the casing), so the base cut the corner into it.
    * ``"follow"``: arm-only IK, and a base servo along the base's heading
      (:meth:`_OpenLaw._follow`) keeps the hand ``reach`` m ahead of the base, so the
      base backs away from a pulled door and drives into the doorway behind a pushed
      one, straight through the middle of it (:func:`standoff_base_pose`). The IK
      sees the moving base at the next tick.
    * ``"fixed"``: arm only; the arm runs out of reach or meets the leaf at 30-70 deg.

    Success when the door angle estimated by the law (the hand's sweep about the
    current hinge estimate) reaches ``target_angle + angle_margin`` (rad; 90 + 5 deg:
    with a 30 % hinge offset the estimate still reads 2-4 deg high at 90 deg).
    Failure, after letting go (fingers open, hand backs off ``backoff`` m), when |F|
    (filtered, tared) exceeds ``force_limit`` N, when the fingers collapse below
    ``lost_width`` m (lost grasp; reported within ``GraspMonitor.persist_s`` plus one
    control tick), when the hinge estimate comes within ``min_radius`` of the hand
    (``ControlError``), when the estimated angle reaches the goal while the hand has
    travelled less than ``min_travel_frac`` of the initial radius times the goal angle
    (``"estimate"``: a hinge estimate that jumped while the arm was stuck, e.g. on the
    door casing, would otherwise report an open door) or after ``timeout`` s.

    Grasp slip (hand vs the true grasp point, max over the pull): 0.3-1.7 mm on the
    hinge-offset bench and the random rooms since the pads' contacts are stiff
    (world.robot ``PAD_SOLREF``); before, the pads sank into the bar and the hand crept
    5-11 mm on pull doors. On push doors the grasp yaw wedges the bar along its axis
    (the palm meets it obliquely): see :func:`resolve_grasp_yaw`.

    Logging attributes: ``last_output`` (the last :class:`ControlOutput`), ``trace``
    (:class:`OpenTrace`, per control tick), ``door_angle_est`` (rad), ``fault_kind``
    (``None``, ``"force_limit"``, ``"lost_grasp"``, ``"control"``, ``"estimate"``, ``"timeout"``),
    ``fault_time`` and ``t_pull_start`` (s, robot time).
    """

    name = "adaptive_open"

    def __init__(self, target: DoorTarget, *, config: AdaptiveConfig = AdaptiveConfig(), force_limit: float = 80.0,
                 target_angle: float = math.pi / 2, grasp_width: float | None = None,
                 T_start: np.ndarray | None = None, backoff: float = 0.12, timeout: float = 40.0,
                 base: str = "auto", reach: tuple[float, float] = (0.6, 0.95),
                 bearing_max: float = math.radians(40.0),
                 base_gain: float = 1.0, base_speed: float = 0.3, base_turn_rate: float = 0.2,
                 lost_width: float = 0.006, angle_margin: float = math.radians(5.0),
                 min_travel_frac: float = 0.6):
        super().__init__()
        self.lost_width, self.angle_margin, self.min_travel_frac = lost_width, angle_margin, min_travel_frac
        if base not in ("auto", "follow", "whole_body", "fixed"):
            raise InvalidSpec("AdaptiveOpen", "base", base, "'auto', 'follow', 'whole_body' or 'fixed'")
        if base == "auto":
            base = "whole_body" if target.opens == "pull" else "follow"
        self.base, self.reach, self.bearing_max = base, reach, bearing_max
        self.base_gain, self.base_speed, self.base_turn_rate = base_gain, base_speed, base_turn_rate
        if not force_limit > 0:
            raise InvalidSpec("AdaptiveOpen", "force_limit", force_limit, "> 0 N")
        self.target, self.config, self.force_limit = target, config, float(force_limit)
        self.target_angle, self.grasp_width, self.T_start = float(target_angle), grasp_width, T_start
        self.backoff, self.timeout = backoff, timeout
        self.last_output: ControlOutput | None = None
        self.trace = OpenTrace()
        self.fault_kind: str | None = None
        self.fault_time: float | None = None
        self.t_pull_start: float | None = None
        self._law: _OpenLaw | None = None
        self._release: Release | None = None
        self._fault_message = ""

    @property
    def door_angle_est(self) -> float:
        return 0.0 if self.last_output is None else float(self.last_output.door_angle_est)

    def _start(self, robot: Robot) -> None:
        T0 = self.T_start if self.T_start is not None else robot.hand_pose()
        width = self.grasp_width if self.grasp_width is not None else robot.gripper_width()
        self.t_pull_start = robot.time
        self._law = _OpenLaw(self, robot, np.asarray(T0, dtype=float), width)
        robot.run_hand_controller(self._law)

    def _poll(self, robot: Robot) -> SkillResult:
        law = self._law
        if self._release is not None:
            r = self._release.poll(robot)
            if r.status == RUNNING:
                return SkillResult(RUNNING, f"adaptive_open: letting go after {self.fault_kind}: {r.message}")
            return SkillResult(FAILURE, f"adaptive_open: {self.fault_kind}: {self._fault_message}; "
                                        f"released ({r.status}: {r.message})")
        if law.fault is not None:
            self.fault_kind, self._fault_message, self.fault_time = law.fault_kind, law.fault, law.fault_time
            self._let_go(robot)
            return SkillResult(RUNNING, f"adaptive_open: {law.fault_kind}: {law.fault}; letting go")
        angle = math.degrees(self.door_angle_est)
        if law.reached:
            odo = robot.odometry()
            if self.base == "whole_body" and (abs(odo.v) > 0.01 or abs(odo.omega) > 0.02) \
                    and robot.time - law.t_reached < 1.0:
                # the whole-body IK holds the hand while the base comes to rest; holding the
                # arm's joints now would let the coasting base drag the hand
                return SkillResult(RUNNING, f"adaptive_open: door at {angle:.1f} deg (estimated), base stopping")
            robot.run_hand_controller(None)  # hold the pose reached
            return SkillResult(SUCCESS, f"adaptive_open: door at {angle:.1f} deg (estimated) after "
                                        f"{robot.time - self.t_pull_start:.1f} s")
        if robot.time - self.t_start > self.timeout:
            self.fault_kind, self._fault_message = "timeout", f"{self.timeout:.0f} s, door at {angle:.1f} deg"
            self.fault_time = robot.time
            law._stop(robot.hand_pose(), "timeout", self._fault_message, robot.time)
            self._let_go(robot)
            return SkillResult(RUNNING, "adaptive_open: timed out; letting go")
        f = 0.0 if self.last_output is None else self.last_output.f_radial
        return SkillResult(RUNNING, f"adaptive_open: {angle:.1f} deg (estimated), F_r {f:.1f} N")

    def _let_go(self, robot: Robot) -> None:
        self.timeout = self.timeout + 10.0  # the release has its own timeout
        self._release = Release(backoff=self.backoff)
        self._release.start(robot)

    def abort(self, robot: Robot) -> None:
        """Stop the pull where the hand is (the law is removed, the base stops); the
        fingers stay closed on the handle."""
        if self._law is not None:
            self._law._stop(robot.hand_pose(), None, None, robot.time)
        robot.stop()


class Release(Skill):
    """Open the fingers, then back the hand off ``backoff`` m along its own -z (away
    from the handle) with the arm only."""

    name = "release"

    def __init__(self, backoff: float = 0.12, open_width: float = GRIPPER_OPEN, timeout: float = 6.0):
        super().__init__()
        self.backoff, self.open_width, self.timeout = backoff, open_width, timeout
        self._opened_at: float | None = None
        self._width0 = 0.0
        self._move: MoveHand | None = None

    def _start(self, robot: Robot) -> None:
        robot.run_hand_controller(None)
        robot.stop()
        robot.command_gripper(self.open_width)
        self._width0 = robot.gripper_width()
        self._opened_at = None
        self._move = None

    def _poll(self, robot: Robot) -> SkillResult:
        if self._move is None:
            w = robot.gripper_width()
            if w < min(self._width0 + 0.03, self.open_width - 0.01) and robot.time - self.t_start < 1.5:
                return SkillResult(RUNNING, f"release: opening, width {w * 1e3:.0f} mm")
            T = robot.hand_pose()
            self._p_open = T[:3, 3].copy()
            T[:3, 3] = T[:3, 3] - T[:3, 2] * self.backoff
            self._move = MoveHand(T, tol_m=0.01, tol_rad=0.05, settle_s=0.0, timeout=self.timeout)
            self._move.start(robot)
        r = self._move.poll(robot)
        moved = float(np.linalg.norm(robot.hand_pose()[:3, 3] - self._p_open))
        if r.status != SUCCESS and robot.time - self._move.t_start > 2.0 and moved >= self.backoff / 2:
            # Out of reach of the last centimetres (arm stretched round the leaf): clear enough.
            robot.stop()
            return SkillResult(SUCCESS, f"release: backed off {moved * 1e3:.0f} mm of {self.backoff * 1e3:.0f}")
        return SkillResult(r.status, f"release: backing off, {r.message}")


def door_opening_skills(target: DoorTarget, *, config: AdaptiveConfig = AdaptiveConfig(), force_limit: float = 80.0,
                        target_angle: float = math.pi / 2, unlatch_angle: float = 0.5,
                        pregrasp_distance: float = 0.15, grasp_yaw: float | None = None,
                        **open_kwargs) -> list[Skill]:
    """The steps of one door opening, in order. ``AdaptiveOpen`` is wired to the
    ``Grasp`` and ``Unlatch`` before it by :func:`run_sequence` (grasp width, start pose)."""
    yaw = resolve_grasp_yaw(target, grasp_yaw)
    return [
        ApproachPreGrasp(target, pregrasp_distance, yaw),
        MoveIn(target, yaw),
        Grasp(),
        Unlatch(target, angle=unlatch_angle, yaw=yaw),
        AdaptiveOpen(target, config=config, force_limit=force_limit, target_angle=target_angle, **open_kwargs),
        Release(),
    ]


def run_skill(robot: Robot, skill: Skill, dt: float = 0.05, on_poll=None) -> SkillResult:
    """Start ``skill`` and poll it every ``dt`` s of robot time until it ends (blocking;
    for benches and tests). ``on_poll(skill, result)`` is called after every poll."""
    skill.start(robot)
    while True:
        robot.step(dt)
        result = skill.poll(robot)
        if on_poll is not None:
            on_poll(skill, result)
        if result.done:
            return result


@dataclass
class SequenceResult:
    """Outcome of :func:`run_sequence`: each step's name and final result, in order."""

    steps: list[tuple[str, SkillResult]]
    skills: list[Skill]

    @property
    def success(self) -> bool:
        return bool(self.steps) and len(self.steps) == len(self.skills) and all(
            r.status == SUCCESS for _, r in self.steps)

    @property
    def failed_step(self) -> str | None:
        for name, r in self.steps:
            if r.status == FAILURE:
                return name
        return None

    def skill(self, name: str) -> Skill:
        for s in self.skills:
            if s.name == name:
                return s
        raise KeyError(name)


def run_sequence(robot: Robot, skills: list[Skill], dt: float = 0.05, on_poll=None) -> SequenceResult:
    """Run the skills one after another (blocking), stopping at the first failure.

    ``AdaptiveOpen`` gets the preceding ``Grasp``'s width and ``Unlatch``'s pressed
    pose unless they were set explicitly.
    """
    done: list[tuple[str, SkillResult]] = []
    grasp_width, T_pressed = None, None
    for skill in skills:
        if isinstance(skill, AdaptiveOpen):
            if skill.grasp_width is None:
                skill.grasp_width = grasp_width
            if skill.T_start is None:
                skill.T_start = T_pressed
        result = run_skill(robot, skill, dt, on_poll)
        done.append((skill.name, result))
        if isinstance(skill, Grasp):
            grasp_width = skill.grasp_width
        if isinstance(skill, Unlatch):
            T_pressed = skill.T_pressed
        if result.status != SUCCESS:
            break
    return SequenceResult(done, list(skills))


def open_door_sequence(robot: Robot, target: DoorTarget, dt: float = 0.05, on_poll=None, **kwargs) -> SequenceResult:
    """Approach, grasp, unlatch, open and release (:func:`door_opening_skills` with
    ``kwargs``), polling every ``dt`` s."""
    return run_sequence(robot, door_opening_skills(target, **kwargs), dt, on_poll)
