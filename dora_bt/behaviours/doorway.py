"""Through the doorway: after the opening, drive the base wholly past the door's plane.

:class:`PassThrough` follows :class:`dora_bt.behaviours.AdaptiveOpen` in
``trees/open_and_pass.xml``; the hand still holds the handle, the leaf stands at about
90 deg. Everything is planned from the door as perceived (the ``DoorTarget`` and the
``DoorEstimate``'s width) and followed on odometry.

The doorway's frame: ``lat`` along the closed door from the hinge towards the latch edge,
``u`` through the doorway, away from the side the robot stands on. The base drives along
the line through the middle of the gap between the open leaf (at the hinge, ``THICKNESS``
thick) and the latch jamb, heading along ``u``.

* Push door: the leaf stands on the far side, the robot in the doorway behind it (the
  opening's base servo drove it there), the hand on the lever of the leaf's doorway face. The
  hand first feels the leaf as a pull door's (below). Over ``FEEL_N`` (or with ``hold``) the
  arm keeps the hand on the handle (:class:`HoldDoor`: it gives way to the force along the
  leaf, not across it, and the arm-only IK keeps the arm's links off the leaf) while the base
  drives through, so a closer cannot swing the leaf onto the base. The hold first turns the
  leaf to ``WIDE_DEG`` by its lever, the base still (at the opening's 96 deg, 10 of 79 random
  push doors failed the hold as the base passed the hand; at 104 deg, 2 did, one of them held
  at 96 deg; the turn starts from rest, :meth:`HoldDoor.turn`). The hand lets go once the whole
  base is out of the leaf's swing (the disc of the door's width about the hinge, plus
  ``margin``), or once it is past the plane and ``REACH_CLEAR`` outside the swing where the arm
  reaches its limit first (the hand ``REACH_ERROR`` behind its hold); the leaf may then close
  behind the robot.
  Otherwise the hand turns the lever back up to its rest (about the spindle, until the bar is
  level: opened round a pressed lever, the fingers had nothing to close on again), lets go,
  backs off and watches the leaf as a pull door's. A leaf that swings shut comes towards the
  hand, which stands between it and the base: the hand goes back to where it held the lever,
  pushing the leaf back open, takes the lever again and holds the door as above. A leaf that
  stays is passed with nothing held: the arm folds over the base where it stands (the base is
  out of the far side's swing) and the base drives from there along the gap's line. (The feel
  alone does not tell them apart: the F/T bias reaches 2 N; on 47 random push doors, leaves
  that stayed when let go read -6.5 to +2.7 N, and one that swung shut +1.9 N.)
* Pull door: the leaf stands on the robot's side, the hand on the lever of its outer face (the
  face turned away from the doorway). The hand first feels the leaf: it eases it ``FEEL_EASE``
  m towards closing over ``FEEL_S`` s and averages the wrist force along that way (a leaf that
  closes by itself keeps pulling; one the hinge's friction holds has to be pushed). Over
  ``FEEL_N`` the leaf may have a closer that would swing it shut across the base's way once let
  go: with the base standing in the leaf's swing, FAILURE, naming it, with the door held open
  (from there it cannot be let go and caught from its doorway face); with the base outside it,
  the leaf is let go and watched all the same (leaves that read 5-6 N stayed when let go, and a
  4.5 N cap held 4 such leaves of 160 random doors open and failed them).
  Otherwise the hand turns the lever back up to its rest (as a push door's), lets go, backs
  ``WATCH_BACKOFF`` m off the face and watches it with the wrist camera for ``WATCH_S`` s (the
  median depth of a patch at the image's centre, along the hand's approach axis): a face that
  moves ``WATCH_MOVED`` m away is a leaf swinging shut, and so is a first depth more than
  ``WATCH_FAR`` beyond ``WATCH_BACKOFF`` (the leaf swung out of the patch while the hand let
  go). With the base outside its swing, such a leaf is let come to rest and held open from its
  doorway face while the base passes (:class:`dora_bt.behaviours.doorface.PullFaceHold`); else
  FAILURE, naming it. A leaf that stays is passed with nothing held: the base backs straight
  away, the hand carried with it (:class:`CarryHand`), until the hand and the folded arm's
  hand (``TUCK_HAND``) are outside the leaf's swing by ``HOME_MARGIN``; the arm folds over the
  base (its links kept off the leaf by the arm-only IK; a joint-space move home swept the leaf
  shut); the line through the gap is centred on the base's and the folded arm's extent (the
  robot's own collision boxes: :meth:`dora_bt.interface.Robot.body_boxes`), and the base
  drives onto it outside the leaf's swing and along it through the doorway.

SUCCESS when the base's centre is ``past`` m (plus half its length) beyond the door's
plane and out of the leaf's swing, the door let go; FAILURE, after letting go, when the
hand force passes ``force_limit`` while holding (push) or the hand falls ``max_hand_error``
m off its hold (the arm cannot reach), or on ``timeout``.
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.ports import PortInformation

from ..control import ButterworthLowPass
from ..navigation import PathFollower
from ..perception import DoorEstimate
from .. import skills
from ..skills.skill import GRIPPER_OPEN
from ..skills.target import _rotation
from .base import RobotBehaviour, Status, parameter
from .doorface import PullFaceHold
from .doorface import odom_pose as _base_pose


_Z = np.array([0.0, 0.0, 1.0])


def _unit(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)[:2]
    return v / np.linalg.norm(v)


class CarryHand:
    """A hand controller (run in the robot's 100 Hz loop) that carries the hand with the
    base: its goal is ``T_base_hand`` (4x4, the base's frame, from odometry), which the
    behaviour may change (the robot's set-point moves there within the hand's speed
    limits). The arm-only IK keeps the arm's links off the door leaves meanwhile."""

    avoid_collisions = True

    def __init__(self, robot, T_base_hand: np.ndarray):
        self.robot, self.T_base_hand = robot, np.array(T_base_hand, dtype=float)

    def update(self, t: float, T_world_hand: np.ndarray, wrench, dt: float):
        return _base_pose(self.robot.odometry()) @ self.T_base_hand, False


class HoldDoor:
    """A hand controller (:class:`dora_bt.interface.HandController`, run in the robot's
    100 Hz loop) that holds the hand where it is and gives way to the force on it: the
    set-point moves ``gain`` m/s per N along the filtered, tared force, at most
    ``max_give`` m from the hold, but not across the leaf (``across``: there the force
    is the closer's). The hand lags its set-point while the base moves under the arm; the
    give keeps that lag from loading the hinge along the leaf. (Of the 4 of 11 random
    push doors a stiff hold lost at 82-91 N, the traced ones were the upper arm meeting
    the leaf: ``avoid_collisions`` answers those; the give alone was not measured.)"""

    avoid_collisions = True  # the arm-only IK keeps the arm's links off the leaf the base passes
    # but not off the casing: as the base passed a narrow push leaf's hand, the arm swung its
    # shoulder past a singularity, the casing's rows stopped the forearm 2 cm off it, and the
    # hand was wrenched on the lever (86 N; open_and_pass seed 113, episode 3).
    avoid_frames = False

    def __init__(self, T_hold: np.ndarray, gain: float = 0.001, cutoff_hz: float = 5.0, tare_samples: int = 10,
                 max_give: float = 0.2, robot=None, force_limit: float = math.inf):
        self.T = np.array(T_hold, dtype=float)
        self.p0 = self.T[:3, 3].copy()
        self.gain, self.max_give, self.tare_samples = gain, max_give, tare_samples
        self._filter = ButterworthLowPass(cutoff_hz)
        self._tare: list[np.ndarray] = []
        self.f0: np.ndarray | None = None
        self.force = np.zeros(3)  # N, tared and filtered, world frame
        self.across: np.ndarray | None = None  # unit, horizontal, normal to the leaf (no give along it)
        self.peak_force_n = 0.0
        # Over the limit the fingers open from the control loop (as AdaptiveOpen's do): at
        # the tree's 20 Hz an arm link that met the leaf took |F| 13 N past an 80 N limit.
        self.robot, self.force_limit = robot, float(force_limit)
        self.tripped: float | None = None  # |F| (N) when the limit tripped
        self._sweep: tuple[np.ndarray, float] | None = None  # (point on the hinge axis, rate rad/s signed)
        self.sweep_left = 0.0  # rad still to turn
        self.sweep_ramp_s = 0.75  # s the turn takes to reach its rate from rest, and to stop from it
        self._sweep_w = 0.0  # rad/s the turn goes at now
        self.sweep_force = 40.0  # N: the turn stops at this hand force
        self.sweep_stopped: float | None = None  # |F| (N) when it stopped the turn

    def turn(self, hinge_point: np.ndarray, angle: float, rate: float) -> None:
        """Turn the hold about the vertical through ``hinge_point`` by ``angle`` rad (signed,
        about +z) at ``rate`` rad/s: the leaf turned by its lever, the give along it taking
        up the hinge estimate's error. The turn stops where the hand force reaches
        ``sweep_force`` (the leaf's stop, a wall behind it: without that check, aimed at an
        angle read 6 deg low, some 111 deg, past the simulated doors' 110 deg stop, 8 of 8
        traced holds tripped the 80 N limit. Turned by a MoveHand instead, the hand force
        reached 174 N; that was not traced). The rate is reached from rest, and left to stop,
        over ``sweep_ramp_s``: started at its rate, a 54 kg leaf's inertia read 40 N at the
        hand within 0.1 s, and the turn stopped as though the leaf had met its stop
        (open_and_pass seed 103/35; at 95 deg, the base then passed the hand and the arm lost
        it)."""
        self._sweep = (np.asarray(hinge_point, dtype=float).copy(), math.copysign(abs(rate), angle))
        self.sweep_left = abs(float(angle))
        self._sweep_w = 0.0

    def _turn_step(self, dt: float) -> None:
        point, rate = self._sweep
        accel = abs(rate) / self.sweep_ramp_s
        # Trapezoidal: up at accel from rest, at the rate, down at accel to stop where it ends.
        w = min(abs(rate), self._sweep_w + accel * dt, math.sqrt(2.0 * accel * self.sweep_left))
        self._sweep_w = w = max(w, accel * dt)
        step = math.copysign(min(w * dt, self.sweep_left), rate)
        self.sweep_left -= abs(step)
        R = _rotation(_Z, step)
        self.T[:3, :3] = R @ self.T[:3, :3]
        self.T[:3, 3] = point + R @ (self.T[:3, 3] - point)
        self.p0 = point + R @ (self.p0 - point)
        if self.across is not None:
            self.across = R @ self.across

    def update(self, t: float, T_world_hand: np.ndarray, wrench, dt: float):
        f = np.asarray(wrench.force_world, dtype=float)
        if self.f0 is None:
            self._tare.append(f)
            if len(self._tare) >= self.tare_samples:
                self.f0 = np.mean(self._tare, axis=0)
            return self.T, False
        self.force = self._filter.update(f - self.f0, dt)
        f_norm = float(np.linalg.norm(self.force))
        self.peak_force_n = max(self.peak_force_n, f_norm)
        if self.tripped is not None:
            return self.T, False
        if f_norm > self.force_limit:
            self.tripped = f_norm
            if self.robot is not None:
                self.robot.command_gripper(GRIPPER_OPEN)
            return self.T, False
        if self.sweep_left > 0.0:
            if f_norm > self.sweep_force:
                self.sweep_left = 0.0  # the leaf resists (its stop, a wall): held where it is
                self.sweep_stopped = f_norm
            else:
                self._turn_step(dt)
        # Give way along the leaf (radially) and vertically, not across it: across, the
        # force is the closer's, and giving way to it would let the door close.
        f = self.force if self.across is None else self.force - (self.force @ self.across) * self.across
        p = self.T[:3, 3] + self.gain * f * dt
        give = p - self.p0
        if np.linalg.norm(give) > self.max_give:
            p = self.p0 + give * self.max_give / np.linalg.norm(give)
        self.T[:3, 3] = p
        return self.T, False


class PassThrough(PullFaceHold, RobotBehaviour):
    """Drive through the doorway of the door just opened (module docstring)."""

    INPUT_PORTS = {
        "target": PortInformation(data_type=skills.DoorTarget, description="the door as perceived (DoorTarget)"),
        "door": PortInformation(data_type=DoorEstimate, required=False,
                                description="the DoorEstimate (its width; else the handle's radius + 10 cm)"),
        "past": parameter(float, 0.25, "end with the base's footprint this far past the door's plane (m)"),
        "margin": parameter(float, 0.12, "push door: let go once the base is this far outside the leaf's swing (m)"),
        "speed": parameter(float, 0.1, "base speed through the doorway (m/s)"),
        "force_limit": parameter(float, 80.0, "let go and fail above this hand force while holding the door (N)"),
        "max_hand_error": parameter(float, 0.05, "fail when the hand is this far from its hold (m)"),
        "hold": parameter(bool, False, "push door: hold the leaf open while the base passes even when it stays "
                                       "open by itself (else one that stays is let go and passed with nothing held)"),
        "timeout": parameter(float, 150.0, "give up after this long (s of robot time; a pull door let go takes some "
                                           "40-50 s, one held from its doorway face some 70-90 s)"),
    }
    OUTPUT_PORTS: dict = {}

    THICKNESS = 0.05  # m, taken for the leaf (DoorSpec's range reaches 0.06)
    JAMB_GAP = 0.01  # m, the leaf's gap to the jamb
    FEEL_S = 1.0  # s the held lever is felt for before letting go of a pull door
    FEEL_EASE = 0.015  # m the hand eases the leaf towards closing meanwhile
    FEEL_N = 3.0  # N towards closing above which the leaf is taken to swing shut when let go (F/T bias <= 2 N)
    WIDE_DEG = 104.0  # deg: a push leaf held while the base passes is first turned this wide
    WIDEN_RATE = 8.0  # deg/s it is turned at
    UNPRESS_S = 3.0  # s the hand is given to turn a push door's lever back up before letting go
    RETAKE_S = 4.0  # s the hand is given to get back to a push door's lever that swings shut
    WATCH_BACKOFF = 0.3  # m the hand backs off a pulled leaf's face: the depth camera's range starts at 0.2 m
    WATCH_PATCH_PX = 30  # half-size (px) of the image patch the leaf's face is watched in
    WATCH_S = 1.5  # s the leaf is watched after letting go
    WATCH_MOVED = 0.01  # m the face may move away from the hand in that time and count as staying
    WATCH_FAR = 0.25  # m beyond WATCH_BACKOFF: a first depth farther than this is not the face let go of
    PASS_S = 30.0  # s from a pull leaf's watch until the base is past its free edge (26 s on the two traced)
    HOME_MARGIN = 0.15  # m
    REACH_ERROR = 0.01  # m the hand lags a push door's hold: the arm at its reach (a hold lags 0.1-0.6 cm)
    REACH_CLEAR = 0.05  # m outside the leaf's swing the base must stand to let go there, short of ``margin``
    MAX_BACK = 1.0  # m the base backs away at most before the arm folds
    BACK_LOOK = 0.15  # m behind the base's rear edge the map must be free to back on
    TUCK_HAND = (0.4, 0.0, 1.55)  # m, base frame: the hand over the arm's base, the links folded over the base
    MIN_ROOM = 0.02  # m beside the robot on either side in the gap, at least
    HOME_S = 8.0  # s the arm is given to fold
    ENTRY_MARGIN = 0.1  # m: the base turns onto the doorway's line this far outside the leaf's swing
    # the phases whose step takes odometry
    _ON_ODOMETRY = frozenset({"holding", "backing", "tucking", "driving", "shifting", "nearing", "backing_off",
                              "passing"})

    def __init__(self, name: str, **kwargs):
        super().__init__(name=name, **kwargs)
        self.peak_force_n: float | None = None
        self._phase = ""
        self._error = ""

    # -- geometry ------------------------------------------------------------------
    def _frame(self, target: skills.DoorTarget, door) -> None:
        t = target.closed()
        self.hinge = np.asarray(t.p_hinge_world, dtype=float)[:2]
        self.lat = _unit(t.latch_dir_world)
        self.n_open = _unit(t.n_open_world)
        self.push = t.opens == "push"
        self.u = self.n_open if self.push else -self.n_open
        radius = float(np.linalg.norm((t.p_handle_world - t.p_hinge_world)[:2]))
        self.width = float(door.width) if door is not None and getattr(door, "width", None) else radius + 0.1
        dims = self.robot.dims
        self.base_length, self.base_width = dims.base_length, dims.base_width
        # The line through the middle of the gap between the open leaf and the latch jamb.
        middle = (self.THICKNESS + self.width + self.JAMB_GAP) / 2
        self.line_point = self.hinge + self.lat * middle
        self.lateral_room = (self.width + self.JAMB_GAP - self.THICKNESS) / 2 - self.base_width / 2

    def _s(self, xy: np.ndarray) -> float:
        """How far (m) ``xy`` lies along ``u`` past the door's plane."""
        return float((np.asarray(xy)[:2] - self.hinge) @ self.u)

    def _goal_s(self) -> float:
        """Where the base's centre stops along ``u``: the footprint ``past`` beyond the
        plane, and (push) out of the leaf's swing by ``margin``."""
        s = self.past + self.base_length / 2
        if self.push:
            # The rear corner on the hinge side is the nearest to the hinge.
            side = max(0.0, (self.THICKNESS + self.width + self.JAMB_GAP) / 2 - self.base_width / 2)
            reach = self.width + self.margin
            s = max(s, self.base_length / 2 + math.sqrt(max(reach ** 2 - side ** 2, 0.0)))
        return s

    def _line_path(self, s0: float, s1: float) -> np.ndarray:
        return np.array([self.line_point + self.u * s0, self.line_point + self.u * s1])

    # -- lifecycle -----------------------------------------------------------------
    def initialise(self) -> None:
        self.past, self.margin = float(self.get_input("past")), float(self.get_input("margin"))
        self.speed, self.force_limit = float(self.get_input("speed")), float(self.get_input("force_limit"))
        self.max_hand_error = float(self.get_input("max_hand_error"))
        self.timeout = float(self.get_input("timeout"))
        self.hold = bool(self.get_input("hold"))
        self._t0 = self.robot.time
        self._error = ""
        self.peak_force_n = 0.0
        target = self.input_or_none("target")
        if target is None:
            self._phase, self._error = "failed", "no target on the blackboard"
            return
        self._frame(target, self.input_or_none("door"))
        self.handle_length = float(target.handle_length)
        self._handle_closed = np.asarray(target.closed().p_handle_world, dtype=float)
        self._heading = math.atan2(self.u[1], self.u[0])
        odom = self.robot.odometry()
        if self.lateral_room < 0.0:
            self._phase, self._error = "failed", (f"doorway too narrow: {self.width:.2f} m leaves "
                                                  f"{self.lateral_room * 100:.0f} cm beside the base")
            return
        # First feel whether the leaf pulls the hand towards closing (a closer). A pull door's
        # leaf stands on the robot's side, the hand on the lever of its outer face; a push
        # door's on the far side, the hand on the lever of its doorway face.
        self._feel = []
        self._face = False  # a pull door held from its doorway face (PullFaceHold)
        self._phase = "feeling"
        self._t_phase = self.robot.time

    def _bearing(self, p: np.ndarray) -> float:
        """How ``p`` bears from the hinge (rad): from the closed leaf's direction towards the
        side it opens to."""
        d = np.asarray(p, dtype=float)[:2] - self.hinge
        return math.atan2(float(d @ self.n_open), float(d @ self.lat))

    def _leaf_angle(self, p: np.ndarray) -> float:
        """The leaf's angle (rad; 0 closed) with the hand at ``p`` on the lever's bar: its
        bearing, less the closed bar's (the bar stands off the leaf's face)."""
        return self._bearing(p) - self._bearing(self._handle_closed)

    def _start_widening(self) -> None:
        """Push door: hold it, the hold first turning the leaf to ``WIDE_DEG`` by its lever
        (the hand along the arc about the hinge at ``WIDEN_RATE``; the base waits). At 96 deg,
        10 of 79 random push doors (open_and_pass seeds 83-89) failed the hold as the base
        passed the hand (8 with the arm 5 cm off it, 2 at the force limit); at 104 deg, 2 did
        (one of them held at 96 deg, the other not). The hand holds more to the hinge's side
        of the base's way, and the leaf stands clear of it."""
        T = self.robot.hand_pose_commanded()
        angle = self._leaf_angle(T[:3, 3])
        turn = math.radians(self.WIDE_DEG) - angle
        self._start_holding(self.robot.odometry())
        if turn > 0.0:
            # The sense about the vertical that takes the hand away from the closed leaf.
            d, t_open = T[:2, 3] - self.hinge, -self._closing_direction()
            sense = 1.0 if d[0] * t_open[1] - d[1] * t_open[0] > 0 else -1.0
            self._hold.turn(np.array([*self.hinge, T[2, 3]]), sense * turn, math.radians(self.WIDEN_RATE))
            self.event(f"push door: turning the leaf {math.degrees(turn):.0f} deg wider by its lever, "
                       f"from {math.degrees(angle):.0f} to {self.WIDE_DEG:.0f} deg, "
                       f"before the base drives")

    def _update_restoring(self) -> Status:
        off = float(np.linalg.norm(self.robot.hand_pose_commanded()[:3, 3] - self._T_feel[:3, 3]))
        if off > 0.002 and self.robot.time - self._t_phase < self.FEEL_S:
            self.feedback_message = "back to where the opening left the hand"
            return Status.RUNNING
        self._start_widening()
        return Status.RUNNING

    def _start_holding(self, odom) -> None:
        """Push door: hold the leaf open with the arm, the hand where it is commanded, while
        the base drives through."""
        self._hold = HoldDoor(self.robot.hand_pose_commanded(), robot=self.robot, force_limit=self.force_limit)
        # The leaf's normal: across the hand's bearing from the hinge.
        t_close = self._closing_direction()
        self._hold.across = np.array([t_close[0], t_close[1], 0.0])
        self.robot.run_hand_controller(self._hold)
        s_goal = self._goal_s()
        self._follower = PathFollower(self._line_path(max(self._s(odom.xy), -0.5), s_goal), goal_yaw=self._heading,
                                      v_max=self.speed, omega_max=0.4, pos_tol=0.03, yaw_tol=np.deg2rad(5.0))
        self._phase = "holding"
        self.event(f"push door: holding it open while the base drives {s_goal - self._s(odom.xy):.2f} m "
                   f"through the doorway, out of the leaf's swing")


    # -- pull door -----------------------------------------------------------------
    def _face_depth(self) -> float | None:
        """The median distance (m) along the hand's approach axis from the wrist camera to
        what the camera sees in a patch at its image's centre (the leaf's outer face, the
        lever below the patch); None with too few valid depth pixels."""
        frame = self.robot.rgbd()
        h, w = frame.depth.shape
        mask = np.zeros((h, w), dtype=bool)
        r = self.WATCH_PATCH_PX
        mask[h // 2 - r:h // 2 + r, w // 2 - r:w // 2 + r] = True
        points = frame.points_world(mask)
        if len(points) < r * r:
            return None
        return float(np.median((points - self._T_watch[:3, 3]) @ self._T_watch[:3, 2]))

    def _closing_direction(self) -> np.ndarray:
        """Unit, horizontal (x-y): the way the hand on the leaf moves as the leaf closes,
        from the hand's bearing about the measured hinge."""
        p = self.robot.hand_pose()[:3, 3][:2]
        radial = _unit(p - self.hinge)
        perp = np.array([-radial[1], radial[0]])
        closed = self.hinge + self.lat * float(np.linalg.norm(p - self.hinge))
        return perp if float(perp @ (closed - p)) >= 0 else -perp

    def _update_feeling(self) -> Status:
        """Feel the leaf through the held lever: ease the hand ``FEEL_EASE`` m the way the
        leaf closes, slowly, and average the wrist force along that way (horizontal: the
        gripper's weight does not enter it) over the second half. A leaf that closes by
        itself keeps pulling the hand; one its hinge's friction holds must be pushed, and
        the force drops or turns. (Held still, the hand carries the closer's whole torque,
        friction or not: a 3 N m/rad closer under 6 N m of friction read 5 N.)"""
        if not self._feel:
            self._t_close = self._closing_direction()
            self._T_feel = self.robot.hand_pose_commanded()
        elapsed = self.robot.time - self._t_phase
        T = self._T_feel.copy()
        T[:2, 3] += self._t_close * min(self.FEEL_EASE, self.FEEL_EASE * elapsed / self.FEEL_S)
        self.robot.command_hand(T)
        force = np.asarray(self.robot.wrench().force_world, dtype=float)
        self.peak_force_n = max(self.peak_force_n or 0.0, float(np.linalg.norm(force[:2])))  # horizontal: no weight
        f = float(force[:2] @ self._t_close)
        self._feel.append(f if elapsed >= self.FEEL_S / 2 else math.nan)
        if elapsed < self.FEEL_S:
            self.feedback_message = "feeling whether the leaf pulls towards closing"
            return Status.RUNNING
        self._feel = [f for f in self._feel if not math.isnan(f)] or [math.inf]
        pull = float(np.mean(self._feel))
        if self.push and (pull > self.FEEL_N or self.hold):
            self.event(f"push door: the leaf pulls the hand {pull:+.1f} N towards closing"
                       f"{' (a closer)' if pull > self.FEEL_N else ''}")
            if pull > self.FEEL_N:
                # A closer keeps the leaf on the hand: held where the feel eased it (held from
                # where the opening left it, the push back took the peak force from 47 to 62 N),
                # after turning it wider (below).
                self._start_widening()
                return Status.RUNNING
            # One the hinge's friction holds stays eased: the hand takes it back first, at the
            # set-point's own pace (the feel eased a 0.73 m leaf 1.2 deg shut, and held there
            # the arm met it as the base passed; a hold jumping back 1.5 cm took 150 N).
            self.robot.command_hand(self._T_feel)
            self._phase, self._t_phase = "restoring", self.robot.time
            return Status.RUNNING
        if self.push:
            # Turn the lever back up to its rest first (let go pressed, it sprang out of the
            # open fingers, and they closed on nothing when the leaf swung back), then let
            # go of it there and watch the leaf.
            self._start_unpressing()
            self.event(f"push door: the leaf pulls the hand {pull:+.1f} N towards closing; turning the lever back up "
                       f"and letting go of it, to watch whether the leaf stays open")
            return Status.RUNNING
        outside = self._base_outside_swing()
        if pull > self.FEEL_N and not outside:
            self.robot.command_hand(self._T_feel)  # back to where the opening left it
            return self._fail(f"the leaf pulls the hand {pull:.0f} N towards closing (a closer), and the base stands "
                              f"in its swing: it cannot be let go and held from its doorway face from here; the "
                              f"door is held open")
        # As a push door's: the lever turned back up before letting go (let go pressed, it
        # sprang up and knocked a 0.81 m leaf from 93 to 88.5 deg, which then crept on into
        # the base's way: open_and_pass seed 91, episode 24).
        self._start_unpressing()
        why = (" (a closer, or the hinge's friction and the wrist's bias: the feel read up to 6 N on leaves that "
               "stayed; the base stands outside the leaf's swing)" if pull > self.FEEL_N else "")
        self.event(f"pull door: the leaf pulls the hand {pull:+.1f} N towards closing{why}; turning the lever back up "
                   f"and letting go of it, to watch whether the leaf stays open")
        return Status.RUNNING

    def _start_unpressing(self) -> None:
        """Turn the lever back up to its rest, the hand where the feel started (the leaf
        eased back), then let go of it (:meth:`_update_unpressing`)."""
        self._T_rest = self._lever_rest_pose(self._T_feel)
        self._move = skills.MoveHand(self._T_rest, tol_m=0.01, tol_rad=0.05, settle_s=0.1, timeout=self.UNPRESS_S)
        self._move.start(self.robot)
        self._phase = "unpressing"

    def _lever_rest_pose(self, T_hand: np.ndarray) -> np.ndarray:
        """The hand pose (4x4) on the lever at its rest, from ``T_hand`` on the lever pressed:
        turned about the spindle axis (the leaf's normal, horizontal, across the hand's
        bearing from the hinge) until the bar is level. The spindle lies ``handle_length / 2``
        along the bar, away from the hinge (the lever points towards it)."""
        p = T_hand[:3, 3]
        radial = np.array([*_unit(p[:2] - self.hinge), 0.0])
        n = np.array([-radial[1], radial[0], 0.0])
        bar = T_hand[:3, 0] - (T_hand[:3, 0] @ n) * n
        bar /= np.linalg.norm(bar)
        if bar @ radial < 0:
            bar = -bar
        spindle = p + bar * self.handle_length / 2
        # About n, the bar's outward direction turns from radial towards -z: undo its tilt.
        R = _rotation(n, math.atan2(float(bar[2]), float(bar @ radial)))
        T = np.eye(4)
        T[:3, :3] = R @ T_hand[:3, :3]
        T[:3, 3] = spindle + R @ (p - spindle)
        return T

    def _ended(self, skill: skills.Skill, doing: str):
        """The skill's result once it has ended; None while it runs, ``doing`` the feedback."""
        result = skill.poll(self.robot)
        if result.status == skills.RUNNING:
            self.feedback_message = doing
            return None
        return result

    def _update_unpressing(self) -> Status:
        if self._ended(self._move, "turning the lever back up") is None:
            return Status.RUNNING
        self._release = skills.Release(backoff=self.WATCH_BACKOFF)
        self._release.start(self.robot)
        self._phase = "releasing"
        return Status.RUNNING

    def _update_retaking(self) -> Status:
        result = self._ended(self._move, "back to the lever, the leaf swinging shut")
        if result is None:
            return Status.RUNNING
        if result.status == skills.FAILURE:
            return self._fail(f"the leaf swings shut when let go, and the hand did not get back to the lever: "
                              f"{result.message}")
        self._grasp = skills.Grasp()
        self._grasp.start(self.robot)
        self._phase = "regrasping"
        return Status.RUNNING

    def _update_regrasping(self) -> Status:
        result = self._ended(self._grasp, "taking the lever again")
        if result is None:
            return Status.RUNNING
        if result.status == skills.FAILURE:
            return self._fail(f"the leaf swings shut when let go, and the lever was not taken again: {result.message}")
        self._start_widening()
        return Status.RUNNING

    def _hinge_to_footprint(self, odom) -> float:
        """The hinge's distance (m) to the base's footprint, from odometry (0 inside it)."""
        c, s = math.cos(odom.yaw), math.sin(odom.yaw)
        rel = self.hinge - odom.xy
        local = np.abs([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])  # the hinge in the base's frame
        return float(np.linalg.norm(np.maximum(local - [self.base_length / 2, self.base_width / 2], 0.0)))

    def _base_outside_swing(self) -> bool:
        """Whether the base's footprint, from odometry, lies outside the leaf's swing (the disc
        of the door's width about the hinge) by ``HOME_MARGIN``: a leaf let go that closes then
        closes clear of the base."""
        return self._hinge_to_footprint(self.robot.odometry()) > self.width + self.HOME_MARGIN

    def _update_releasing(self) -> Status:
        result = self._ended(self._release, "letting go of the handle")
        if result is None:
            return Status.RUNNING
        if result.status == skills.FAILURE:
            return self._fail(f"could not let go of the handle: {result.message}")
        if self._face:
            self._start_settling()
            return Status.RUNNING
        self._T_watch = self.robot.hand_pose()
        self._watch: list[tuple[float, float]] = []
        self._t_watch = self.robot.time
        self._phase = "watching"
        return Status.RUNNING

    def _update_watching(self) -> Status:
        d = self._face_depth()
        if d is not None:
            self._watch.append((self.robot.time, d))
        # From the watch's start: from the first depth seen, a face never seen (a leaf that swung
        # off the wrist camera's view, to its stop) kept the watch going to PassThrough's timeout.
        t0 = self._t_watch
        # Closing, a pull door's outer face moves away from the hand, a push door's doorway
        # face towards it.
        closing = -1.0 if self.push else 1.0
        if d is not None and len(self._watch) == 1 and d > self.WATCH_BACKOFF + self.WATCH_FAR:
            # The first depth seen is not the face the hand let go of (0.36-0.40 m off it on
            # the doorways tried): the leaf had swung out of the patch while the hand let go. A
            # pull leaf with a low-damped closer slammed shut in 1.5 s meanwhile, the patch then
            # saw the far wall, and without this check the base drove into the closed door.
            if not self.push and self._base_outside_swing():
                return self._catch_from_face(f"the wrist camera sees {d:.2f} m beyond the hand where its face "
                                             f"stood {self.WATCH_BACKOFF:.1f} m off")
            where = "swings shut" if not self.push else "moves away"
            return self._fail(f"the leaf {where} when let go: the wrist camera sees {d:.2f} m beyond the hand "
                              f"where its face stood {self.WATCH_BACKOFF:.1f} m off")
        if self._watch and d is not None:
            moved = d - float(np.median([v for _, v in self._watch[:3]]))
            self.feedback_message = f"watching the leaf: it moved {moved * 1000:+.0f} mm"
            if closing * moved > self.WATCH_MOVED:
                if self.push:
                    # The hand stands in the leaf's way, between it and the base: it goes back to
                    # where it held the lever, pushing the leaf back open if it meets it, and
                    # takes the lever again, to hold the door open while the base passes.
                    self.event(f"the leaf swings shut when let go ({-moved * 100:.0f} cm towards the hand in "
                               f"{self.robot.time - t0:.1f} s): taking the lever again, to hold the door open")
                    self._move = skills.MoveHand(self._T_rest, tol_m=0.01, tol_rad=0.05, settle_s=0.1,
                                                 timeout=self.RETAKE_S)
                    self._move.start(self.robot)
                    self._phase = "retaking"
                    return Status.RUNNING
                # A closer swings it shut; the hand is on the wrong face to stop it: it is let
                # come to rest and caught from its doorway face (PullFaceHold).
                if self._base_outside_swing():
                    return self._catch_from_face(f"{moved * 100:.0f} cm away from the hand in "
                                                 f"{self.robot.time - t0:.1f} s")
                return self._fail(f"the leaf swings shut when let go ({moved * 100:.0f} cm away from the hand in "
                                  f"{self.robot.time - t0:.1f} s), and the base stands in its swing")
        if self.robot.time - t0 < self.WATCH_S:
            return Status.RUNNING
        if len(self._watch) < 3:
            return self._fail("cannot see the leaf from the hand after letting go (no depth)")
        moved = self._watch[-1][1] - float(np.median([v for _, v in self._watch[:3]]))
        # m/s towards closing, from the first three depths' median (the second's time) to the last
        creep = closing * moved / max(self._watch[-1][0] - self._watch[1][0], 1e-3)
        if not self.push and creep * self.PASS_S > self.lateral_room:
            # A pull leaf whose closer beats its friction by little creeps shut, slowly, and stops
            # where they balance, which can be inside the base's way: two 0.72 m leaves that moved
            # 4 and 7 mm in the watch touched the base as it passed (open_and_pass seed 119,
            # episodes 38 and 0). Of the 61 other pull leaves passed on seeds 109-119, none moved
            # more than 4 mm, and none had less room than its creep asks for.
            return self._fail(f"the leaf creeps shut when let go ({creep * 1000:.1f} mm/s): in the "
                              f"{self.PASS_S:.0f} s the pass takes it would close {creep * self.PASS_S * 100:.0f} cm, "
                              f"more than the {self.lateral_room * 100:.0f} cm beside the base in the doorway")
        self.event(f"the leaf stays open when let go (moved {moved * 1000:+.0f} mm in {self.WATCH_S:.1f} s): "
                   f"driving through the doorway")
        # The arm's way home swept the space in front of the base, where the leaf stands (it
        # swung 3 of 21 random pull leaves 13-20 deg shut, into the base's way): the base backs
        # straight away, the hand carried with it, until the hand and the folded arm's hand
        # (TUCK_HAND) are outside the leaf's swing; the arm then folds with its links kept off
        # the leaf (CarryHand), and stays so while the base drives through.
        odom = self.robot.odometry()
        self._carry = CarryHand(self.robot, np.linalg.inv(_base_pose(odom)) @ self.robot.hand_pose_commanded())
        self.robot.run_hand_controller(self._carry)
        if self.push:
            # The leaf stands beyond the doorway, the base before it, out of its swing: the arm
            # folds back out of the doorway from here.
            self._start_tucking()
            return Status.RUNNING
        self._back_from = odom.xy
        self._phase = "backing"
        return Status.RUNNING

    def _clear_of_swing(self, odom) -> bool:
        """Whether the hand, where it is carried now and folded (``TUCK_HAND``), is outside
        the leaf's swing (the disc of the door's width about the hinge) by ``HOME_MARGIN``."""
        T_wb = _base_pose(odom)
        tucked = (T_wb @ np.array([*self.TUCK_HAND, 1.0]))[:2]
        hand = (T_wb @ self._carry.T_base_hand)[:2, 3]
        return min(float(np.linalg.norm(p - self.hinge)) for p in (tucked, hand)) > self.width + self.HOME_MARGIN

    def _room_behind(self, odom) -> bool:
        """Whether the static map is free ``BACK_LOOK`` m behind the base's rear edge, across
        its width (the base has no scanner at its rear)."""
        grid = self.robot.static_map()
        back = -np.array([math.cos(odom.yaw), math.sin(odom.yaw)])
        side = np.array([-back[1], back[0]])
        rear = odom.xy + back * (self.base_length / 2 + self.BACK_LOOK)
        for k in np.linspace(-0.5, 0.5, 5):
            i, j = grid.cell_of(rear + side * k * self.base_width)
            if not (0 <= i < grid.occupied.shape[0] and 0 <= j < grid.occupied.shape[1]) or grid.occupied[i, j]:
                return False
        return True

    def _update_backing(self, odom) -> Status:
        backed = float(np.linalg.norm(odom.xy - self._back_from))
        blocked = not self._room_behind(odom)
        if blocked:
            self.event(f"no room behind the base on the map after {backed:.2f} m: folding the arm here")
        if self._clear_of_swing(odom) or backed > self.MAX_BACK or blocked:
            self._start_tucking()
            return Status.RUNNING
        self.robot.command_base(-0.1, 0.0)
        self.feedback_message = f"backing away from the leaf, {backed:.2f} m"
        return Status.RUNNING

    def _start_tucking(self) -> None:
        """Fold the arm over the base, the base still."""
        self.robot.command_base(0.0, 0.0)
        # Folded: the hand over the arm's base, approach forward, the fingers' axis down
        # (home's hand, raised): the links fold over the base's top. At home the upper arm
        # and forearm stood up to 15 cm beside the base (its boxes), and swung a 0.75 m
        # leaf shut onto it.
        self._carry.T_base_hand = self._tucked_hand()
        self._t_home = self.robot.time
        self._phase = "tucking"

    def _tucked_hand(self) -> np.ndarray:
        """T_base_hand (4x4) with the arm folded over the base (``TUCK_HAND``): approach
        forward, the fingers' axis down."""
        T = np.eye(4)
        T[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
        T[:3, 3] = self.TUCK_HAND
        return T

    def _robot_extent(self, odom) -> tuple[float, float]:
        """(right, left): the base's and the arm's extent (m) to either side of the base's
        centre line, from the robot's own collision boxes (right negative)."""
        c, s = math.cos(odom.yaw), math.sin(odom.yaw)
        left = np.array([-s, c])
        lateral = [(np.asarray(box)[:, :2] - odom.xy) @ left for box in self.robot.body_boxes().values()]
        return float(min(v.min() for v in lateral)), float(max(v.max() for v in lateral))

    def _update_tucking(self, odom) -> Status:
        goal = _base_pose(odom) @ self._carry.T_base_hand
        off = float(np.linalg.norm(self.robot.hand_pose()[:3, 3] - goal[:3, 3]))
        q = self.robot.joint_state()
        # (The fold is near the arm's reach: the hand stops some 8 cm short of it.)
        moving = float(np.max(np.abs(q.velocity))) > 0.02 or self.robot.time - self._t_home < 1.0
        if self.robot.time - self._t_home < self.HOME_S and (off > 0.02 and moving or off > 0.15):
            self.feedback_message = f"folding the arm over the base, {off * 100:.0f} cm to go"
            return Status.RUNNING
        right, left = self._robot_extent(odom)
        # Driving along u, the base's left is u turned +90 deg: lat along it or against it.
        sense = float(np.array([-self.u[1], self.u[0]]) @ self.lat)
        lo, hi = sorted((sense * right, sense * left))
        gap_lo, gap_hi = self.THICKNESS, self.width + self.JAMB_GAP
        room = ((gap_hi - gap_lo) - (hi - lo)) / 2
        if room < self.MIN_ROOM:
            return self._fail(f"doorway too narrow for the robot as it stands: the gap beside the leaf is "
                              f"{(gap_hi - gap_lo) * 100:.0f} cm, the base and the folded arm {(hi - lo) * 100:.0f} cm")
        centre = (gap_lo + gap_hi) / 2 - (lo + hi) / 2
        self.line_point = self.hinge + self.lat * centre
        if self.push:
            # A push leaf stands beyond the doorway: from where the base stands, on or near
            # the line (the opening's servo drove it there; backing onto the line's start
            # turned it about in the doorway).
            path = self._line_path(self._s(odom.xy), self._goal_s())
        else:
            # Onto the line outside the pull leaf's swing, on the robot's side.
            s_entry = -(self.width + self.robot.dims.base_radius + self.ENTRY_MARGIN)
            path = np.vstack([odom.xy, self._line_path(min(self._s(odom.xy), s_entry), self._goal_s())])
        self._follower = PathFollower(path, goal_yaw=self._heading, v_max=self.speed, omega_max=0.4,
                                      pos_tol=0.03, yaw_tol=np.deg2rad(5.0))
        self._phase = "driving"
        self.event(f"through the doorway with nothing held: {room * 100:.0f} cm beside the robot on either side")
        return Status.RUNNING

    def _update_driving(self, odom) -> Status:
        v, omega, done = self._follower.command(odom)
        self.robot.command_base(v, omega)
        s = self._s(odom.xy)
        self.feedback_message = f"driving through the doorway, {self._goal_s() - s:.2f} m to go"
        if done or s >= self._goal_s() - 0.03:
            self.robot.command_base(0.0, 0.0)
            self.robot.run_hand_controller(None)
            self.robot.command_arm_home()
            self.event(f"through the doorway: the base's centre {s:.2f} m past the door's plane")
            return Status.SUCCESS
        return Status.RUNNING

    def _fail(self, text: str) -> Status:
        self.robot.command_base(0.0, 0.0)
        self._phase, self._error = "failed", text
        self.event(text)
        return Status.FAILURE

    def update(self) -> Status:
        if self._phase == "failed":
            self.feedback_message = self._error
            return Status.FAILURE
        if self.robot.time - self._t0 > self.timeout:
            if self._phase == "holding":
                self.robot.run_hand_controller(None)
                self.robot.command_gripper(GRIPPER_OPEN)
            return self._fail(f"timed out after {self.timeout:.0f} s ({self._phase})")
        odom = self.robot.odometry()
        step = getattr(self, f"_update_{self._phase}", None)  # each phase has its _update_<phase>
        if step is None:
            return self._fail(f"unknown phase {self._phase!r}")
        return step(odom) if self._phase in self._ON_ODOMETRY else step()

    def _update_holding(self, odom) -> Status:
        self.peak_force_n = max(self.peak_force_n or 0.0, self._hold.peak_force_n)
        if self._hold.tripped is not None:
            self.robot.run_hand_controller(None)
            return self._fail(f"force limit while holding the door: |F| = {self._hold.tripped:.0f} N > "
                              f"{self.force_limit:.0f} N; let go")
        error = float(np.linalg.norm(self.robot.hand_pose()[:3, 3] - self._hold.T[:3, 3]))
        s = self._s(odom.xy)
        clear = self._hinge_to_footprint(odom) - self.width  # m the base stands outside the leaf's swing
        past = s >= self.past + self.base_length / 2  # the footprint ``past`` beyond the plane
        if error > self.REACH_ERROR and clear > self.REACH_CLEAR and past:
            # The arm at its reach (the hand lags its hold) short of the goal, the base already
            # past the plane and outside the leaf's swing, if by less than ``margin``: let go
            # here. (A 0.71 m push leaf, open_and_pass seed 109/18: the elbow straightened 5 cm
            # short of the goal, the hand fell 2.4 cm behind and the hold tripped the force limit
            # at 81 N, the base's footprint 6.5 cm outside the swing.)
            return self._let_go_of_door(odom, f"the arm at its reach (the hand {error * 100:.1f} cm off its hold), "
                                              f"the base {clear * 100:.0f} cm outside the leaf's swing")
        if error > self.max_hand_error:
            self.robot.run_hand_controller(None)
            self.robot.command_gripper(GRIPPER_OPEN)
            return self._fail(f"the arm cannot hold the door from here: the hand is {error * 100:.0f} cm off the "
                              f"handle {s:.2f} m past the plane")
        if self._hold.sweep_left > 0.0:
            self.robot.command_base(0.0, 0.0)
            self.feedback_message = f"turning the leaf wider, {math.degrees(self._hold.sweep_left):.0f} deg to go"
            return Status.RUNNING
        if self._hold.sweep_stopped is not None:
            self.event(f"the leaf resists turning wider ({self._hold.sweep_stopped:.0f} N): held where it is")
            self._hold.sweep_stopped = None
        v, omega, done = self._follower.command(odom)
        self.robot.command_base(v, omega)
        self.feedback_message = f"holding the door, {self._goal_s() - s:.2f} m to go"
        if done or s >= self._goal_s() - 0.03:
            return self._let_go_of_door(odom, "out of the leaf's swing")
        return Status.RUNNING

    def _let_go_of_door(self, odom, why: str) -> Status:
        """The base stops and the hand lets go of the held door (then :meth:`_update_clearing`)."""
        self.robot.command_base(0.0, 0.0)
        self._release = skills.Release(backoff=0.15)
        self._release.start(self.robot)
        self._phase = "clearing"
        self.event(f"{why} ({self._s(odom.xy):.2f} m past the plane): letting go of the door")
        return Status.RUNNING

    def _update_clearing(self) -> Status:
        result = self._ended(self._release, "letting go of the door")
        if result is None:
            return Status.RUNNING
        if result.status == skills.FAILURE:
            return self._fail(f"could not let go of the handle: {result.message}")
        self.robot.command_arm_home()
        self.event(f"through the doorway: the base's centre {self._s(self.robot.odometry().xy):.2f} m past the "
                   f"door's plane, the door let go")
        return Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        if self.robot is not None and new_status == Status.INVALID:
            self.robot.command_base(0.0, 0.0)
