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

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..control import (
    AdaptiveConfig,
    AdaptiveDoorController,
    ControlError,
    ControlOutput,
    GraspMonitor,
    GraspState,
    WrenchConditioner,
    force_governor,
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
    ``p_spindle_world`` is given. ``initial_angle`` (rad): how far the leaf already stands
    open (a door left ajar; its poses above are where the leaf is now).
    """

    p_handle_world: np.ndarray
    lever_dir_world: np.ndarray
    n_open_world: np.ndarray
    p_hinge_world: np.ndarray
    opens: str
    handle_length: float = 0.13
    p_spindle_world: np.ndarray | None = None
    initial_angle: float = 0.0

    def __post_init__(self):
        if self.opens not in ("pull", "push"):
            raise InvalidSpec("DoorTarget", "opens", self.opens, "'pull' or 'push'")
        if not 0.0 <= self.initial_angle < math.pi / 2:
            raise InvalidSpec("DoorTarget", "initial_angle", self.initial_angle, "in [0, pi/2) rad")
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

    def moved(self, T: np.ndarray) -> "DoorTarget":
        """The target with every point and direction moved by the rigid transform ``T`` (4x4)."""
        R, t = T[:3, :3], T[:3, 3]
        return DoorTarget(
            p_handle_world=R @ self.p_handle_world + t,
            lever_dir_world=R @ self.lever_dir_world,
            n_open_world=R @ self.n_open_world,
            p_hinge_world=R @ self.p_hinge_world + t,
            opens=self.opens,
            handle_length=self.handle_length,
            p_spindle_world=None if self.p_spindle_world is None else R @ self.p_spindle_world + t,
            initial_angle=self.initial_angle,
        )

    def closed(self) -> "DoorTarget":
        """The target as the leaf would stand closed: turned back about the hinge axis by
        ``initial_angle``, the way that takes the handle against ``n_open_world`` (itself
        when the leaf is closed)."""
        if self.initial_angle == 0.0:
            return self
        lat = self.latch_dir_world
        # Opening turns the latch edge towards n_open: closing turns it back.
        sign = -1.0 if float(np.cross(lat, self.n_open_world) @ Z_WORLD) > 0 else 1.0
        R = _rotation(Z_WORLD, sign * self.initial_angle)
        h = self.p_hinge_world
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, h - R @ h
        return dataclasses.replace(self.moved(T), initial_angle=0.0)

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
    radius = float(np.linalg.norm((target.p_handle_world - target.p_hinge_world)[:2]))
    ajar = target.initial_angle
    if ajar > 0.0 and target.opens == "push":
        # A push door left ajar stands beyond its wall: the base parks as for the closed
        # door (centred in the doorway, facing through), nearer by as much as the handle
        # went beyond the wall, but no nearer to the wall's face than 0.62 m.
        target = target.closed()
        distance = distance if distance is not None else max(0.85 - radius * math.sin(ajar), 0.62)
    n = target.n_robot_world
    latch = target.latch_dir_world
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
    """Press the lever down along its arc until the door gives, feeling for the latch.

    The lever's release angle is not known to the robot (DoorSpec's doors release
    anywhere from 0.1 to 0.7 rad). The lever turns about the spindle axis, the gripper
    rolling with it, inside the robot's 100 Hz loop (:class:`_UnlatchLaw`):

    1. press to ``angle`` rad (at ``rate`` rad/s, slowing as the force nears ``press_force``);
    2. test the door's give: with the lever held, move the hand ``give_travel`` m the way
       the door opens (pull: towards the robot). A released door follows: the hand
       travels the distance under a few N (the hinge's friction). A latched one does
       not: the arm's stiffness turns a few mm into ``give_force`` N and the test stops;
    3. no give: back to the pressed pose, press ``step`` rad further, test again, up to
       ``max_angle`` or the lever's end stop, felt as the force reaching ``press_force``
       before the press did.

    Success once the door gave; the hand holds there (``T_pressed``), lever pressed.
    Failure, after letting go and backing off, when the door does not give with the
    lever at its stop or ``max_angle`` (``"latch did not release"``), when the lever's
    spring alone would need more than ``press_force`` before any lever releases
    (``"lever too stiff"``: the force grew with the press from the start, instead of
    jumping at a stop), or when the F/T sensor falls silent. ``fault_kind`` names which:
    ``"latched"``, ``"stiff_lever"``, ``"ft_silent"``.
    """

    name = "unlatch"

    def __init__(self, target: DoorTarget, angle: float = 0.5, rate: float = 0.6, yaw: float | None = None,
                 step: float = 0.15, max_angle: float = 1.3, press_force: float = 70.0, give_force: float = 30.0,
                 give_travel: float = 0.02, give_speed: float = 0.02, backoff: float = 0.12, timeout: float = 20.0):
        super().__init__()
        if not 0 < angle <= max_angle:
            raise InvalidSpec("Unlatch", "angle", angle, f"in (0, max_angle={max_angle}] rad")
        for key, value in (("rate", rate), ("step", step), ("press_force", press_force), ("give_force", give_force),
                           ("give_travel", give_travel), ("give_speed", give_speed)):
            if not value > 0:
                raise InvalidSpec("Unlatch", key, value, "> 0")
        self.target, self.angle, self.rate, self.timeout = target, float(angle), float(rate), timeout
        self.step, self.max_angle = float(step), float(max_angle)
        self.press_force, self.give_force = float(press_force), float(give_force)
        self.give_travel, self.give_speed, self.backoff = float(give_travel), float(give_speed), backoff
        self.yaw = resolve_grasp_yaw(target, yaw)
        self.T_grasp: np.ndarray | None = None
        self.T_pressed: np.ndarray | None = None
        self.fault_kind: str | None = None
        self._law: _UnlatchLaw | None = None
        self._release: Release | None = None

    @property
    def lever_angle_cmd(self) -> float:
        return 0.0 if self._law is None else self._law.theta

    @property
    def peak_force_n(self) -> float:
        return 0.0 if self._law is None else self._law.peak_force

    @property
    def events(self) -> list[str]:
        return [] if self._law is None else self._law.events

    def pose_at(self, theta: float, give: float = 0.0) -> np.ndarray:
        """The hand with the lever turned down ``theta`` rad, moved ``give`` m the way the
        door opens."""
        tg = self.target
        R = _rotation(self.spindle_axis, theta)
        s = tg.spindle_world
        T = np.eye(4)
        T[:3, :3] = R @ self.T_grasp[:3, :3]
        T[:3, 3] = s + R @ (self.T_grasp[:3, 3] - s) + give * tg.n_open_world
        return T

    @property
    def spindle_axis(self) -> np.ndarray:
        """The lever's axis of turn: horizontal, across the bar as measured (z x the bar's
        direction), so that a positive angle takes the bar's free end down. (The door's
        normal instead, better measured than the bar, changed the hand's roll at the start
        of the opening enough to fail wide pull doors at 80 deg: 13 of 100 against 2.)"""
        a = np.cross(Z_WORLD, self.target.lever_dir_world)
        return a / np.linalg.norm(a)

    def _start(self, robot: Robot) -> None:
        # Start from the commanded grasp pose, not the measured one: the set-point is
        # where the bar is believed to be, the measurement sags under the lever spring.
        self.T_grasp = self.target.grasp_pose(self.yaw)
        self.T_pressed = None
        self.fault_kind, self._release = None, None
        self._law = _UnlatchLaw(self, robot)
        robot.run_hand_controller(self._law)

    def _poll(self, robot: Robot) -> SkillResult:
        law = self._law
        if self._release is not None:
            r = self._release.poll(robot)
            if r.status == RUNNING:
                return SkillResult(RUNNING, f"unlatch: letting go: {r.message}")
            return SkillResult(FAILURE, f"unlatch: {law.fault}; " + _let_go_text(r))
        if law.fault is not None:
            self.fault_kind = law.fault_kind
            self.timeout += 10.0  # the release has its own timeout
            self._release = Release(backoff=self.backoff)
            self._release.start(robot)
            return SkillResult(RUNNING, f"unlatch: {law.fault}; letting go")
        if law.gave:
            self.T_pressed = law.T_goal.copy()
            return SkillResult(SUCCESS, f"unlatch: the door gave {law.give_measured * 1e3:.0f} mm with the lever at "
                                        f"{math.degrees(law.theta):.0f} deg ({law.tests} test(s))")
        return SkillResult(RUNNING, f"unlatch: {law.phase}, lever at {math.degrees(law.theta):.0f} deg (cmd), "
                                    f"|F| {law.f_norm:.0f} N")

    def abort(self, robot: Robot) -> None:
        if self._law is not None:
            self._law.hold()
        robot.stop()


def _let_go_text(release: SkillResult) -> str:
    """The end of a failure's reason: whether the hand let go cleanly."""
    return "let go" if release.status == SUCCESS else f"letting go failed ({release.message})"


class _UnlatchLaw:
    """:class:`Unlatch`'s press-and-feel, a HandController run in the robot's 100 Hz loop.

    Phases: ``tare`` (hold still, capture the sensor's bias), ``press`` (turn the lever
    to the current target angle), ``retare`` (hold, capture the load of the pressed
    lever), ``test`` (move the way the door opens until it travelled ``give_travel`` or
    the force reached ``give_force``), ``return`` (back to the pressed pose), ``hold``.
    """

    TARE_S = 0.1
    NORM_CAP = 80.0  # N: whatever the direction, a press stops at this |F| (the mission's force limit)

    def __init__(self, skill: Unlatch, robot: Robot):
        self.skill, self.robot = skill, robot
        self.theta, self.target_theta = 0.0, skill.angle
        self.give, self.give_measured, self.tests = 0.0, 0.0, 0
        self.phase, self._t_phase = "tare", robot.time
        n = round(self.TARE_S * 100)
        self.force = WrenchConditioner(tare_samples=n)  # tared at the grasp: the press's load
        self.force_test = WrenchConditioner(tare_samples=n)  # tared before each test: the door's give
        self.T_goal = skill.pose_at(0.0)
        self.f_norm, self.peak_force = 0.0, 0.0
        self.events: list[str] = []
        self.fault: str | None = None
        self.fault_kind: str | None = None
        self.gave = False
        self.at_stop = False
        self._press: list[tuple[float, float]] = []  # (theta, |F|) of the press, from the start
        self._comply = np.zeros(3)  # m, the set-point's way along the bar (_follow_the_bar)
        self._p_test0: np.ndarray | None = None
        self._scale = 1.0
        self._over = 0

    COMPLY = 0.0005  # m/(N s): the set-point gives way along the bar to the bar's pull

    def _pose(self, theta: float, give: float = 0.0) -> np.ndarray:
        T = self.skill.pose_at(theta, give)
        T[:3, 3] += self._comply
        return T

    def _follow_the_bar(self, force: np.ndarray, dt: float) -> None:
        """Comply along the bar: the lever turns about its own spindle, and where the
        target puts it (half the measured bar length from the grasp) may be a few cm off
        (a bar seen short, a grasp off its middle). Along the bar, the only force on a
        hand that follows the true arc is the pads' grip; a hand on the wrong arc is
        pulled along the bar by it, and follows."""
        sk = self.skill
        radial = sk.pose_at(self.theta)[:3, 3] - sk.target.spindle_world
        radial -= (radial @ sk.spindle_axis) * sk.spindle_axis
        norm = float(np.linalg.norm(radial))
        if norm < 1e-6:
            return
        radial /= norm
        self._comply = self._comply + self.COMPLY * dt * float(force @ radial) * radial
        n = float(np.linalg.norm(self._comply))
        if n > 0.04:  # a bar 4 cm from where it was seen is not this bar's geometry to fix
            self._comply *= 0.04 / n

    def hold(self) -> None:
        self.phase = "hold"

    def _fail(self, kind: str, message: str) -> None:
        if self.fault is None:
            self.fault_kind, self.fault = kind, message
        self.phase = "hold"

    def _enter(self, phase: str, t: float) -> None:
        self.phase, self._t_phase = phase, t
        if phase == "retare":
            self.force_test = WrenchConditioner(tare_samples=round(self.TARE_S * 100))

    def update(self, t: float, T_world_hand: np.ndarray, wrench: Wrench, dt: float):
        sk = self.skill
        sample = self.force.update(wrench.force, wrench.R_world_sensor, wrench.stamp, t)
        test = self.force_test.update(wrench.force, wrench.R_world_sensor, wrench.stamp, t)
        f = self.f_norm = float(np.linalg.norm(sample.force_world))
        if sample.event:
            self.events.append(sample.event)
        self.peak_force = max(self.peak_force, f)
        if self.phase == "hold" or self.gave:
            return self.T_goal, False
        if self.phase != "tare":
            self._follow_the_bar(sample.force_world, dt)
        if sample.stale_s > self.force.silent_after:
            self._fail("ft_silent", f"F/T sensor silent: no new reading for {sample.stale_s:.2f} s")
            return self.T_goal, False
        if self.phase in ("tare", "retare"):
            if not (sample.taring if self.phase == "tare" else test.taring):
                self._enter("press" if self.phase == "tare" else "test", t)
                if self.phase == "test":
                    self._p_test0 = T_world_hand[:3, 3].copy()
                    self.give = 0.0
                    self.tests += 1
            return self.T_goal, False
        if self.phase == "press":
            # The lever's resistance: the force against the press's motion along the arc,
            # from the tare at the grasp (the spring, then the stop). Whatever the hand
            # leaves along the door's normal is not the lever's.
            step = sk.pose_at(self.theta + 1e-3)[:3, 3] - sk.pose_at(self.theta)[:3, 3]
            resist = float(-(sample.force_world @ step) / max(float(np.linalg.norm(step)), 1e-12))
            self._over = self._over + 1 if (resist >= sk.press_force or f >= self.NORM_CAP) else 0
            if self._over >= 2:
                return self._felt_resistance(t)
            scale = self._scale = min(force_governor(max(resist, f - 10.0), sk.press_force, margin=0.4),
                                      self._scale + dt)
            self.theta = min(self.target_theta, self.theta + sk.rate * scale * dt)
            self._press.append((self.theta, resist))
            self.T_goal = self._pose(self.theta)
            if self.theta >= self.target_theta:
                self._enter("retare", t)
            return self.T_goal, False
        if self.phase == "test":
            # The door's resistance: the force against the motion, from the tare at the grasp
            # (the lever's spring acts in the lever's plane, across it). Not the change since
            # the press: a press can leave the hand pulling the leaf onto its stop, and the
            # test's first millimetre relieves that preload, which is no resistance.
            f = max(float(-(sample.force_world @ sk.target.n_open_world)),
                    float(np.linalg.norm(test.force_world)) - 20.0)  # a preload's relief counts up to 20 N
            travelled = float((T_world_hand[:3, 3] - self._p_test0) @ sk.target.n_open_world)
            self.give_measured = travelled
            if travelled >= sk.give_travel:
                self.gave = True
                self.events.append(f"the door gave {travelled * 1e3:.0f} mm with the lever at "
                                   f"{math.degrees(self.theta):.0f} deg")
                return self.T_goal, False
            self._over = self._over + 1 if f >= sk.give_force else 0
            if self._over >= 2 or f >= 1.5 * sk.give_force or self.give >= sk.give_travel + 0.015:
                self.events.append(f"no give at lever {math.degrees(self.theta):.0f} deg: {travelled * 1e3:.1f} mm "
                                   f"under {f:.0f} N")
                self._over = 0
                self._enter("return", t)
                return self.T_goal, False
            # Ramped up over 0.4 s: a heavy leaf (15 kg seen at the handle) pushed to speed in
            # one step resists with its inertia (30 N), which is no latch.
            ramp = min(1.0, (t - self._t_phase) / 0.4)
            self.give += sk.give_speed * ramp * force_governor(f, sk.give_force, margin=0.5) * dt
            self.T_goal = self._pose(self.theta, self.give)
            return self.T_goal, False
        if self.phase == "return":
            # Back to the pressed pose, slowing as the force grows (a latch that re-engaged
            # while the door was pushed holds it: pulling back against it loads the hand).
            self.give = max(0.0, self.give - sk.give_speed * force_governor(f, self.NORM_CAP, margin=0.5) * dt)
            self.T_goal = self._pose(self.theta, self.give)
            if self.give == 0.0 and t - self._t_phase > 0.2:
                if self.at_stop or self.theta >= sk.max_angle - 1e-9:
                    where = "at its stop" if self.at_stop else f"to {math.degrees(sk.max_angle):.0f} deg"
                    self._fail("latched", f"latch did not release: the lever is pressed {where} "
                                          f"({math.degrees(self.theta):.0f} deg) and the door does not give")
                else:
                    self.target_theta = min(sk.max_angle, self.theta + sk.step)
                    self._enter("press", t)
            return self.T_goal, False
        return self.T_goal, False

    def _felt_resistance(self, t: float):
        """The press met ``press_force``: the lever's stop, or a spring too stiff for the grip.

        A stop is a knee: the force jumps in the last few degrees. A stiff spring's force
        grows with the press from the start: extrapolated from the first 80 % of the
        press, it would reach ``press_force`` within the press angle."""
        sk = self.skill
        thetas = np.array([p[0] for p in self._press]) if self._press else np.zeros(1)
        forces = np.array([p[1] for p in self._press]) if self._press else np.zeros(1)
        early = thetas <= 0.8 * self.theta
        slope = float(forces[early][-1] / max(thetas[early][-1], 1e-3)) if early.any() and thetas[early][-1] > 0.02 \
            else float("inf")
        predicted = slope * self.theta
        if predicted >= 0.6 * sk.press_force:
            self._fail("stiff_lever", f"lever too stiff: {forces[-1]:.0f} N at {math.degrees(self.theta):.0f} deg "
                                      f"of press, the force growing {slope * 0.0175:.1f} N/deg from the start, "
                                      f"and the latch has not released")
            return self.T_goal, False
        self.at_stop = True
        self.theta = max(0.0, self.theta - 0.05)  # ease off the stop before testing
        self.target_theta = self.theta
        self.T_goal = self._pose(self.theta)
        self.events.append(f"lever at its stop at about {math.degrees(self.theta + 0.05):.0f} deg")
        self._over = 0
        self._enter("retare", t)
        return self.T_goal, False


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

    REFLEX_RISE = 25.0  # N over two samples (20 ms): an impact, not the pads' 8-12 N stick-slip

    def __init__(self, skill: "AdaptiveOpen", robot: Robot, T_start: np.ndarray, grasp_width: float):
        cfg = skill.config
        self.skill, self.robot = skill, robot
        tg = skill.target
        self.ctrl = AdaptiveDoorController(cfg, tg.p_hinge_world, T_start[:3, 3], tg.n_open_world, 0.0)
        self.R0 = T_start[:3, :3].copy()
        self.p_cmd = T_start[:3, 3].copy()
        self.T_hold: np.ndarray | None = None
        self.force = WrenchConditioner(cfg.tare_samples)
        # The pads creep into the bar by a few mm under the 40 N grip and the lever's
        # roll; a handle that slipped out lets the fingers collapse to ~0.
        drop = max(0.004, grasp_width - skill.lost_width)
        self.monitor = GraspMonitor(grasp_width, force_limit=skill.force_limit, width_drop=drop, persist_s=0.03)
        self.fault: str | None = None
        self.fault_kind: str | None = None
        self.fault_time: float | None = None
        self.reached = False
        self.t_reached = math.inf
        self.peak_force = 0.0  # N, |conditioned force| over every tick, holding included
        self.events: list[str] = []
        self._stalled_since: float | None = None
        self._scale = 1.0
        self._arm_only = False  # after an impact or a stop: the base halts, the arm alone holds the hand
        self._following = False  # arm only since, the base on the follow servo
        self._impact: tuple[float, float, float] | None = None  # (t, door angle deg, rise N) of the last impact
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
        if kind is not None:
            self._arm_only = True  # a fault: stop the base, whose momentum would load the grasp
        if kind in ("force_limit", "blocked"):
            # Let go now, from the control loop: a door pushed shut harder than the limit
            # keeps loading the hand until the fingers open (the Release skill follows).
            self.robot.command_gripper(GRIPPER_OPEN)
        if kind is not None and self.fault is None:
            self.fault_kind, self.fault, self.fault_time = kind, message, t

    def _yield(self, force: np.ndarray, dt: float) -> np.ndarray:
        """Set-point velocity that gives way to a force above 90 % of the limit (m/s,
        along the force the environment applies: a door pushed shut by a person, a
        closer stronger than the grip can hold, moves the hand instead of loading it)."""
        f = math.hypot(*force)
        excess = f - 0.9 * self.skill.force_limit
        return np.zeros(3) if excess <= 0 else 0.003 * excess * force / f

    def update(self, t: float, T_world_hand: np.ndarray, wrench: Wrench, dt: float):
        sample = self.force.update(wrench.force, wrench.R_world_sensor, wrench.stamp, t)
        force = sample.force_world
        f_norm = math.hypot(*force)
        self.peak_force = max(self.peak_force, f_norm)
        if sample.event:
            self.events.append(sample.event)
        whole_body = self.skill.base == "whole_body" and not self._arm_only
        if self.T_hold is not None:
            self.T_hold[:3, 3] += self._yield(force, dt) * dt
            return self.T_hold, whole_body
        if sample.stale_s > self.force.silent_after:
            self._stop(T_world_hand, "ft_silent", f"F/T sensor silent: no new reading for {sample.stale_s:.2f} s", t)
            return self.T_hold, whole_body
        status = self.monitor.update(t, force, self.robot.gripper_width())
        if not status.ok:
            kind = "force_limit" if status.state is GraspState.FORCE_LIMIT else "lost_grasp"
            message = status.message
            if kind == "force_limit" and self._impact is not None and t - self._impact[0] < 1.0:
                # The door stopped dead just before: that is what the force says.
                kind, message = "blocked", (f"door blocked at {self._impact[1]:.0f} deg (estimated): it stopped dead "
                                            f"(|F| rose {self._impact[2]:.0f} N in 20 ms) and the force reached the "
                                            f"limit ({status.message})")
            self._stop(T_world_hand, kind, message, t)
            return self.T_hold, whole_body
        try:
            out = self.ctrl.update(T_world_hand[:3, 3], sample.tared_world, dt)  # filtered in there, no median
        except ControlError as e:
            self._stop(T_world_hand, "control", str(e), t)
            return self.T_hold, whole_body
        self.skill.last_output = out
        self.travel += math.hypot(*(T_world_hand[:2, 3] - self._p_prev[:2]))
        self._p_prev = T_world_hand[:3, 3].copy()
        # The scale drops at once and recovers at 1/s: against a stiff constraint (a
        # latched door: 27 kN/m) a scale that came straight back would lurch the hand in
        # again and the force would ring around the limit.
        # The governor stops the hand at 90 % of the limit: the rest is headroom for what
        # the arm and the base are still carrying when it does.
        scale = self._scale = min(force_governor(f_norm, 0.9 * self.skill.force_limit, margin=0.4), self._scale + dt)
        rise2 = sample.rise + sample.rise_before
        if sample.rise_before > 10.0 and rise2 > self.REFLEX_RISE and not self._arm_only:
            # Two samples up, one after the other (a spike of the sensor is one sample): an impact.
            # An impact (the leaf met something): the set-point runs a few mm ahead of the
            # hand, and that lag alone would add ~100 N. Pull it back to where the hand is.
            # A base backing away (whole-body) would keep loading the grasp: stop it; the
            # arm-only IK keeps the hand where it is while the base comes to rest.
            self.p_cmd = T_world_hand[:3, 3].copy()
            scale = self._scale = 0.0
            self._impact = (t, math.degrees(out.door_angle_est), rise2)
            if whole_body:
                self._arm_only, whole_body = True, False
                self.events.append(f"impact: |F| rose {rise2:.0f} N in 20 ms; base stopped, arm only")
        if scale < 0.25 and f_norm > 0.6 * self.skill.force_limit and not out.taring:
            # Held back by the force (the door stopped moving): a person pushing it shut
            # lets go; an obstacle or a latch does not.
            self._stalled_since = t if self._stalled_since is None else self._stalled_since
            if t - self._stalled_since >= self.skill.stall_s:
                angle = math.degrees(out.door_angle_est)
                if angle < 2.0:
                    kind, msg = "stuck", (f"door does not give: {f_norm:.0f} N for {self.skill.stall_s:.0f} s "
                                          f"at {angle:.1f} deg (estimated)")
                else:
                    kind, msg = "blocked", (f"door blocked at {angle:.0f} deg (estimated): it has not moved for "
                                            f"{self.skill.stall_s:.0f} s under {f_norm:.0f} N")
                self._stop(T_world_hand, kind, msg, t)
                return self.T_hold, whole_body
        else:
            self._stalled_since = None
        if self._arm_only and not self._following and self.T_hold is None and scale >= 0.9 \
                and self.skill.base == "whole_body":
            # The load is gone (a push that ended): the base takes part again, as a push
            # door's does (the follow servo, arm-only IK). Not whole-body again: back in
            # whole-body mode, the base-to-leaf collision rows the arm-only interval let
            # come close kick the base away (152 N in a step, on a wide door at 81 deg).
            self._following = True
            self.events.append("load gone: the base follows the hand (arm-only IK)")
        self.p_cmd = self.p_cmd + (out.v_ref * scale + self._yield(force, dt)) * dt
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
        tr.force_norm.append(f_norm)
        tr.door_angle_est.append(out.door_angle_est)
        if out.door_angle_est >= self.skill.target_angle + self.skill.angle_margin:
            need = self.skill.min_travel_frac * self.radius0 * self.skill.target_angle
            if self.travel < need:
                # The estimate jumped (the hand stuck, its chords too short to mean much),
                # not the door: fail rather than report an open door.
                self._stop(T_world_hand, "estimate", f"door angle estimate {math.degrees(out.door_angle_est):.0f} deg "
                           f"but the hand travelled only {self.travel:.2f} m (< {need:.2f} m)", t)
                return self.T_hold, whole_body
            self.reached = True
            self.t_reached = t
            self._stop(T, None, None, t)
        if self.skill.base == "follow" or (self._following and scale >= 0.5):
            self._follow(T_world_hand)
        elif self._following:
            self.robot.command_base(0.0, 0.0)
        return T, whole_body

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
    The force limit holds. The wrist's force is conditioned first
    (:class:`dora_bt.control.WrenchConditioner`: tared in the sensor frame, single-sample
    spikes rejected, a bias step tared away, a silent sensor noticed). The hand's speed
    then scales down as |F| nears 90 % of the limit (:func:`dora_bt.control.force_governor`),
    and above that the set-point gives way along the force. A latched door, an obstacle
    or a person pushing back brings the hand to a stop below the limit, rather than
    through it. An impact (|F| up 25 N over two samples, one after the other) stops the
    base at once (whole-body motion resumes once the load is gone): a base backing away
    at 0.1 m/s would otherwise keep loading the grasp for the 0.2 s it takes to stop.
    On the force limit the fingers open from the control loop, before the Release skill
    backs the hand off. A stop that lasts ``stall_s`` s is a fault: ``"stuck"`` below 2 deg
    (estimated), ``"blocked"`` beyond. A person who lets go within ``stall_s`` lets the
    opening resume.

    Failure, after letting go (fingers open, hand backs off ``backoff`` m), when |F|
    exceeds ``force_limit`` N for 30 ms, when the F/T sensor falls silent, when the fingers collapse below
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
    (``None``, ``"force_limit"``, ``"lost_grasp"``, ``"ft_silent"``, ``"stuck"``, ``"blocked"``,
    ``"control"``, ``"estimate"``, ``"timeout"``), ``fault_time`` and ``t_pull_start`` (s,
    robot time), ``peak_force_n`` (the largest conditioned |F| of any control tick, the
    hold after a fault included) and ``events`` (what the force conditioning noticed).
    """

    name = "adaptive_open"

    def __init__(self, target: DoorTarget, *, config: AdaptiveConfig = AdaptiveConfig(), force_limit: float = 80.0,
                 target_angle: float = math.pi / 2, grasp_width: float | None = None,
                 T_start: np.ndarray | None = None, backoff: float = 0.12, timeout: float = 40.0,
                 base: str = "auto", reach: tuple[float, float] = (0.6, 0.95),
                 bearing_max: float = math.radians(40.0),
                 base_gain: float = 1.0, base_speed: float = 0.3, base_turn_rate: float = 0.2,
                 lost_width: float = 0.006, angle_margin: float = math.radians(5.0),
                 min_travel_frac: float = 0.6, stall_s: float = 3.0):
        super().__init__()
        self.stall_s = float(stall_s)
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

    @property
    def peak_force_n(self) -> float:
        return 0.0 if self._law is None else self._law.peak_force

    @property
    def events(self) -> list[str]:
        return [] if self._law is None else self._law.events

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
            return SkillResult(FAILURE, f"adaptive_open: {self.fault_text}; " + _let_go_text(r))
        if law.fault is not None:
            self.fault_kind, self._fault_message, self.fault_time = law.fault_kind, law.fault, law.fault_time
            self._let_go(robot)
            return SkillResult(RUNNING, f"adaptive_open: {self.fault_text}; letting go")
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

    # How each fault kind reads in a reason (the kinds whose message says it all have none).
    FAULT_WORDS = {"force_limit": "force limit", "lost_grasp": "grasp lost", "control": "hinge estimate lost",
                   "estimate": "door angle estimate unreliable", "timeout": "timed out"}

    @property
    def fault_text(self) -> str:
        words = self.FAULT_WORDS.get(self.fault_kind)
        return f"{words}: {self._fault_message}" if words else self._fault_message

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
