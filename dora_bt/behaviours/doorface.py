"""Holding a pull door open from its doorway face while the base passes: the part of
:class:`dora_bt.behaviours.PassThrough` for a pull door whose closer swings it shut across
the base's way (:class:`PullFaceHold`, a mixin of its phases).

After the opening the hand holds the lever of the leaf's outer face (the face turned away
from the doorway) at about 95 deg, and the base stands outside the leaf's swing, in line
with the open leaf. With one arm the hand cannot hold the lever and the doorway face at
once. PassThrough lets the leaf go and watches it; one that swings shut (the base outside
its swing) comes here:

1. ``settling``: the arm folds home and the wrist camera measures the leaf's angle about
   the measured hinge (:func:`dora_bt.perception.ajar.leaf_about_hinge`) until it comes to
   rest, where the closer's torque falls to the hinge's friction. One at rest nearer closed
   than ``MIN_DEG`` has swung shut: FAILURE, clear of the base.
2. ``shifting``: the arm folded over the base, the base drives onto the doorway's line,
   outside the leaf's swing (the entry of the straight drive through the doorway).
3. ``nearing``: from there a leaf far from open is out of the arm's reach behind it: the
   base comes up to ``ADVANCE`` m nearer along the line, as far as leaves the leaf
   ``ADVANCE_MARGIN`` clear of the robot's outline (its collision boxes, the hand padded).
4. ``rounding``: the hand, fingers open, goes round the leaf's free edge above the lever's
   height (the arm comes round elbow up), then down behind the doorway face, ``PRE_OFF``
   off it, ``FACE_IN`` in from the edge, its approach turned towards the hinge
   (:func:`face_approach`) and pitched down: the wrist stands beyond the edge.
5. ``catching``: :class:`FaceLaw` seeks the face and pushes the leaf back open from
   behind, as far as it stays clear of the base where it stands; the base backs to the
   line's entry (``backing_off``), and the law pushes on to ``HOLD_DEG``.
6. ``passing``: the base drives through the doorway along the line, and the law lowers
   the leaf behind it: kept ``FOLLOW_MARGIN`` beyond the largest bearing (about the hinge,
   from the closed leaf) of the strip the base has still to drive through
   (:func:`strip_bearing`), and only while the leaf presses on the fingers. The hand slides
   along the face towards the hinge as the arm's reach asks; the base waits while the hand
   lags its set-point.
7. Past the plane by ``past``: the hand backs off the face, the leaf closes behind the
   robot, the arm folds home.

The law trips on the force limit, an arm link pressed, a push that makes no progress or
drives the hand back, or a hand that finds no leaf: the hand then holds where it is, rigidly,
and PassThrough fails, the base stopped. Any other step that cannot be done (the arm out of
reach round the edge, the leaf out of view) fails with the base outside the leaf's swing, or,
from ``catching`` on, with the leaf held.
Everything here is the door as perceived (the ``DoorTarget``'s hinge and closed leaf, the
``DoorEstimate``'s width), the wrist camera's depth, and the robot's own odometry,
kinematics, collision boxes and wrist force.
"""

from __future__ import annotations

import math

import numpy as np

from ..control import WrenchConditioner
from ..navigation import PathFollower
from ..perception.ajar import leaf_about_hinge
from .. import skills
from ..skills.pushing import _bearing, _leaf_axes
from ..skills.skill import GRIPPER_OPEN, ForceLaw
from .base import Status

_Z = np.array([0.0, 0.0, 1.0])


class LeafFrame:
    """A pull door's leaf in the horizontal plane, about its hinge: ``latch`` the closed
    leaf's direction from the hinge, ``n_open`` the closed leaf's normal the way it opens
    (towards the robot's side). Angles in rad from closed, > 0 open."""

    def __init__(self, hinge: np.ndarray, latch: np.ndarray, n_open: np.ndarray):
        self.h = np.asarray(hinge, dtype=float)[:2].copy()
        self.latch = np.asarray(latch, dtype=float)[:2] / np.linalg.norm(np.asarray(latch, dtype=float)[:2])
        self.n_open = np.asarray(n_open, dtype=float)[:2] / np.linalg.norm(np.asarray(n_open, dtype=float)[:2])

    def e(self, a: float) -> np.ndarray:
        """Unit, along the leaf ``a`` rad open, from the hinge."""
        return _leaf_axes(self.latch, self.n_open, a)[0]

    def n(self, a: float) -> np.ndarray:
        """Unit, the leaf's normal the way it opens (out of its outer face)."""
        return _leaf_axes(self.latch, self.n_open, a)[1]

    def bearing(self, p) -> float:
        """How ``p`` bears from the hinge (rad), from the closed leaf the way it opens."""
        return _bearing(self.h, self.latch, self.n_open, p)

    def radius(self, p) -> float:
        return float(np.linalg.norm(np.asarray(p, dtype=float)[:2] - self.h))

    def point(self, r: float, a: float, off: float = 0.0) -> np.ndarray:
        """x-y of the point ``r`` m along the leaf ``a`` rad open, ``off`` m along its normal."""
        return self.h + r * self.e(a) + off * self.n(a)

    def coords(self, p) -> tuple[float, float]:
        """(along the closed leaf from the hinge, along ``n_open``) of ``p``."""
        r = np.asarray(p, dtype=float)[:2] - self.h
        return float(r @ self.latch), float(r @ self.n_open)


def strip_bearing(lateral: float, rear: float, reach: float) -> float:
    """The largest bearing (rad) about the hinge of the strip a base still has to drive
    through on its way across the door's plane: from ``lateral`` m along the closed leaf
    on (its side nearest the hinge), from its rear ``rear`` m on the robot's side (along
    the leaf's opening normal) to the plane, within ``reach`` m of the hinge. -inf when none
    of it is left on the robot's side within reach."""
    if rear <= 0.0 or lateral >= reach:
        return -math.inf
    x = max(lateral, 1e-3)
    return math.atan2(min(rear, math.sqrt(reach ** 2 - x ** 2)), x)


def footprint_clear_of_leaf(leaf: LeafFrame, a: float, width: float, thickness: float, xy: np.ndarray, yaw: float,
                            extent: tuple[float, float, float, float], margin: float) -> bool:
    """Whether the leaf ``a`` rad open (``width`` m, ``thickness`` m behind its line) stands
    more than ``margin`` m outside the robot's outline from above, ``extent`` (behind, ahead,
    right, left: m from ``xy`` along heading ``yaw`` and across it; behind and right
    negative)."""
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.array([leaf.point(r, a, off) for r in np.linspace(0.0, width, 12) for off in (0.0, -thickness)])
    rel = pts - np.asarray(xy, dtype=float)[:2]
    fwd, side = rel @ np.array([c, s]), rel @ np.array([-s, c])
    back, ahead, right, left = extent
    inside = ((fwd > back - margin) & (fwd < ahead + margin) & (side > right - margin) & (side < left + margin))
    return not bool(inside.any())


def face_rotation(d_xy: np.ndarray, pitch: float) -> np.ndarray:
    """Hand axes (columns): z (the approach) along the horizontal ``d_xy`` turned ``pitch``
    rad down, x horizontal, y downwards, as at a grasp (the closed fingers push with their
    tips)."""
    h = np.array([d_xy[0], d_xy[1], 0.0]) / math.hypot(d_xy[0], d_xy[1])
    z = math.cos(pitch) * h - math.sin(pitch) * _Z
    x = np.cross(-_Z, h)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def face_approach(leaf: LeafFrame, a: float, yaw: float) -> np.ndarray:
    """The hand's approach (horizontal, unit) on the doorway face of the leaf ``a`` rad open:
    the leaf's normal the way it opens, turned ``yaw`` rad towards the hinge. The wrist then
    stands towards the free edge, and the arm reaches round it: square to the face, the
    forearm came down on the edge, 2 cm off it (the arm-only IK's limit), short of the face."""
    return math.cos(yaw) * leaf.n(a) - math.sin(yaw) * leaf.e(a)


class FaceLaw(ForceLaw):
    """A hand controller (run in the robot's 100 Hz loop) on a pull door's doorway face,
    the open fingers' pads pushing it the way it opens (module docstring, steps 5 and 6).

    The set-point lies on the arc of radius :attr:`r_cmd` about the hinge, at the leaf
    angle :attr:`a_cmd`, ``face_offset`` behind the leaf's line (the doorway face; the hinge
    point lies on the outer face), at the height ``z``, the approach turned by
    :meth:`yaw_at` and pitched ``pitch`` down. The leaf's angle is read from the hand
    (:meth:`angle_of`). Modes:

    * ``"tare"``: the hand rests ``SETTLE_TICKS`` control ticks, then the wrist is tared;
    * ``"seek"``: the hand moves at ``seek_speed`` m/s along the arc until the push force
      (along the leaf's normal) stays over ``contact_n`` for 3 ticks; beyond ``lost_angle``
      it has missed the leaf (:attr:`lost`);
    * ``"push"``: the hand at ``push_speed`` m/s times ``clip((hold - F_n) / (hold - push),
      -1, 1)`` until it reads ``hold_angle``; then ``"hold"``. An impact (``F_n`` up
      ``REFLEX_RISE`` N in a tick) brings the set-point back to the hand, and the push
      resumes slowly (as :class:`dora_bt.skills.PushLeaf`'s);
    * ``"hold"``: the set-point stays (giving way as below); :meth:`push_on` pushes on;
    * ``"follow"``: ``a_cmd`` goes towards :attr:`a_goal` (which the behaviour sets), never
      above ``hold_angle``: down at up to ``follow_rate`` while the leaf presses on the
      fingers (the harder, the faster), at ``free_rate`` after a second without (a leaf its
      hinge's friction holds), up as a push; ``r_cmd`` towards :attr:`r_goal` at
      ``radial_speed``.

    In ``hold`` and ``follow``, pressed over ``give_n``, ``a_cmd`` gives way towards closing
    (:meth:`_give`), down to :attr:`a_floor`. The set-point never leads the hand by more
    than ``max_lead`` m along the normal (no wind-up against a leaf that does not move). It
    trips (:attr:`tripped`, a reason; the hand then holds where it is, rigidly) over
    ``force_limit`` for 30 ms, on an arm link pressed (:meth:`ForceLaw.arm_held`), on a seek
    or push that makes no degree of progress in ``STALL_S``, on a push that falls back
    ``BACK_DEG``, on a seek past ``lost_angle``, or (following) on an arm joint turning faster
    than ``SWING`` (:meth:`_swing`).
    """

    avoid_collisions = True  # the arm-only IK keeps the arm's links off the leaf (not the fingers)
    avoid_frames = False  # nor off the casing: the arm reaches across the doorway past it
    SETTLE_TICKS = 30
    CONTACT_TICKS = 3
    REFLEX_RISE = 15.0  # N in one control tick along the normal: an impact (as PushLeaf's)
    IMPACT_SCALE, RECOVER_S = 0.1, 2.0
    STALL_S = 4.0  # s the push may make no degree of progress
    BACK_DEG = 2.0  # deg the hand may fall back from the widest it has pushed the leaf
    SWING = 1.5  # rad/s an arm joint may turn at while the leaf is held as the base passes

    def __init__(self, robot, leaf: LeafFrame, T_start: np.ndarray, *, a_start: float, r: float,
                 face_offset: float, hold_angle: float, lost_angle: float, force_limit: float = 80.0,
                 contact_n: float = 5.0, push_n: float = 15.0, hold_n: float = 40.0, give_n: float = 25.0,
                 seek_speed: float = 0.03, push_speed: float = 0.06, follow_rate: float = 0.1,
                 free_rate: float = 0.03,
                 give_gain: float = 0.003, radial_speed: float = 0.03, max_lead: float = 0.02,
                 pitch: float = 0.0, yaw: float = 0.0, unwind: tuple[float, float, float] | None = None):
        self.robot, self.leaf = robot, leaf
        self.p0 = np.asarray(T_start, dtype=float)[:3, 3].copy()
        self.R0 = np.asarray(T_start, dtype=float)[:3, :3].copy()
        self.z = float(self.p0[2])
        self.a_cmd, self.r_cmd = float(a_start), float(r)
        self.a_goal, self.r_goal = float(hold_angle), float(r)
        self.face_offset, self.hold_angle, self.lost_angle = float(face_offset), float(hold_angle), float(lost_angle)
        self.force_limit, self.contact_n, self.push_n, self.hold_n = force_limit, contact_n, push_n, hold_n
        self.give_n, self.seek_speed, self.push_speed = give_n, seek_speed, push_speed
        self._f_n_prev = 0.0
        self._scale = 1.0  # of the push's speed: drops on an impact, recovers in RECOVER_S
        self.follow_rate, self.free_rate = follow_rate, free_rate
        self.give_gain, self.radial_speed = give_gain, radial_speed
        self.a_floor = -math.inf  # rad: the give goes no lower (the behaviour sets it)
        self._pressed_at: float | None = None
        self.max_lead, self.pitch, self.yaw = max_lead, pitch, yaw
        self.unwind = unwind  # rad: (from, to, until) of yaw_at
        self.force = WrenchConditioner(10, step_threshold=2.0 * force_limit)
        self.mode = "tare"
        self.ticks = 0
        self._contact = 0
        self._over_since: float | None = None
        self.peak_force = 0.0
        self.events: list[str] = []
        self.tripped: str | None = None
        self.lost = False
        self.f_n = 0.0
        self.angle = self.angle_of(self.p0)
        self.touched_at: float | None = None  # the leaf's angle (rad) when the fingers met it
        self._T_hold: np.ndarray | None = None
        self._progress: tuple[float, float] | None = None  # (t, angle) of the last degree of progress
        self._top = -math.inf  # rad: the widest the push has read the leaf
        self.T_goal: np.ndarray | None = None  # the set-point returned last

    def angle_of(self, p) -> float:
        """The leaf's angle (rad) with the hand on its doorway face: the hand's bearing plus
        the face's offset behind the leaf's line."""
        return self.leaf.bearing(p) + math.atan2(self.face_offset, max(self.leaf.radius(p), 0.1))

    def yaw_at(self, a: float) -> float:
        """The approach's turn towards the hinge (rad) with the leaf ``a`` rad open: ``yaw``,
        or with ``unwind = (start, to, until)``, ``yaw`` up to ``start`` and from there
        linearly to ``to`` at ``until`` (the leaf's edge, opening, came onto the forearm that
        reached round it, and the push stalled at 60 deg)."""
        if self.unwind is None or a <= self.unwind[0]:
            return self.yaw
        start, to, until = self.unwind
        s = min(1.0, (a - start) / max(until - start, 1e-3))
        return self.yaw + s * (to - self.yaw)

    def setpoint(self, a: float, r: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = face_rotation(face_approach(self.leaf, a, self.yaw_at(a)), self.pitch)
        T[:2, 3] = self.leaf.point(r, a, -self.face_offset)
        T[2, 3] = self.z
        return T

    def push_on(self, hold_angle: float, t: float) -> None:
        """From ``hold``: push the leaf on to ``hold_angle``."""
        self.hold_angle, self.mode, self._progress = float(hold_angle), "push", (t, self.angle)
        self._top = self.angle

    def follow(self) -> None:
        """From ``hold``: follow :attr:`a_goal` (and :attr:`r_goal`) from now on."""
        self.mode = "follow"

    def _follow(self, t: float, dt: float) -> None:
        goal = min(self.a_goal, self.hold_angle)
        pressed = self.f_n > self.contact_n
        self._pressed_at = t if pressed or self._pressed_at is None else self._pressed_at
        if self.a_cmd > goal:
            # Lowered only while the leaf presses on the fingers: a hand that drew away faster
            # than a leaf closing by its closer let it swing free, and it struck the gripper's
            # housing (101 N). A leaf the hinge's friction holds lets the hand go, slowly.
            if pressed:  # the harder the leaf presses, the faster (a leaf that bounced off a hand
                # lowering it at a fixed rate read 46-73 N)
                rate = self.follow_rate * min(1.0, (self.f_n - self.contact_n) / max(self.push_n - self.contact_n, 1.0))
            else:
                rate = self.free_rate if t - self._pressed_at > 1.0 else 0.0
            self.a_cmd = max(goal, self.a_cmd - rate * dt)
        elif self.f_n < self.hold_n:
            self.a_cmd = min(goal, self.a_cmd + self.push_speed / max(self.r_cmd, 0.2) * self._scale * dt)
        self._give(dt)
        step = self.radial_speed * dt
        self.r_cmd += min(step, max(-step, self.r_goal - self.r_cmd))

    def _swing(self) -> str | None:
        """An arm joint turning faster than ``SWING`` rad/s (the arm swinging through a
        singularity as the base passes the hand), as words, else None: a 1.05 m leaf met the
        swinging hand at 187 N (open_and_pass seed 127, episode 23)."""
        state = getattr(self.robot, "joint_state", None)
        if state is None:
            return None
        v = np.abs(np.asarray(state().velocity, dtype=float))
        if float(v.max()) <= self.SWING:
            return None
        return f"an arm joint swings at {float(v.max()):.1f} rad/s while the leaf is held (a singularity)"

    def _give(self, dt: float) -> None:
        """Pressed over ``give_n`` (the arm tracking a moving base presses the fingers' pads
        into the leaf: 1-2 mm read 45-64 N), the set-point gives way towards closing,
        ``give_gain`` m/s per N, no lower than :attr:`a_floor`."""
        if self.f_n > self.give_n:
            step = self.give_gain * (self.f_n - self.give_n) / max(self.r_cmd, 0.2) * dt
            self.a_cmd = max(min(self.a_floor, self.a_cmd), self.a_cmd - step)

    def _trip(self, why: str, T_world_hand: np.ndarray) -> None:
        self.tripped = why
        self.events.append(why)
        self._T_hold = np.asarray(T_world_hand, dtype=float).copy()
        # Held where it is, rigidly: with the arm's links kept off the leaf, a leaf closing onto
        # the arm drove it back, and the leaf after it, until the forearm met the far face's
        # lever (189 N; open_and_pass seed 125, episode 31).
        self.avoid_collisions = False

    def update(self, t: float, T_world_hand: np.ndarray, wrench, dt: float):
        self.ticks += 1
        if self._T_hold is not None:
            return self._T_hold, False
        if self.ticks <= self.SETTLE_TICKS or self.force.taring:
            if self.ticks > self.SETTLE_TICKS:
                self.sense(wrench, t, T_world_hand)
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = self.R0, self.p0
            return T, False
        if self.mode == "tare":
            self.mode = "seek"
        sample, f_norm = self.sense(wrench, t, T_world_hand)
        p_hand = np.asarray(T_world_hand, dtype=float)[:3, 3]
        self.angle = self.angle_of(p_hand)
        d = self.leaf.n(self.angle)
        self.f_n = -float(np.asarray(sample.force_world)[:2] @ d)  # the leaf pushes back against d
        held = self.arm_held(t, f_norm)
        if held:
            self._trip(held, T_world_hand)
            return self._T_hold, False
        if f_norm > self.force_limit:
            self._over_since = t if self._over_since is None else self._over_since
            if t - self._over_since >= 0.03 - 1e-9:
                self._trip(f"|F| {f_norm:.0f} N over the {self.force_limit:.0f} N limit on the leaf's doorway face "
                           f"at {math.degrees(self.angle):.0f} deg ({self.mode})", T_world_hand)
                return self._T_hold, False
        else:
            self._over_since = None
        if self.mode == "seek":
            if self._progress is None or self.angle > self._progress[1] + math.radians(1.0):
                self._progress = (t, self.angle)
            elif t - self._progress[0] > self.STALL_S:
                self._trip(f"the hand does not move on towards the face from {math.degrees(self.angle):.0f} deg "
                           f"(no degree in {self.STALL_S:.0f} s)", T_world_hand)
                return self._T_hold, False
            self._contact = self._contact + 1 if self.f_n > self.contact_n else 0
            if self._contact >= self.CONTACT_TICKS:
                self.mode, self.touched_at = "push", self.angle
                self._progress, self._top = (t, self.angle), self.angle
                self.events.append(f"the fingers met the leaf's doorway face at {math.degrees(self.angle):.0f} deg")
            elif self.angle > self.lost_angle:
                self.lost = True
                self._trip(f"no leaf met up to {math.degrees(self.lost_angle):.0f} deg", T_world_hand)
                return self._T_hold, False
            else:
                self.a_cmd += self.seek_speed / max(self.r_cmd, 0.2) * dt
        if self.f_n - self._f_n_prev > self.REFLEX_RISE:
            # An impact: the set-point back to the hand at once, the push resumed slowly (as
            # PushLeaf's: met at full speed, a 49 kg leaf read 90 N).
            self._scale = self.IMPACT_SCALE
            self.a_cmd = min(self.a_cmd, self.angle)
            self.events.append(f"impact: F_n rose {self.f_n - self._f_n_prev:.0f} N in one tick at "
                               f"{math.degrees(self.angle):.0f} deg")
        self._f_n_prev = self.f_n
        self._scale = min(1.0, self._scale + dt / self.RECOVER_S)
        if self.mode == "push":
            self._top = max(self._top, self.angle)
            if self.angle < self._top - math.radians(self.BACK_DEG):
                # The hand goes back while it pushes: the arm's links, kept off a leaf that
                # closes onto them, drive it back (the wrist feels nothing until the leaf meets
                # the gripper's housing).
                self._trip(f"the leaf drives the hand back from {math.degrees(self._top):.0f} to "
                           f"{math.degrees(self.angle):.0f} deg", T_world_hand)
                return self._T_hold, False
            if self.angle > self._progress[1] + math.radians(1.0):
                self._progress = (t, self.angle)
            elif t - self._progress[0] > self.STALL_S:
                self._trip(f"the leaf does not open further from {math.degrees(self.angle):.0f} deg "
                           f"(no degree in {self.STALL_S:.0f} s)", T_world_hand)
                return self._T_hold, False
            span = max(self.hold_n - self.push_n, 1.0)
            g = min(1.0, max(-1.0, (self.hold_n - self.f_n) / span))
            self.a_cmd += self.push_speed / max(self.r_cmd, 0.2) * (g * self._scale if g > 0 else g) * dt
            if self.angle >= self.hold_angle:
                self.mode, self.a_cmd = "hold", self.angle
        elif self.mode == "follow":
            swing = self._swing()
            if swing:
                self._trip(swing, T_world_hand)
                return self._T_hold, False
            self._follow(t, dt)
        elif self.mode == "hold":
            self._give(dt)
        T = self.setpoint(self.a_cmd, self.r_cmd)
        lead = float((T[:2, 3] - p_hand[:2]) @ d)
        if lead > self.max_lead:
            T[:2, 3] -= (lead - self.max_lead) * d
            self.a_cmd = min(self.a_cmd, self.angle_of(T[:3, 3]))
        self.T_goal = T
        return T, False

    def lag(self, T_world_hand: np.ndarray) -> float:
        """How far (m) the hand stands from the law's last set-point."""
        if self.T_goal is None:
            return 0.0
        return float(np.linalg.norm(np.asarray(T_world_hand, dtype=float)[:3, 3] - self.T_goal[:3, 3]))


def odom_pose(odom) -> np.ndarray:
    """T_world_base (4x4) from odometry."""
    T = np.eye(4)
    c, s = math.cos(odom.yaw), math.sin(odom.yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = odom.xy
    return T


class PullFaceHold:
    """:class:`dora_bt.behaviours.PassThrough`'s phases for a pull door held open from its
    doorway face (module docstring). Mixed into PassThrough: it uses its frame (``hinge``,
    ``lat``, ``n_open``, ``u``, ``width``, ``line_point``), its skills' polling (``_ended``),
    its failing (``_fail``) and its way of carrying the folded arm (``CarryHand``,
    ``TUCK_HAND``)."""

    SETTLE_S = 20.0  # s the leaf is given to come to rest after letting go
    LOOK_EVERY = 0.5  # s between its measurements meanwhile
    STILL_DEG = 1.0  # deg between two measurements: at rest
    MIN_DEG = 15.0  # deg: a leaf at rest nearer closed has swung shut
    SHIFT_S = 40.0  # s the base is given to drive onto the doorway's line
    SHIFT_SPEED = 0.2  # m/s, there (nothing held)
    ADVANCE = 0.4  # m the base may come nearer the leaf than the line's entry to reach behind it
    ADVANCE_MARGIN = 0.1  # m the leaf must stand clear of the base there
    PRE_DEG = 3.0  # deg behind where the leaf was measured the hand comes in
    PRE_OFF = 0.07  # m behind the doorway face
    SHORT_OK = 0.04  # m the hand may stop short of its place behind the face
    VIA_OK = 0.08  # m, and of the way's points before it
    EDGE_OFF = 0.12  # m the hand's way round keeps off the free edge
    FACE_IN = 0.05  # m from the free edge the hand pushes
    BELOW_LEVER = 0.22  # m below the lever the hand pushes (the far face's lever stands at its height)
    ROUND_ABOVE_LEVER = 0.25  # m above the lever the hand goes round the free edge
    HOLD_DEG = 95.0
    FOLLOW_MARGIN = 10.0  # deg
    R_MIN = 0.35  # m: the hand slides towards the hinge no nearer than this
    # m the hand may lag its hold before the base waits for it (stretched past the plane, the
    # arm lagged 2-4.5 cm and the hand bounced on the face, 98 N)
    LAG_WAIT = 0.03
    TIP = 0.03  # m the open fingers' pads stand out of the hand's point towards the face
    # deg the hand's approach points down from the leaf's normal: level, the wrist stood
    # beyond the hand, and behind a 0.72 m leaf at 58 deg the arm ran out of reach
    PITCH_DEG = 45.0
    UNWIND_FROM_DEG = 45.0  # deg: from this leaf angle the approach's turn unwinds (FaceLaw.yaw_at)
    UNWIND_TO_DEG = 20.0  # deg: its turn as the leaf reaches HOLD_DEG
    YAW_DEG = 65.0  # deg the approach turns from the leaf's normal towards the hinge (face_approach)

    # -- 1. settling (after PassThrough's unpressing and releasing) -------------------------
    def _catch_from_face(self, how: str) -> Status:
        """A pull leaf let go and watched swings shut (``how``), the base outside its swing."""
        self.event(f"the leaf swings shut when let go ({how}): letting it come to rest, to catch it from its "
                   f"doorway face")
        self._face = True
        self._start_settling()
        return Status.RUNNING

    def _start_settling(self) -> None:
        self._z_push = float(self._T_feel[2, 3]) - self.BELOW_LEVER
        self._home = skills.ArmHome()
        self._home.start(self.robot)
        self._looks: list[float] = []
        self._t_look = -math.inf
        self._phase, self._t_phase = "settling", self.robot.time

    def _measure_leaf(self) -> float | None:
        """The leaf's angle (rad) about the measured hinge, from the wrist camera's depth
        (:func:`dora_bt.perception.ajar.leaf_about_hinge`; the camera sees the outer face,
        on which the hinge's point lies); None where it does not see it."""
        found = leaf_about_hinge(self.robot.rgbd(), self.hinge, self.lat, self.n_open, self.width + 0.1)
        return None if found is None else math.radians(found.angle_deg)

    def _update_settling(self) -> Status:
        if self._ended(self._home, "folding the arm to look at the leaf") is None:
            return Status.RUNNING
        now = self.robot.time
        if now - self._t_look < self.LOOK_EVERY:
            return Status.RUNNING
        self._t_look = now
        a = self._measure_leaf()
        if a is not None:
            self._looks.append(a)
        still = len(self._looks) >= 2 and abs(self._looks[-1] - self._looks[-2]) < math.radians(self.STILL_DEG)
        if not still and now - self._t_phase < self.SETTLE_S:
            self.feedback_message = (f"watching the leaf come to rest: {math.degrees(self._looks[-1]):.0f} deg"
                                     if self._looks else "looking for the leaf")
            return Status.RUNNING
        if not self._looks:
            return self._fail("the leaf swings shut when let go, and the wrist camera does not see it")
        a = self._looks[-1]
        if a < math.radians(self.MIN_DEG):
            return self._fail(f"the leaf swings shut when let go: it came to rest at {math.degrees(a):.0f} deg")
        self.event(f"the leaf, let go, came to rest at {math.degrees(a):.0f} deg "
                   f"({now - self._t_phase:.0f} s): the base drives onto the doorway's line, to hold it open from "
                   f"its doorway face")
        odom = self.robot.odometry()
        # The arm folded over the base (as PassThrough's tuck), out of the leaf's way as the
        # base comes near it: at home, its fingers reached ahead of the base and met the leaf.
        from .doorway import CarryHand

        self._carry = CarryHand(self.robot, self._tucked_hand())
        self.robot.run_hand_controller(self._carry)
        s_entry = min(self._s(odom.xy), -(self.width + self.robot.dims.base_radius + self.ENTRY_MARGIN))
        self._follower = PathFollower(np.array([odom.xy, self.line_point + self.u * s_entry]), goal_yaw=self._heading,
                                      v_max=self.SHIFT_SPEED, omega_max=0.5, pos_tol=0.03, yaw_tol=np.deg2rad(3.0))
        self._phase, self._t_phase = "shifting", now
        return Status.RUNNING

    # -- 2. shifting -----------------------------------------------------------------------
    def _update_shifting(self, odom) -> Status:
        goal = odom_pose(odom) @ self._carry.T_base_hand
        if float(np.linalg.norm(self.robot.hand_pose()[:3, 3] - goal[:3, 3])) > 0.1 and \
                self.robot.time - self._t_phase < 8.0:
            self.robot.command_base(0.0, 0.0)
            self.feedback_message = "folding the arm over the base"
            return Status.RUNNING
        v, omega, done = self._follower.command(odom)
        self.robot.command_base(v, omega)
        self.feedback_message = "driving onto the doorway's line"
        if not done and self.robot.time - self._t_phase < self.SHIFT_S:
            return Status.RUNNING
        self.robot.command_base(0.0, 0.0)
        a = self._measure_leaf()
        if a is None:
            return self._fail("cannot see the leaf from the doorway's line")
        if a < math.radians(self.MIN_DEG):
            return self._fail(f"the leaf swung shut: it stands at {math.degrees(a):.0f} deg")
        # From the line's entry the whole swing is clear of the base, but a leaf far from open
        # is out of the arm's reach behind it (0.72 m at 38 deg: 4 cm short): the base comes
        # nearer, as far as leaves the leaf standing clear of it, and the hand pushes the leaf
        # from there as far as it stays clear; the base backs to the entry, and the hand
        # pushes it the rest of the way.
        self._s_entry = s0 = self._s(odom.xy)
        # The robot's outline from above, the arm folded (its own collision boxes, in the base's frame)
        c, sn = math.cos(odom.yaw), math.sin(odom.yaw)
        # (the boxes leave out the wrist's last link and the gripper: the hand's point, padded)
        hand = self.robot.hand_pose()[:2, 3]
        pad = [hand + 0.1 * np.array(d) for d in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        pts = np.vstack([np.asarray(b)[:, :2] for b in self.robot.body_boxes().values()] + [np.array(pad)]) - odom.xy
        fwd, side = pts @ np.array([c, sn]), pts @ np.array([-sn, c])
        self._extent = (float(fwd.min()), float(fwd.max()), float(side.min()), float(side.max()))
        self._leaf = LeafFrame(self.hinge, self.lat, self.n_open)
        s1 = s0
        for advance in np.arange(self.ADVANCE, 0.0, -0.05):
            if self._clear_at(s0 + advance, a, self.ADVANCE_MARGIN):
                s1 = s0 + advance
                break
        self._a_mid = math.radians(self.HOLD_DEG)
        if s1 > s0:
            a_mid = a
            while a_mid < math.radians(self.HOLD_DEG) and self._clear_at(s1, a_mid + math.radians(1.0), 0.05):
                a_mid += math.radians(1.0)
            self._a_mid = a_mid
            self._follower = PathFollower(self._line_path(s0, s1), goal_yaw=self._heading, v_max=self.SHIFT_SPEED,
                                          omega_max=0.4, pos_tol=0.02, yaw_tol=np.deg2rad(3.0))
        self._a_seen = a
        self._phase, self._t_phase = "nearing", self.robot.time
        return Status.RUNNING

    def _clear_at(self, s: float, a: float, margin: float) -> bool:
        """Whether the leaf ``a`` rad open stands ``margin`` m clear of the base on the
        doorway's line ``s`` m past the plane (negative: before it), heading through."""
        return footprint_clear_of_leaf(self._leaf, a, self.width, self.THICKNESS, self.line_point + self.u * s,
                                       self._heading, self._extent, margin)

    def _update_nearing(self, odom) -> Status:
        if self._a_mid < math.radians(self.HOLD_DEG):
            v, omega, done = self._follower.command(odom)
            self.robot.command_base(v, omega)
            self.feedback_message = "nearer the leaf along the doorway's line"
            if not done and self.robot.time - self._t_phase < 10.0:
                return Status.RUNNING
            self.robot.command_base(0.0, 0.0)
            a = self._measure_leaf()
            if a is None or a < math.radians(self.MIN_DEG):
                return self._fail("the leaf swung shut" if a is not None else "cannot see the leaf from near it")
            self._a_seen = a
        self._start_rounding(self._a_seen)
        return Status.RUNNING

    # -- 4. rounding -----------------------------------------------------------------------
    def _start_rounding(self, a0: float) -> None:
        leaf = self._leaf = LeafFrame(self.hinge, self.lat, self.n_open)
        self._a_seen = a0
        a_pc = self._a_pc = a0 - math.radians(self.PRE_DEG)
        z = self._z_push
        self._face_offset = self.THICKNESS + self.TIP
        r_far = self.width + self.EDGE_OFF
        self._r_push = self.width - self.FACE_IN
        R = face_rotation(face_approach(leaf, a_pc, math.radians(self.YAW_DEG)), math.radians(self.PITCH_DEG))

        def pose(xy, height):
            T = np.eye(4)
            T[:3, :3], T[:2, 3], T[2, 3] = R, xy, height
            return T

        # Round the edge above the lever's height (the arm comes round elbow up; at the push's
        # height it came round elbow down, and its forearm met the leaf's edge), then down
        # behind the face, clear of it.
        high = z + self.BELOW_LEVER + self.ROUND_ABOVE_LEVER
        self._ways = [pose(leaf.point(r_far, a0, self.EDGE_OFF), high),
                      pose(leaf.point(r_far, a_pc, -(self._face_offset + self.EDGE_OFF)), high),
                      pose(leaf.point(self._r_push, a_pc, -(self._face_offset + self.PRE_OFF)), z)]
        # The fingers open: their pads (soft) meet the face, not the housing's corner (turned
        # towards the hinge, the closed fingers' housing led them by 1.2 cm, and the hand
        # bounced on the leaf, 47-90 N).
        self.robot.command_gripper(GRIPPER_OPEN)
        self._stall = []
        self._next_way()
        self._phase = "rounding"
        self.event(f"the leaf stands at {math.degrees(a0):.0f} deg: the hand goes round its free edge to its "
                   f"doorway face")

    def _next_way(self) -> None:
        T = self._ways.pop(0)
        last = not self._ways
        self._move = skills.MoveHand(T, tol_m=0.01 if last else 0.03, tol_rad=0.05 if last else 0.2,
                                     settle_s=0.1 if last else 0.0, timeout=8.0, avoid_collisions=True)
        self._move.start(self.robot)

    def _update_rounding(self) -> Status:
        result = self._ended(self._move, "the hand round the leaf's free edge")
        if result is None:
            # The last leg, in behind the face: the arm's links kept off the leaf's edge can
            # leave the hand a few centimetres short of it (2.5 cm on a 0.72 m leaf at 38 deg);
            # the law's seek starts from wherever the hand stops behind the face.
            p = self.robot.hand_pose()[:3, 3]
            off = float(np.linalg.norm(p - self._move.T_goal[:3, 3]))
            self._stall.append((self.robot.time, p))
            self._stall = [(t, q) for t, q in self._stall if self.robot.time - t <= 0.5]
            still = self.robot.time - self._stall[0][0] >= 0.45 and float(np.linalg.norm(p - self._stall[0][1])) < 0.002
            if off < (self.SHORT_OK if not self._ways else self.VIA_OK) and still:
                self.robot.stop()
                result = skills.SkillResult(skills.SUCCESS, f"stopped {off * 100:.1f} cm short")
        if result is None:
            return Status.RUNNING
        if result.status == skills.FAILURE:
            return self._fail(f"the hand did not get round the leaf's free edge (leg {3 - len(self._ways)} of 3): "
                              f"{result.message}")
        if self._ways:
            self._next_way()
            self._stall = []
            return Status.RUNNING
        self._law = FaceLaw(self.robot, self._leaf, self.robot.hand_pose_commanded(), a_start=self._a_pc,
                            r=self._r_push, face_offset=self._face_offset, hold_angle=self._a_mid,
                            lost_angle=self._a_seen + math.radians(10.0), force_limit=self.force_limit,
                            pitch=math.radians(self.PITCH_DEG), yaw=math.radians(self.YAW_DEG),
                            unwind=(math.radians(self.UNWIND_FROM_DEG), math.radians(self.UNWIND_TO_DEG),
                                    math.radians(self.HOLD_DEG)))
        self.robot.run_hand_controller(self._law)
        self._phase = "catching"
        return Status.RUNNING

    # -- 5. catching -----------------------------------------------------------------------
    def _update_catching(self) -> Status:
        law = self._law
        self.peak_force_n = max(self.peak_force_n or 0.0, law.peak_force)
        if law.tripped is not None:
            if law.lost:
                return self._fail(f"the hand found no leaf behind where it was let go ({law.tripped}): it swung shut")
            return self._fail(f"catching the leaf from its doorway face: {law.tripped}; the hand holds where it is")
        self.feedback_message = f"{law.mode}: the leaf at {math.degrees(law.angle):.0f} deg, {law.f_n:.0f} N"
        if law.mode != "hold":
            return Status.RUNNING
        if law.hold_angle < math.radians(self.HOLD_DEG) - 1e-6:
            self.event(f"the leaf held at {math.degrees(law.angle):.0f} deg, as far as it stays clear of the base: "
                       f"the base backs {self._s(self.robot.odometry().xy) - self._s_entry:.2f} m to the line's entry")
            self._phase, self._t_phase = "backing_off", self.robot.time
            return Status.RUNNING
        self.event(f"holding the leaf open from its doorway face at {math.degrees(law.angle):.0f} deg "
                   f"(met at {math.degrees(law.touched_at or law.angle):.0f} deg): driving through the doorway, "
                   f"the leaf lowered behind the base")
        law.follow()
        odom = self.robot.odometry()
        # Onto the doorway's line outside the leaf's swing (the opening left the base in line
        # with the open leaf), and along it through the doorway.
        s_entry = min(self._s(odom.xy), -(self.width + self.robot.dims.base_radius + self.ENTRY_MARGIN))
        path = np.vstack([odom.xy, self._line_path(s_entry, self._goal_s())])
        self._follower = PathFollower(path, goal_yaw=self._heading, v_max=self.speed, omega_max=0.4, pos_tol=0.03,
                                      yaw_tol=np.deg2rad(5.0))
        self._phase = "passing"
        return Status.RUNNING

    def _update_backing_off(self, odom) -> Status:
        law = self._law
        self.peak_force_n = max(self.peak_force_n or 0.0, law.peak_force)
        if law.tripped is not None:
            self.robot.command_base(0.0, 0.0)
            return self._fail(f"holding the leaf from its doorway face as the base backed: {law.tripped}")
        if self._s(odom.xy) > self._s_entry + 0.01 and self.robot.time - self._t_phase < 15.0:
            self.robot.command_base(-0.08, 0.0)
            self.feedback_message = "backing to the line's entry, the leaf held"
            return Status.RUNNING
        self.robot.command_base(0.0, 0.0)
        law.push_on(math.radians(self.HOLD_DEG), self.robot.time)
        self._phase = "catching"
        return Status.RUNNING

    # -- 6. passing ------------------------------------------------------------------------
    def _strip(self, odom) -> tuple[float, float]:
        """(the base's side nearest the hinge, m along the closed leaf; its rear, m along the
        opening normal): from its footprint's corners, by odometry."""
        c, s = math.cos(odom.yaw), math.sin(odom.yaw)
        fwd, left = np.array([c, s]), np.array([-s, c])
        corners = [odom.xy + fwd * a * self.base_length / 2 + left * b * self.base_width / 2
                   for a in (-1, 1) for b in (-1, 1)]
        lat = [self._leaf.coords(p)[0] for p in corners]
        rear = [self._leaf.coords(p)[1] for p in corners]
        return min(lat), max(rear)

    def _update_passing(self, odom) -> Status:
        law = self._law
        self.peak_force_n = max(self.peak_force_n or 0.0, law.peak_force)
        if law.tripped is not None:
            self.robot.command_base(0.0, 0.0)
            return self._fail(f"holding the leaf from its doorway face as the base passed: {law.tripped}; the hand "
                              f"holds where it is")
        error = law.lag(self.robot.hand_pose())
        if error > self.max_hand_error:
            self.robot.command_base(0.0, 0.0)
            self.robot.run_hand_controller(None)
            return self._fail(f"the arm cannot hold the leaf from here: the hand is {error * 100:.0f} cm off its hold "
                              f"{self._s(odom.xy):.2f} m past the plane")
        lateral, rear = self._strip(odom)
        beta = strip_bearing(lateral, rear, self.width + 0.03)
        law.a_goal = max(beta + math.radians(self.FOLLOW_MARGIN), 0.0)
        law.a_floor = max(beta + math.radians(3.0), 0.0)
        shoulder = (np.array([odom.xy[0], odom.xy[1]]) + self.robot.dims.T_base_shoulder[0, 3]
                    * np.array([math.cos(odom.yaw), math.sin(odom.yaw)]))
        along = float((shoulder - self._leaf.h) @ self._leaf.e(law.a_cmd))
        law.r_goal = min(self._r_push, max(self.R_MIN, along))
        v, omega, done = self._follower.command(odom)
        if error > self.LAG_WAIT:
            v, omega = 0.0, 0.0  # the arm lags its hold: the base waits for it
        self.robot.command_base(v, omega)
        s = self._s(odom.xy)
        self.feedback_message = (f"through the doorway, the leaf held at {math.degrees(law.angle):.0f} deg, "
                                 f"{self._goal_s() - s:.2f} m to go")
        if done or s >= self._goal_s() - 0.03:
            self.robot.command_base(0.0, 0.0)
            self._release = skills.Release(backoff=0.12)
            self._release.start(self.robot)
            self._phase = "clearing"
            self.event(f"{s:.2f} m past the plane: letting go of the leaf's doorway face "
                       f"(at {math.degrees(law.angle):.0f} deg)")
        return Status.RUNNING
