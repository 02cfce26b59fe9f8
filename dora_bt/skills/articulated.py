"""Opening a cabinet's front: a drawer or a cabinet door, its joint unknown to the law.

:class:`FrontTarget` is the front as perception measured it (never the simulator's
truth); its grasp poses are a pull door's (:class:`dora_bt.skills.target.DoorTarget`'s
frame), so :class:`~dora_bt.skills.grasping.ApproachPreGrasp` and
:class:`~dora_bt.skills.grasping.MoveIn` take it as they take a door.
:class:`OpenFront` runs :class:`dora_bt.control.articulated.AdaptiveJointController` in
the robot's 100 Hz loop: the opening direction estimated from the hand's own path, the
force across it regulated, the hand turning with the path, under the force limit.
:func:`front_standoff_base_pose` is where to park the base first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..control import GraspMonitor, GraspState, WrenchConditioner, force_governor
from ..control.articulated import AdaptiveJointController, JointConfig, JointOutput
from ..errors import InvalidSpec
from ..interface import Robot, Wrench
from .grasping import Release, _let_go_text
from .opening import follow_base
from .skill import FAILURE, GRIPPER_OPEN, RUNNING, SUCCESS, ForceLaw, LawSkill, SkillResult
from .target import Z_WORLD, _rotation, _unit

FRONT_KINDS = ("drawer", "cabinet_door")
HIGH_HANDLE_Z = 1.2  # m: a handle above this is grasped from below (FrontTarget.grasp_pitch)
HIGH_GRASP_PITCH = math.radians(35.0)  # rad
# The fingers open this wide (m) for a pitched grasp: at the full 0.11 m the lower pad, tilted
# towards the front, met the front's face (330 N on the wrist, the door pushed on its stop).
PITCHED_GRASP_WIDTH = 0.06


@dataclass(frozen=True, eq=False)
class FrontTarget:
    """A cabinet front as the robot believes it to be (world frame, m; from perception).

    ``p_handle_world``: the middle of the handle bar's axis; ``bar_dir_world``: unit, along
    the bar; ``n_out_world``: unit front normal pointing out of the cabinet (towards the
    robot: the way the handle first moves); ``kind``: ``"drawer"`` or ``"cabinet_door"``
    (the law's prior: it finds the joint from the motion); ``p_hinge_world``: a point on a
    door's hinge axis (None for a drawer); ``handle_length`` (m); ``front_size``: the
    front's (width, height), m.
    """

    p_handle_world: np.ndarray
    bar_dir_world: np.ndarray
    n_out_world: np.ndarray
    kind: str
    p_hinge_world: np.ndarray | None = None
    handle_length: float = 0.15
    front_size: tuple = (0.5, 0.2)
    opens: str = field(default="pull", init=False)  # the grasp's frame is a pull door's

    def __post_init__(self):
        if self.kind not in FRONT_KINDS:
            raise InvalidSpec("FrontTarget", "kind", self.kind, "'drawer' or 'cabinet_door'")
        p = np.asarray(self.p_handle_world, dtype=float).reshape(3)
        if not np.all(np.isfinite(p)):
            raise InvalidSpec("FrontTarget", "p_handle_world", p, "a finite 3-vector")
        object.__setattr__(self, "p_handle_world", p)
        n = _unit(self.n_out_world, "n_out_world")
        object.__setattr__(self, "n_out_world", _unit(n - (n @ Z_WORLD) * Z_WORLD, "n_out_world"))
        object.__setattr__(self, "bar_dir_world", _unit(self.bar_dir_world, "bar_dir_world"))
        if self.kind == "cabinet_door":
            if self.p_hinge_world is None:
                raise InvalidSpec("FrontTarget", "p_hinge_world", None, "a hinge point for a cabinet door")
            object.__setattr__(self, "p_hinge_world", np.asarray(self.p_hinge_world, dtype=float).reshape(3))
        if not 0.03 <= self.handle_length <= 0.5:
            raise InvalidSpec("FrontTarget", "handle_length", self.handle_length, "in [0.03, 0.5] m")

    @property
    def radius(self) -> float:
        """A door's hinge axis to the handle (m, horizontal); inf for a drawer."""
        if self.p_hinge_world is None:
            return math.inf
        return float(np.linalg.norm((self.p_handle_world - self.p_hinge_world)[:2]))

    @property
    def kappa_prior(self) -> float:
        """The path's curvature that the front's kind and hinge say (1/m, > 0 counter-clockwise
        seen from above); 0 for a drawer."""
        if self.kind == "drawer":
            return 0.0
        r = self.p_hinge_world - self.p_handle_world
        sense = 1.0 if float(np.cross(self.n_out_world, r) @ Z_WORLD) > 0 else -1.0
        return sense / max(self.radius, 0.05)

    @property
    def approach_world(self) -> np.ndarray:
        return -self.n_out_world

    @property
    def grasp_pitch(self) -> float:
        """rad the approach rises into the front: ``HIGH_GRASP_PITCH`` for a handle above
        ``HIGH_HANDLE_Z`` (a wall cabinet's, across the worktop: the UR10 on the MiR200
        reaches it level only with its elbow straight), else 0."""
        return HIGH_GRASP_PITCH if float(self.p_handle_world[2]) > HIGH_HANDLE_Z else 0.0

    @property
    def pregrasp_width(self) -> float:
        """m the fingers open for the approach: ``PITCHED_GRASP_WIDTH`` for a pitched grasp,
        else the full stroke."""
        return PITCHED_GRASP_WIDTH if self.grasp_pitch > 0.0 else GRIPPER_OPEN

    def grasp_pose(self, yaw: float = 0.0) -> np.ndarray:
        """T_world_hand on the bar: z into the front (rising by ``grasp_pitch`` from below
        a high handle), y down (the pads close across the horizontal bar), x = y x z along
        the bar. ``yaw`` (rad) about the vertical."""
        z0 = self.approach_world
        y0 = -Z_WORLD
        x = np.cross(y0, z0)
        x /= np.linalg.norm(x)
        z = math.cos(self.grasp_pitch) * z0 + math.sin(self.grasp_pitch) * Z_WORLD
        y = np.cross(z, x)
        T = np.eye(4)
        T[:3, :3] = _rotation(Z_WORLD, yaw) @ np.column_stack([x, y, z])
        T[:3, 3] = self.p_handle_world
        return T

    def pregrasp_pose(self, distance: float = 0.15, yaw: float = 0.0) -> np.ndarray:
        T = self.grasp_pose(yaw)
        T[:3, 3] = self.p_handle_world - T[:3, 2] * distance
        return T


DOOR_SPEED = 0.035  # m/s, the hand along a cabinet door's path (a drawer's: JointConfig's 0.06)

# The MiR200's half length (m): the skills know the robot through its interface only.
BASE_HALF_LENGTH = 0.445


def front_standoff_base_pose(target: FrontTarget) -> tuple[float, float, float]:
    """Where to park the base (x, y, yaw) before opening ``target``: facing the front,
    square on.

    * drawer: centred on the handle, the base's centre 0.95 m off it (the UR10 with its
      gripper cannot fold nearer than about 0.65 m ahead of the base's centre); the drawer
      comes out and the base backs away as it comes (:class:`OpenFront`);
    * cabinet door: the base's centre ``max(radius + 0.12, 0.45) + 0.345`` m off the front
      and 0.3 m (less by as much as the radius exceeds 0.42 m) from the handle away from
      the hinge, so that the leaf's quarter circle
      misses its front corner (by about 0.4 radius). The 90 deg turn takes the UR10's wrist
      through its singularity (wrist 2 at pi) near 55 deg; centred on the handle and 0.1 m
      farther out, holding the hand there read 61-76 N on four doors, from here 48-52 N on
      three of them. A high (wall cabinet's) door: the base centred on the chord of the
      hand's quarter circle instead, half the radius towards the hinge."""
    n = target.n_out_world
    if target.kind == "drawer":
        p = target.p_handle_world + n * 0.95
    else:
        away = target.p_handle_world - target.p_hinge_world
        away = away - (away @ n) * n
        away[2] = 0.0
        away /= max(np.linalg.norm(away), 1e-9)
        lateral = 0.3 - max(0.0, target.radius - 0.42)  # a wide door's hand ends farther to the side
        if target.grasp_pitch > 0.0:
            # A wall cabinet's door sweeps over the base, not into it; the arm, reaching up,
            # reaches least far: the base centred on the chord of the hand's quarter circle
            # (from the away side, the wrist behind the hand at 90 deg stood 1.3 m off the
            # shoulder).
            lateral = -target.radius / 2
        p = target.p_handle_world + n * (BASE_HALF_LENGTH - 0.1 + max(target.radius + 0.12, 0.45)) + away * lateral
    return float(p[0]), float(p[1]), float(math.atan2(-n[1], -n[0]))


@dataclass
class FrontTrace:
    """Per control tick (100 Hz) of :class:`OpenFront`, world frame, SI units."""

    t: list = field(default_factory=list)
    p_hand: list = field(default_factory=list)
    kappa: list = field(default_factory=list)
    f_cross: list = field(default_factory=list)
    f_along: list = field(default_factory=list)
    force_norm: list = field(default_factory=list)
    travel: list = field(default_factory=list)
    force: list = field(default_factory=list)  # N, conditioned, world

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


def _clamp(x: float, limit: float) -> float:
    return max(-limit, min(limit, x))


class _FrontLaw(ForceLaw):
    """The :class:`dora_bt.interface.HandController` that :class:`OpenFront` runs."""

    def __init__(self, skill: "OpenFront", robot: Robot, T_start: np.ndarray, grasp_width: float):
        cfg = skill.config
        self.skill, self.robot = skill, robot
        # Arm only (a door), the IK keeps the arm's links off the swinging fronts: near 90 deg
        # of a wide door the stretched forearm met the leaf (91-103 N).
        self.avoid_collisions = skill.base == "fixed"
        tg = skill.target
        kappa = tg.kappa_prior if skill.use_prior else 0.0
        self.ctrl = AdaptiveJointController(cfg, T_start[:3, 3], tg.n_out_world, kappa)
        self.R0 = T_start[:3, :3].copy()
        self.p_cmd = T_start[:3, 3].copy()
        self.T_hold: np.ndarray | None = None
        # A drawer meeting its stop jumps the reading by 30-40 N in one sample, flat before and
        # after: the conditioner's bias-step test (25 N) took that for the sensor and tared
        # it away. Here only a jump beyond the force limit's reach is a sensor's.
        self.force = WrenchConditioner(cfg.tare_samples, step_threshold=skill.force_limit)
        drop = max(0.004, grasp_width - skill.lost_width)
        self.monitor = GraspMonitor(grasp_width, force_limit=skill.force_limit, width_drop=drop, persist_s=0.03)
        self.fault: str | None = None
        self.fault_kind: str | None = None
        self.done: str | None = None  # why the opening ended well
        self.t_done = math.inf
        self.peak_force = 0.0
        self.events: list[str] = []
        self.last: JointOutput | None = None
        self._scale = 1.0
        self._p_prev = T_start[:3, 3].copy()
        self._speed = 0.0
        self._stopped_since: float | None = None
        self._p_stop = T_start[:3, 3].copy()
        self._z_integral = 0.0
        self._lagging_since: float | None = None
        self._impacts = 0
        self.yaw = 0.0  # rad, the hand's commanded turn about the vertical since the start
        self._travel_prev = 0.0

    REFLEX_RISE = 25.0  # N over two samples: an impact (as AdaptiveOpen's)

    def _stop(self, T_world_hand: np.ndarray, kind: str | None, message: str | None) -> None:
        self.T_hold = T_world_hand.copy()
        if self.skill.base == "follow":
            self.robot.command_base(0.0, 0.0)  # (whole body: the robot halts the base when the law returns arm only)
        if kind in ("force_limit",):
            self.robot.command_gripper(GRIPPER_OPEN)  # let go from the control loop
        if kind is not None and self.fault is None:
            self.fault_kind, self.fault = kind, message

    def update(self, t: float, T_world_hand: np.ndarray, wrench: Wrench, dt: float):
        sk = self.skill
        sample, f_norm = self.sense(wrench, t, T_world_hand)
        if self.T_hold is not None:
            return self.T_hold, False
        if sample.stale_s > self.force.silent_after:
            self._stop(T_world_hand, "ft_silent", f"F/T sensor silent: no new reading for {sample.stale_s:.2f} s")
            return self.T_hold, False
        held = self.arm_held(t, f_norm)
        if held:
            self._stop(T_world_hand, "arm_held", held)
            return self.T_hold, False
        status = self.monitor.update(t, sample.force_world, self.robot.gripper_width())
        if not status.ok:
            kind = "force_limit" if status.state is GraspState.FORCE_LIMIT else "lost_grasp"
            self._stop(T_world_hand, kind, status.message)
            return self.T_hold, False
        out = self.last = self.ctrl.update(T_world_hand[:3, 3], sample.tared_world, dt)
        p = T_world_hand[:3, 3]
        self._speed += (math.hypot(*(p - self._p_prev)[:2]) / dt - self._speed) * min(1.0, dt / 0.1)
        self._p_prev = p.copy()
        scale = self._scale = min(force_governor(f_norm, 0.9 * sk.force_limit, margin=0.4), self._scale + dt)
        if out.radius_est >= sk.config.prismatic_radius and out.travel > sk.slow_after:
            # Runners end 0.3-0.5 m out: a drawer's stop is met at a crawl (at 6 cm/s the
            # hand and the base, stopped in one 10 ms sample, read 100 N).
            scale *= sk.slow_speed / sk.config.v_desired
        if sample.rise_before > 10.0 and sample.rise + sample.rise_before > self.REFLEX_RISE and not out.taring:
            # An impact (a drawer at the end of its runners, a door at its stop): the set-point
            # runs ahead of the hand, and the stiff arm would turn that lag into 100 N. Pull the
            # set-point back to the hand and stand still; the stop test below decides.
            self.p_cmd = p.copy()
            scale = self._scale = 0.0
            self._impacts += 1
            if self._impacts == 1:
                self.events.append(f"impact: |F| rose {sample.rise + sample.rise_before:.0f} N in 20 ms after "
                                   f"{out.travel * 100:.0f} cm: set-point back to the hand")
        # The joint's stop: held back along the path (a drawer's friction and damping resist
        # with a few N, its runners' stop with what the arm pulls). The set-point's lead along
        # the path is taken back to the hand at once (that lead is what the stiff arm turns into
        # force) and the hand waits ``stop_s``: if it has not moved on, this is the stop.
        if self._stopped_since is None and not out.taring and -out.f_along > sk.stop_force:
            self._stopped_since, self._p_stop = t, p.copy()
            lead = float((self.p_cmd - p) @ out.t_hat)
            self.p_cmd = self.p_cmd - max(0.0, lead) * out.t_hat
        v = out.v_ref * scale
        if self._stopped_since is not None:
            v = v - float(v @ out.t_hat) * out.t_hat  # across and vertical compliance only
        # Vertical compliance: the handle's height is the joint's; the arm's own sag as its
        # posture changes would otherwise read as tens of N on a rigid hinge.
        self._z_integral = _clamp(self._z_integral + dt * float(sample.tared_world[2]), 20.0)
        v[2] = _clamp(sk.alpha_z * (float(sample.tared_world[2]) + sk.beta_z * self._z_integral), 0.02)
        # The arm's reach: a set-point that runs ahead of a hand that no longer follows (a wide
        # door near 90 deg, the arm stretched round it; the force stays low) is not advanced
        # further along the path, and a hand stalled so for ``reach_s`` ends the opening.
        lead = float((self.p_cmd - p) @ out.t_hat)
        if lead > sk.max_lead:
            v = v - max(0.0, float(v @ out.t_hat)) * out.t_hat
            self._lagging_since = t if self._lagging_since is None else self._lagging_since
        else:
            self._lagging_since = None
        self.p_cmd = self.p_cmd + v * dt
        # The hand turns at the path's estimated curvature, drawn slowly towards the estimated
        # angle: commanding the angle itself jumped the hand's yaw by half a degree whenever a
        # chord moved the estimate, and the stiff grasp on the leaf read 30 N for it.
        self.yaw += out.kappa * (out.travel - self._travel_prev) + sk.yaw_gain * (out.angle - self.yaw) * dt
        self._travel_prev = out.travel
        T = np.eye(4)
        T[:3, :3] = _rotation(Z_WORLD, self.yaw) @ self.R0
        T[:3, 3] = self.p_cmd
        tr = sk.trace
        tr.t.append(t)
        tr.p_hand.append(p.copy())
        tr.kappa.append(out.kappa)
        tr.f_cross.append(out.f_cross)
        tr.f_along.append(out.f_along)
        tr.force_norm.append(f_norm)
        tr.travel.append(out.travel)
        tr.force.append(sample.force_world.copy())
        revolute = out.radius_est < sk.config.prismatic_radius
        if revolute and abs(out.angle) >= sk.target_angle + sk.angle_margin and out.travel >= 0.6 * out.radius_est * sk.target_angle:
            self.done = f"turned {math.degrees(abs(out.angle)):.0f} deg about a hinge {out.radius_est:.2f} m away (estimated)"
            self._stop(T, None, None)
            self.t_done = t
            return self.T_hold, False
        if self._lagging_since is not None and t - self._lagging_since >= sk.reach_s and not out.taring:
            self._lagging_since = None
            if revolute and abs(out.angle) >= sk.target_angle - math.radians(3.0):
                self.done = (f"turned {math.degrees(abs(out.angle)):.0f} deg about a hinge {out.radius_est:.2f} m away "
                             f"(estimated), the arm at its reach")
                self.t_done = t
                self._stop(T_world_hand, None, None)
                return self.T_hold, False
            self._stop(T_world_hand, "reach", f"the hand no longer follows after {out.travel * 100:.0f} cm, turned "
                                              f"{math.degrees(abs(out.angle)):.0f} deg (estimated): out of the arm's reach")
            return self.T_hold, False
        if self._stopped_since is not None and t - self._stopped_since >= sk.stop_s:
            moved = float((p - self._p_stop) @ out.t_hat)
            self._stopped_since = None
            if moved < sk.stop_moved:
                if out.travel < sk.min_travel:
                    self._stop(T_world_hand, "stuck", f"the front does not give: {-out.f_along:.0f} N after "
                                                      f"{out.travel * 100:.1f} cm")
                    return self.T_hold, False
                if revolute and abs(out.angle) < sk.target_angle - math.radians(3.0):
                    self._stop(T_world_hand, "held_back", f"the door held the hand back at "
                               f"{math.degrees(abs(out.angle)):.0f} deg (estimated, radius {out.radius_est:.2f} m): "
                               f"{-out.f_along:.0f} N against the motion")
                    return self.T_hold, False
                self.done = (f"drawer at its stop after {out.travel:.2f} m (path radius {out.radius_est:.1f} m: "
                             f"prismatic)" if not revolute else
                             f"door at its stop after {math.degrees(abs(out.angle)):.0f} deg (estimated, radius "
                             f"{out.radius_est:.2f} m)")
                self.t_done = t
                self._stop(T_world_hand, None, None)
                return self.T_hold, False
        if sk.base == "follow":
            follow_base(self.robot, p, sk.reach, sk.bearing_max, gain=1.0, speed=0.2, turn_rate=0.2)
        return T, sk.base == "whole_body"


class OpenFront(LawSkill):
    """Open a cabinet front held by its handle: a drawer or a cabinet door, the joint
    estimated as it moves (:mod:`dora_bt.control.articulated`).

    Success when the path has turned ``target_angle + angle_margin`` about a hinge (a
    door), or when the joint's stop holds the hand back (``stop_force`` N against the
    motion: the set-point's lead along the path is taken back to the hand, and the hand
    moves less than ``stop_moved`` m along it in ``stop_s``) after ``min_travel`` m
    (a drawer pulled out to its stop; on a straight path the hand slows to ``slow_speed``
    m/s after ``slow_after`` m, where runners end). Failure, after letting go, on the force limit, a
    lost grasp, a silent F/T sensor, a front that does not give, or after ``timeout``.

    ``base``: ``"whole_body"`` (the robot's whole-body IK moves the base as the hand's
    path needs: for drawers), ``"follow"`` (arm only, a base servo keeps the hand ``reach``
    m ahead) or ``"fixed"`` (arm only: for doors, whose stand-off leaves the arm the
    quarter circle). The hand is compliant vertically (``alpha_z`` m/(N s), ``beta_z``
    1/s: the vertical force regulated to 0). ``use_prior``: start from the perception's kind (else from a
    drawer's straight path, whatever the kind).

    Logging: ``trace`` (:class:`FrontTrace`), ``last_output``, ``joint_kind`` (the law's
    verdict, ``"prismatic"`` or ``"revolute"``), ``fault_kind``, ``peak_force_n``, ``events``.
    """

    name = "open_front"

    def __init__(self, target: FrontTarget, *, config: JointConfig | None = None, force_limit: float = 80.0,
                 target_angle: float = math.pi / 2, angle_margin: float = math.radians(5.0),
                 grasp_width: float | None = None, T_start: np.ndarray | None = None, backoff: float = 0.12,
                 timeout: float = 40.0, base: str | None = None, reach: tuple[float, float] = (0.7, 1.1),
                 bearing_max: float = math.radians(30.0), stop_force: float = 15.0, stop_s: float = 0.3,
                 min_travel: float = 0.05, lost_width: float = 0.006, use_prior: bool = True,
                 slow_after: float = 0.28, slow_speed: float = 0.02, yaw_gain: float = 0.5,
                 stop_moved: float = 0.01, alpha_z: float = 3e-4, beta_z: float = 2.0,
                 max_lead: float = 0.03, reach_s: float = 1.0):
        super().__init__()
        if not force_limit > 0:
            raise InvalidSpec("OpenFront", "force_limit", force_limit, "> 0 N")
        # Whole body for a drawer under the worktop; arm only for a door, and for any front over
        # the worktop (a wall cabinet's, perhaps of unknown kind): a base following the hand
        # there drove the arm into the swinging leaf (122 N in one tick).
        base = base or ("whole_body" if target.kind == "drawer" and target.grasp_pitch == 0.0 else "fixed")
        if base not in ("whole_body", "follow", "fixed"):
            raise InvalidSpec("OpenFront", "base", base, "'whole_body', 'follow' or 'fixed'")
        if config is None:
            # A door's hand path passes the wrist's singularity: slower there, lower the force.
            config = JointConfig(v_desired=0.06 if target.kind == "drawer" else DOOR_SPEED)
        self.target, self.config, self.force_limit = target, config, float(force_limit)
        self.target_angle, self.angle_margin = float(target_angle), float(angle_margin)
        self.grasp_width, self.T_start, self.backoff, self.timeout = grasp_width, T_start, backoff, timeout
        self.base, self.reach, self.bearing_max = base, reach, bearing_max
        self.stop_force, self.stop_s, self.min_travel = stop_force, stop_s, min_travel
        self.lost_width, self.use_prior = lost_width, use_prior
        self.slow_after, self.slow_speed = float(slow_after), float(slow_speed)
        self.stop_moved, self.alpha_z, self.beta_z = float(stop_moved), float(alpha_z), float(beta_z)
        self.max_lead, self.reach_s = float(max_lead), float(reach_s)
        self.yaw_gain = float(yaw_gain)  # 1/s: the hand's turn drawn towards the estimated angle
        self.trace = FrontTrace()
        self.fault_kind: str | None = None
        self._law: _FrontLaw | None = None
        self._release: Release | None = None
        self._fault_message = ""

    @property
    def last_output(self) -> JointOutput | None:
        return None if self._law is None else self._law.last

    @property
    def joint_kind(self) -> str | None:
        out = self.last_output
        if out is None or out.travel < self.min_travel:
            return None
        return "prismatic" if out.radius_est >= self.config.prismatic_radius else "revolute"

    def _start(self, robot: Robot) -> None:
        T0 = self.T_start if self.T_start is not None else robot.hand_pose()
        width = self.grasp_width if self.grasp_width is not None else robot.gripper_width()
        self._law = _FrontLaw(self, robot, np.asarray(T0, dtype=float), width)
        robot.run_hand_controller(self._law)

    def _poll(self, robot: Robot) -> SkillResult:
        law = self._law
        if self._release is not None:
            r = self._release.poll(robot)
            if r.status == RUNNING:
                return SkillResult(RUNNING, f"open_front: letting go after {self.fault_kind}: {r.message}")
            return SkillResult(FAILURE, f"open_front: {self._fault_message}; " + _let_go_text(r))
        if law.fault is not None:
            self.fault_kind, self._fault_message = law.fault_kind, f"{law.fault_kind}: {law.fault}"
            self._let_go(robot)
            return SkillResult(RUNNING, f"open_front: {self._fault_message}; letting go")
        out = law.last
        if law.done is not None:
            odo = robot.odometry()
            if (abs(odo.v) > 0.01 or abs(odo.omega) > 0.02) and robot.time - law.t_done < 1.0:
                return SkillResult(RUNNING, f"open_front: {law.done}; base stopping")
            robot.run_hand_controller(None)
            return SkillResult(SUCCESS, f"open_front: {law.done}")
        if robot.time - self.t_start > self.timeout:
            self.fault_kind, self._fault_message = "timeout", f"timed out after {self.timeout:.0f} s"
            law._stop(robot.hand_pose(), "timeout", self._fault_message)
            self._let_go(robot)
            return SkillResult(RUNNING, "open_front: timed out; letting go")
        if out is None:
            return SkillResult(RUNNING, "open_front: taring")
        return SkillResult(RUNNING, f"open_front: {out.travel * 100:.0f} cm, turned {math.degrees(out.angle):.0f} deg, "
                                    f"F across {out.f_cross:.1f} N, along {out.f_along:.1f} N")

    def _let_go(self, robot: Robot) -> None:
        self.timeout += 10.0
        self._release = Release(backoff=self.backoff)
        self._release.start(robot)

    def abort(self, robot: Robot) -> None:
        if self._law is not None:
            self._law._stop(robot.hand_pose(), None, None)
        robot.stop()


def look_pose(T_world_hand: np.ndarray, T_world_camera: np.ndarray, p_look_world: np.ndarray,
              p_camera_world: np.ndarray) -> np.ndarray:
    """The hand pose that puts the wrist camera at ``p_camera_world`` looking at
    ``p_look_world``, its image upright (camera x horizontal); the camera's mount on the
    hand from the current ``T_world_hand`` and ``T_world_camera`` (optical frame)."""
    T_hand_camera = np.linalg.inv(T_world_hand) @ T_world_camera
    z = np.asarray(p_look_world, dtype=float) - np.asarray(p_camera_world, dtype=float)
    z /= np.linalg.norm(z)
    x = np.cross(z, Z_WORLD)  # image right: horizontal, -(up x z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T_cam = np.eye(4)
    T_cam[:3, :3] = np.column_stack([x, y, z])
    T_cam[:3, 3] = p_camera_world
    return T_cam @ np.linalg.inv(T_hand_camera)


class ReleaseFront(Release):
    """:class:`dora_bt.skills.Release` with the whole body moving (the base may back away too).
    At a cabinet door opened to 90 deg the arm is near its wrist's singularity, where the arm
    alone moved the hand 1-2 cm of 6 in 6 s on 3 of 15 doors. Success once the hand is within
    1 cm of the goal, or (after 2 s) ``clear`` m off the bar, the fingers open round it."""

    name = "release_front"

    def __init__(self, backoff: float = 0.1, clear: float = 0.04, open_width: float = GRIPPER_OPEN,
                 timeout: float = 8.0):
        super().__init__(backoff, open_width, timeout, whole_body=True, clear=clear)
