"""Pushing a door's leaf open: :class:`PushLeaf`, for a push door left standing too far open
to grasp at its handle (``DoorTarget.by == "leaf"``).

The closed fingers push the robot's face of the leaf near its free edge, below the lever,
and the leaf turns about the measured hinge. The contact cannot pull, so the law
(:class:`_PushLaw`, run in the robot's 100 Hz loop) regulates the push force normal to
the leaf and lets the hand slide along it:

* the leaf's angle is read from the hand (its bearing about the hinge, from the closed
  leaf's latch direction, plus the face's offset from the hinge's line: a hand that has
  lost the leaf reads low, as the leaf stands beyond it), and with it the leaf's normal
  ``d`` (the arc's tangent at the contact, the way the door opens) and ``u`` (along the
  leaf, away from the hinge);
* along ``d`` the set-point moves at ``speed * clip((hold - F_n) / (hold - push), -1, 1)``
  m/s, ``F_n`` the contact force along ``d`` (conditioned: :class:`WrenchConditioner`):
  full speed up to ``push_force``, slower as the force nears ``hold_force``, backing off
  above it. An impact (``F_n`` up ``REFLEX_RISE`` N in one tick) brings the set-point
  back to the hand at once, and after an impact or a hold the push resumes slowly
  (``IMPACT_SCALE``, ``RECOVER_S``). A set-point never leads the hand by more than
  ``max_lead`` m (no wind-up against a door that does not give);
* along ``u`` it holds the contact's radius about the hinge, giving way to the contact's
  friction (a poor hinge estimate shows as the hand sliding along the leaf, not as
  force), and its height;
* the hand's approach axis stays along ``d`` (turning with the leaf, fingers down).

Before the push the base drives straight in from the stand-off the planner reaches (in
front of the doorway) to :func:`dora_bt.skills.target.leaf_push_base_pose` (in the
doorway, clear of the open leaf), and the hand moves in front of the contact by way of a
pose ``VIA_BACK`` m farther in front of the face (the last leg straight in along the leaf's
normal), square and then turned ``approach_yaws`` towards the way through (the law keeps
that turn). Straight there from the folded arm, it swept across the open leaf on 3 of 30
push doors, and on another came down on the lever's bar. During it
the base follows the hand as :class:`AdaptiveOpen`'s push does
(:func:`dora_bt.skills.opening.follow_base`): into the doorway behind the leaf; it stops
while the leaf holds the hand back (``F_n`` over ``push_force``, or after an impact).
Success when the leaf's angle so read reaches ``target_angle + angle_margin``; the hand
then holds the leaf. Failure, after the hand backs off the leaf ``backoff`` m (the base
stopped): |F| over ``force_limit`` for 30 ms (``"force_limit"``), the leaf not moving
1 deg in ``stall_s`` s of push that reached 80 % of ``hold_force`` (``"blocked"``), a silent F/T sensor (``"ft_silent"``),
the leaf's face out of the arm's reach (``"reach"``), or the timeout.

The wrist is tared with the hand at rest in front of the leaf, turned as it will start to
push: a turn to the law's set-point inside the tare's window (the angle read from the hand
in front of the face is a few degrees short of the leaf's) put a -14 N transient into the
tare, a 10 N bias along the leaf that, given way to, slid the hand towards the hinge.

Measured: a push door left 50 deg open (the default door) opens to 97 deg, peak 6 N; with
a block behind it at 65 deg (``blocked_door:angle=65,stiffness=5000``) the hand meets it
at 77 N once, rests on it, and the push fails 'door blocked' 3 s later. (Before the slow
resumption, the hand bounced off the blocked leaf every 0.12 s: 80-100 N.)
"""

from __future__ import annotations

import math

import numpy as np

from ..control import WrenchConditioner
from ..errors import InvalidSpec
from ..interface import Robot, Wrench
from .opening import BaseKeepout, follow_base
from .skill import FAILURE, RUNNING, SUCCESS, ForceLaw, LawSkill, MoveHand, SkillResult
from .target import Z_WORLD, DoorTarget, leaf_push_base_pose

SETTLE_TICKS = 30  # control ticks (0.3 s) the hand rests before the wrist is tared
CONTACT_N = 3.0  # N along the leaf's normal: the fingers touch it
REFLEX_RISE = 15.0  # N in one control tick along the leaf's normal: an impact (a leaf's stick-slip: 8-12 N)
RADIAL_GIVE = 0.003  # m/s per N along the leaf
VIA_BACK = 0.15  # m: the approach comes in along the leaf's normal from this far in front of the pre-contact
IMPACT_SCALE, RECOVER_S = 0.1, 2.0  # the push's speed scale after an impact, and its recovery (s)  # N along the leaf's normal: the fingers touch it


def _hand_rotation(d: np.ndarray, toward: np.ndarray | None = None, yaw: float = 0.0) -> np.ndarray:
    """Hand axes (columns) with z along ``d`` (horizontal) and y down, as at a grasp; with
    ``yaw`` (rad) z turned that much from ``d`` towards ``toward`` (x-y)."""
    z = np.array([d[0], d[1], 0.0]) / math.hypot(d[0], d[1])
    if yaw and toward is not None:
        sense = 1.0 if float(z[0] * toward[1] - z[1] * toward[0]) >= 0 else -1.0
        c, s = math.cos(sense * yaw), math.sin(sense * yaw)
        z = np.array([c * z[0] - s * z[1], s * z[0] + c * z[1], 0.0])
    y = -Z_WORLD
    return np.column_stack([np.cross(y, z), y, z])


def _bearing(p_hinge, latch0, through0, p) -> float:
    """The point's bearing about the hinge from the closed leaf (rad, > 0 the way it opens);
    ``latch0``, ``through0``: the closed leaf's latch direction and opening normal (x-y)."""
    r = np.asarray(p, dtype=float)[:2] - np.asarray(p_hinge, dtype=float)[:2]
    return math.atan2(float(r @ through0), float(r @ latch0))


def _leaf_axes(latch0, through0, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """(u along the leaf from the hinge, d the leaf's normal the way it opens), x-y, for
    the leaf ``angle`` rad open."""
    c, s = math.cos(angle), math.sin(angle)
    return c * latch0 + s * through0, -s * latch0 + c * through0


class _PushLaw(ForceLaw):
    """The :class:`dora_bt.interface.HandController` of :class:`PushLeaf` (module docstring)."""

    avoid_collisions = True  # the arm-only IK keeps the arm's links off the leaf

    def __init__(self, skill: "PushLeaf", robot: Robot, T_start: np.ndarray, yaw: float = 0.0):
        self.skill, self.robot, self.yaw = skill, robot, float(yaw)
        closed = skill.target.closed()
        self.h = skill.target.p_hinge_world[:2].copy()
        self.latch0, self.through0 = closed.latch_dir_world[:2].copy(), closed.n_open_world[:2].copy()
        p0 = T_start[:3, 3]
        self.radius = float(np.linalg.norm(skill.target.p_handle_world[:2] - self.h))
        self.z = float(skill.target.p_handle_world[2])
        self.p_cmd = p0.copy()
        self.R_start = T_start[:3, :3].copy()
        # the contact's distance behind the leaf's line through the hinge (the leaf's thickness)
        _, d0 = _leaf_axes(self.latch0, self.through0, skill.target.initial_angle)
        self.face_offset = max(0.0, -float((skill.target.p_handle_world[:2] - self.h) @ d0))
        # A contact that lets go (the leaf swinging off the fingers, a block's spring
        # throwing the leaf back) drops the force flat-to-flat in two samples, which the
        # conditioner's bias-step detection would tare away (an 80 N load once read -80 N
        # after it went): only a step beyond the force limit counts as the sensor's.
        self.force = WrenchConditioner(skill.tare_samples, step_threshold=2.0 * skill.force_limit)
        self.ticks = 0
        self.peak_force = 0.0
        self.events: list[str] = []
        self.fault: str | None = None
        self.fault_kind: str | None = None
        self.T_hold: np.ndarray | None = None
        self.reached = False
        self.angle = self.angle0 = self.angle_of(p0)
        self.in_contact = False
        self.touched = False
        self._f_n_prev = 0.0
        self._scale = 1.0  # of the push speed: drops on an impact or a hold, recovers in RECOVER_S
        self._over_since: float | None = None
        self._stall = (0.0, self.angle)  # (t, angle) of the last progress
        self._stall_force = 0.0  # N, the largest push since
        # The following base keeps off the jambs, the casing and the wall (BaseKeepout).
        self._keepout = BaseKeepout.around(robot, self.h, self.radius + 1.2)

    def angle_of(self, p: np.ndarray) -> float:
        """The leaf's angle (rad) with the hand on its face: the hand's bearing about the
        hinge plus the face's offset from the hinge's line (the hinge point lies on the far
        face). A hand off the leaf reads low: the leaf stands beyond it."""
        r = max(float(np.linalg.norm(np.asarray(p, dtype=float)[:2] - self.h)), 0.1)
        return _bearing(self.h, self.latch0, self.through0, p) + math.atan2(self.face_offset, r)

    def axes(self, angle: float) -> tuple[np.ndarray, np.ndarray]:
        return _leaf_axes(self.latch0, self.through0, angle)

    def _stop(self, T_world_hand: np.ndarray, kind: str | None, message: str | None) -> None:
        self.robot.command_base(0.0, 0.0)
        T = T_world_hand.copy()
        if kind is not None:
            # Off the leaf: a contact cannot pull, so backing away is the safe stop.
            _, d = self.axes(self.angle)
            T[:2, 3] -= d * self.skill.backoff
            if self.fault is None:
                self.fault_kind, self.fault = kind, message
        self.T_hold = T

    def update(self, t: float, T_world_hand: np.ndarray, wrench: Wrench, dt: float):
        sk = self.skill
        self.ticks += 1
        if self.ticks <= SETTLE_TICKS:
            # the arm comes to rest from the move before the wrist is tared
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = self.R_start, self.p_cmd
            return T, False
        sample, f_norm = self.sense(wrench, t, T_world_hand)
        f = sample.force_world
        if self.T_hold is not None:
            return self.T_hold, False
        p_hand = T_world_hand[:3, 3]
        if sample.stale_s > self.force.silent_after:
            self._stop(T_world_hand, "ft_silent", f"F/T sensor silent: no new reading for {sample.stale_s:.2f} s")
            return self.T_hold, False
        held = self.arm_held(t, f_norm)
        if held:
            self._stop(T_world_hand, "arm_held", held)
            return self.T_hold, False
        if f_norm > sk.force_limit:
            self._over_since = t if self._over_since is None else self._over_since
            if t - self._over_since >= 0.03 - 1e-9:
                self._stop(T_world_hand, "force_limit", f"|F| {f_norm:.0f} N over the {sk.force_limit:.0f} N limit "
                           f"at {math.degrees(self.angle):.0f} deg (estimated)")
                return self.T_hold, False
        else:
            self._over_since = None
        self.angle = self.angle_of(p_hand)
        # Short of the leaf (the hand reads less than the leaf was measured at) the face
        # stands where perception put it: push along its normal there, the hand turned as
        # it was moved in front of it (no turn, and no transient, while the wrist tares).
        u, d = self.axes(max(self.angle, self.skill.target.initial_angle))
        if self.ticks <= SETTLE_TICKS + self.force.tare_samples:  # held still while the wrist tares
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = self.R_start, self.p_cmd
            return T, False
        f_n = -float(f[:2] @ d)  # the leaf pushes back against d
        self.in_contact = f_n > CONTACT_N
        # A light leaf moves under less force than the contact threshold: past where the
        # leaf stood, the hand is pushing it, or the leaf swung ahead of it.
        self.touched = self.touched or self.in_contact or self.angle > self.angle0 + math.radians(2.0)
        span = max(sk.hold_force - sk.push_force, 1.0)
        speed = sk.speed if self.touched else sk.approach_speed
        if f_n > sk.hold_force:
            self._scale = IMPACT_SCALE
        self._scale = min(1.0, self._scale + dt / RECOVER_S)
        g = min(1.0, max(-1.0, (sk.hold_force - f_n) / span))
        # After an impact or a hold the push resumes slowly: at full speed the hand bounced
        # off a blocked leaf every 0.12 s (80-100 N spikes) instead of resting on it.
        v_d = speed * (g * self._scale if g > 0 else g)
        r_hand = float((p_hand[:2] - self.h) @ u)
        # Along the leaf: hold the radius, but give way to the contact's friction (a set-point
        # that creeps against a stuck contact would load it along the leaf).
        f_u = float(f[:2] @ u)
        v_u = min(0.05, max(-0.05, sk.radial_gain * (self.radius - r_hand))) + RADIAL_GIVE * f_u
        step = np.zeros(3)
        step[:2] = (v_d * d + v_u * u) * dt
        self.p_cmd = self.p_cmd + step
        if f_n - self._f_n_prev > REFLEX_RISE:
            self._scale = IMPACT_SCALE
            # An impact (the leaf met something, or the hand met the leaf fast): the set-point
            # comes back to the hand at once, rather than at the regulation's pace. To the hand,
            # not behind it: 4 mm behind, the hand left a leaf that its hinge's friction held,
            # touched it again 18-20 N harder in a tick (the arm and the contact: about 100 kN/m),
            # the reflex fired again, and so every 0.4 s; the friction was never overcome and the
            # push failed 'door blocked' at 36-42 N (ajar campaign seeds 331 and 333, episodes 36
            # and 28). Held at the hand, the slow resumption loads the leaf 5-7 N a tick.
            self.p_cmd[:2] = p_hand[:2]
            self.events.append(f"impact: |F_n| rose {f_n - self._f_n_prev:.0f} N in one tick at "
                               f"{math.degrees(self.angle):.0f} deg (estimated): set-point back to the hand")
        self._f_n_prev = f_n
        self.p_cmd[2] = self.z
        lead = float((self.p_cmd[:2] - p_hand[:2]) @ d)
        if lead > sk.max_lead:
            self.p_cmd[:2] -= (lead - sk.max_lead) * d
        # progress, or a leaf that does not give
        if self.angle > self._stall[1] + math.radians(1.0):
            self._stall, self._stall_force = (t, self.angle), 0.0
        else:
            self._stall_force = max(self._stall_force, f_n)
            if t - self._stall[0] > sk.stall_s and self.touched and self._stall_force >= 0.8 * sk.hold_force:
                self._stop(T_world_hand, "blocked", f"door blocked at {math.degrees(self.angle):.0f} deg (estimated): "
                           f"it has not moved for {sk.stall_s:.0f} s, pushed with up to {self._stall_force:.0f} N")
                return self.T_hold, False
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = _hand_rotation(d, self.through0, self.yaw), self.p_cmd
        if self.angle >= sk.target_angle + sk.angle_margin:
            self.reached = True
            self._stop(T_world_hand, None, None)
            return self.T_hold, False
        if f_n > sk.push_force or self._scale < 0.9:
            # the leaf holds the hand back: the base must not push the arm into it
            self.robot.command_base(0.0, 0.0)
        else:
            follow_base(self.robot, p_hand, sk.reach, sk.bearing_max, speed=sk.base_speed, turn_rate=sk.base_turn_rate,
                        keepout=self._keepout)
        return T, False


class PushLeaf(LawSkill):
    """Push a push door's leaf open by its face (module docstring): close the fingers, move
    the hand (arm only) ``pre_contact`` m in front of the contact point
    (``target.p_handle_world`` on the robot's face of the leaf, ``target.by == "leaf"``),
    then run :class:`_PushLaw` until the leaf stands at ``target_angle`` (rad, the door's
    angle from closed, not the rest of the way).

    Forces in N, speeds in m/s, times in s of robot time. Logging: ``peak_force_n`` (the
    largest conditioned |F| of every control tick), ``fault_kind``, ``events``,
    ``door_angle_est`` (rad, the hand's angle about the hinge)."""

    name = "push_leaf"

    def __init__(self, target: DoorTarget, *, force_limit: float = 80.0, push_force: float = 20.0,
                 hold_force: float | None = None, target_angle: float = math.pi / 2,
                 angle_margin: float = math.radians(8.0), speed: float = 0.06, approach_speed: float = 0.04,
                 pre_contact: float = 0.06, max_lead: float = 0.03,
                 radial_gain: float = 1.0, stall_s: float = 3.0, backoff: float = 0.08,
                 reach: tuple[float, float] = (0.6, 0.95), bearing_max: float = math.radians(40.0),
                 base_speed: float = 0.2, base_turn_rate: float = 0.2, tare_samples: int = 10,
                 approach_yaws: tuple[float, ...] = (0.0, math.radians(25.0), math.radians(45.0)),
                 move_timeout: float = 6.0, timeout: float = 60.0):
        super().__init__()
        self.approach_yaws, self.move_timeout = tuple(approach_yaws), float(move_timeout)
        self._yaw = 0.0
        if target.by != "leaf":
            raise InvalidSpec("PushLeaf", "target.by", target.by, "'leaf'")
        if not force_limit > 0:
            raise InvalidSpec("PushLeaf", "force_limit", force_limit, "> 0 N")
        hold_force = 0.55 * force_limit if hold_force is None else float(hold_force)
        if not 0 < push_force < hold_force < force_limit:
            raise InvalidSpec("PushLeaf", "push_force, hold_force", (push_force, hold_force),
                              f"0 < push_force < hold_force < force_limit ({force_limit} N)")
        self.target, self.force_limit = target, float(force_limit)
        self.push_force, self.hold_force = float(push_force), hold_force
        self.target_angle, self.angle_margin = float(target_angle), float(angle_margin)
        self.speed, self.approach_speed, self.pre_contact = speed, approach_speed, pre_contact
        self.max_lead, self.radial_gain, self.stall_s = max_lead, radial_gain, stall_s
        self.backoff, self.reach, self.bearing_max = backoff, reach, bearing_max
        self.base_speed, self.base_turn_rate, self.tare_samples = base_speed, base_turn_rate, tare_samples
        self.timeout = timeout
        self.fault_kind: str | None = None
        self._law: _PushLaw | None = None
        self._move: MoveHand | None = None
        self._fault_message = ""
        self._t_fault: float | None = None

    @property
    def door_angle_est(self) -> float:
        return self.target.initial_angle if self._law is None else self._law.angle

    def pre_contact_pose(self, yaw: float = 0.0) -> np.ndarray:
        """T_world_hand ``pre_contact`` m in front of the contact along the leaf's normal,
        the approach along it or turned ``yaw`` rad from it towards the doorway's way through."""
        closed = self.target.closed()
        latch0, through0 = closed.latch_dir_world[:2], closed.n_open_world[:2]
        p = self.target.p_handle_world
        _, d = _leaf_axes(latch0, through0, self.target.initial_angle)
        T = np.eye(4)
        T[:3, :3] = _hand_rotation(d, through0, yaw)
        T[:3, 3] = p - np.array([d[0], d[1], 0.0]) * self.pre_contact
        return T

    def _start(self, robot: Robot) -> None:
        robot.command_gripper(0.0)
        self._law = None
        self._move = None
        self._goal = leaf_push_base_pose(self.target)
        # The drive in keeps off the jambs and the wall as the laser sees them: a base off the
        # doorway's middle (the hinge estimate off) drove its front corner into the wall beside
        # it (ajar campaign seed 317, episode 21).
        h = self.target.p_hinge_world
        radius = float(np.linalg.norm((self.target.p_handle_world - h)[:2]))
        self._keepout = BaseKeepout.around(robot, h, radius + 1.2)

    def _drive_in(self, robot: Robot) -> str | None:
        """One step of the straight drive from the stand-off into the doorway, to
        :func:`leaf_push_base_pose` (the path planner keeps the base out of a doorway);
        "done" when there, None while driving."""
        x, y, yaw = self._goal
        odo = robot.odometry()
        c, s = math.cos(yaw), math.sin(yaw)
        d = np.array([x, y]) - odo.xy
        ahead, left = float(c * d[0] + s * d[1]), float(-s * d[0] + c * d[1])
        yaw_err = math.atan2(math.sin(yaw - odo.yaw), math.cos(yaw - odo.yaw))
        if abs(ahead) < 0.01 and abs(yaw_err) < 0.02:
            robot.command_base(0.0, 0.0)
            return "done"
        v = max(-0.15, min(0.15, 1.0 * ahead))
        # back onto the line through the goal along its heading (no sideways motion)
        w = max(-0.3, min(0.3, 2.0 * yaw_err + 3.0 * left * (1.0 if v >= 0 else -1.0)))
        if self._keepout is not None:
            v, w = self._keepout.scale(v, w)
            if self._keepout.held:
                robot.command_base(0.0, 0.0)
                return "done"  # as far in as the doorway lets it
        robot.command_base(v, w)
        return None

    def _next_move(self, robot: Robot) -> None:
        """The next of ``approach_yaws``: by way of a pose farther in front of the face, the last
        leg straight in along the leaf's normal, so that the arm does not sweep across the leaf
        (nor the fingers come down on the lever's bar) on its way; the arm keeps off the leaf and
        the doorway's walls and casing (arm only)."""
        self._yaw = self._yaws.pop(0)
        T = self.pre_contact_pose(self._yaw)
        T_via = T.copy()
        _, d = _leaf_axes(self.target.closed().latch_dir_world[:2], self.target.closed().n_open_world[:2],
                          self.target.initial_angle)
        T_via[:2, 3] -= d * VIA_BACK
        self._via = MoveHand(T_via, tol_m=0.03, tol_rad=0.1, settle_s=0.0, timeout=self.move_timeout / 2,
                             avoid_collisions=True)
        self._via.start(robot)
        self._move_started = False
        self._move = MoveHand(T, tol_m=0.01, tol_rad=0.05, settle_s=0.2, timeout=self.move_timeout,
                              avoid_collisions=True)

    def _fail(self, robot: Robot, kind: str, message: str) -> SkillResult:
        self.fault_kind, self._fault_message = kind, message
        return SkillResult(FAILURE, f"push_leaf: {message}")

    def _poll(self, robot: Robot) -> SkillResult:
        if self._move is None:
            if self._drive_in(robot) is None:
                return SkillResult(RUNNING, "push_leaf: driving into the doorway")
            # By way of a pose in front of the face, square and then turned forward. Not straight
            # there: from the folded arm that way the fingers came down on the lever's bar, which
            # stands out of the face above the contact, and pushed on it until the move timed out,
            # shoving the base into the wall beside the doorway (ajar campaign seed 317, episode 16).
            self._yaws = list(self.approach_yaws)
            self._next_move(robot)
        if self._law is None and not self._move_started:
            r = self._via.poll(robot)
            if r.status == RUNNING:
                return SkillResult(RUNNING, f"push_leaf: in front of the leaf, {r.message}")
            self._move.start(robot)  # on from where the via move got to, reached or not
            self._move_started = True
        if self._law is None:
            r = self._move.poll(robot)
            if r.status == FAILURE and self._yaws:
                self._next_move(robot)  # the arm reaches further with the hand turned forward
                return SkillResult(RUNNING, f"push_leaf: to the leaf, the hand turned {math.degrees(self._yaw):.0f} deg")
            if r.status == FAILURE:
                robot.stop()
                return self._fail(robot, "reach", f"the leaf's face out of reach: {r.message}")
            if r.status == RUNNING:
                return SkillResult(RUNNING, f"push_leaf: to the leaf, {r.message}")
            T0 = robot.hand_pose()
            T0[:3, :3] = self._move.T_goal[:3, :3]  # the turn the law starts from (no jump)
            self._law = _PushLaw(self, robot, T0, self._yaw)
            robot.run_hand_controller(self._law)
            return SkillResult(RUNNING, "push_leaf: touching the leaf")
        law = self._law
        angle = math.degrees(law.angle)
        if law.fault is not None:
            # the law has backed the hand off the leaf; give it a moment, then report
            if self._t_fault is None:
                self._t_fault = robot.time
            if robot.time - self._t_fault < 0.5:
                return SkillResult(RUNNING, f"push_leaf: {law.fault}; backing off")
            robot.run_hand_controller(None)
            robot.stop()
            # "blocked": its message says it
            words = {"force_limit": "force limit: ", "ft_silent": "", "arm_held": "arm held: "}
            kind = law.fault_kind
            return self._fail(robot, kind, f"{words.get(kind, '')}{law.fault}")
        if law.reached:
            robot.run_hand_controller(None)
            robot.command_base(0.0, 0.0)
            return SkillResult(SUCCESS, f"push_leaf: door at {angle:.0f} deg (estimated) after "
                                        f"{robot.time - self.t_start:.1f} s")
        contact = "in contact" if law.in_contact else "not touching"
        return SkillResult(RUNNING, f"push_leaf: {angle:.0f} deg (estimated), {contact}")

    def abort(self, robot: Robot) -> None:
        if self._law is not None:
            self._law._stop(robot.hand_pose(), None, None)
        robot.stop()
