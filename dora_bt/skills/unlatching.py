"""Pressing the lever down until the latch releases: :class:`Unlatch`, its
press-and-feel run in the robot's 100 Hz loop.

Lever kinematics. The bar turns about the spindle axis (the leaf normal). With
``l`` the unit bar direction (spindle -> free end) and ``a = z_world x l``, a turn of
``theta`` (free end down) moves the grasp point to
``p_spindle + R_a(theta) (p_grasp - p_spindle)`` and turns the hand by the same
``R_a(theta)``: the gripper rolls with the lever.
"""

from __future__ import annotations

import math

import numpy as np

from ..control import GraspMonitor, WrenchConditioner, force_governor
from ..errors import InvalidSpec
from ..interface import Robot, Wrench
from .grasping import Release, _let_go_text
from .skill import FAILURE, RUNNING, SUCCESS, ForceLaw, LawSkill, SkillResult
from .target import Z_WORLD, DoorTarget, _EYE4, _rotation, resolve_grasp_yaw


class Unlatch(LawSkill):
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
       before the press did. A test that has not travelled ``give_travel`` within
       ``TEST_S`` s found no give either: a latched door held just under ``give_force``
       does not stop the test by itself, and the bar creeps out of the fingers.

    ``timeout`` (s) covers every step to ``max_angle``: six tests of up to ``TEST_S`` s, each
    with its press, settling and a return of up to ``RETURN_S`` (20 s timed a locked door out
    in its fifth test, at the lever's stop, before it could say "latch did not release":
    fault campaign seed 211, episode 330).

    Success once the door gave; the hand holds there (``T_pressed``), lever pressed. A door
    ``AJAR_UNLATCHED`` or more ajar (``target.initial_angle``) is not latched: success once the
    first press is done, without a give test.
    Failure, after letting go and backing off, when the door does not give with the
    lever at its stop or ``max_angle`` (``"latch did not release"``), when the lever's
    spring alone would need more than ``press_force`` before any lever releases
    (``"lever too stiff"``: the force grew with the press from the start, instead of
    jumping at a stop, and the door does not give at the angle reached: a stiff lever
    may have released its latch on the way), when the fingers collapse (the bar slipped
    out of them: ``"grasp lost"``), or when the F/T sensor falls silent. ``fault_kind``
    names which: ``"latched"``, ``"stiff_lever"``, ``"lost_grasp"``, ``"ft_silent"``.
    """

    name = "unlatch"
    MAX_DEFLECTION = 0.01  # m: a hand further off its set-point is not resting on the bar (it is moving)
    # rad: a door measured this far ajar has its latch bolt out of the strike: the lever is
    # pressed (the press tells a grasp that holds the bar from one that does not) but the give
    # is not tested. Tested, it moved a leaf held by a bar at its stop, 69 -> 90 N (ajar
    # campaign seed 317, episode 21). Well above what a closed leaf reads ajar (4 deg at most).
    AJAR_UNLATCHED = math.radians(8.0)
    # rad: how far the lever of a door ajar is pressed: enough to feel the grasp hold the bar; a
    # lever held turned to 29 deg through the pull of a leaf 56 deg ajar slipped out of the fingers
    # at 82 deg (ajar campaign seed 313, episode 5)
    AJAR_PRESS = 0.15

    def __init__(self, target: DoorTarget, angle: float = 0.5, rate: float = 0.6, yaw: float | None = None,
                 step: float = 0.15, max_angle: float = 1.3, press_force: float = 70.0, give_force: float = 30.0,
                 give_travel: float = 0.02, give_speed: float = 0.02, backoff: float = 0.12, timeout: float = 60.0):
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
        self._spindle_axis: tuple | None = None  # (the bar's direction as bytes, spindle_axis)
        self.T_grasp: np.ndarray | None = None
        self.T_pressed: np.ndarray | None = None
        self.fault_kind: str | None = None
        self._law: _UnlatchLaw | None = None
        self._release: Release | None = None

    @property
    def lever_angle_cmd(self) -> float:
        return 0.0 if self._law is None else self._law.theta

    def pose_at(self, theta: float, give: float = 0.0) -> np.ndarray:
        """The hand with the lever turned down ``theta`` rad, moved ``give`` m the way the
        door opens."""
        tg = self.target
        R = _rotation(self.spindle_axis, theta)
        s = tg.spindle_world
        T = _EYE4.copy()
        T[:3, :3] = R @ self.T_grasp[:3, :3]
        T[:3, 3] = s + R @ (self.T_grasp[:3, 3] - s) + give * tg.n_open_world
        return T

    @property
    def spindle_axis(self) -> np.ndarray:
        """The lever's axis of turn: horizontal, across the bar as measured (z x the bar's
        direction), so that a positive angle takes the bar's free end down. (The door's
        normal instead, better measured than the bar, changed the hand's roll at the start
        of the opening enough to fail wide pull doors at 80 deg: 13 of 100 against 2.)"""
        bar = self.target.lever_dir_world
        key = bar.tobytes()
        cached = self._spindle_axis
        if cached is None or cached[0] != key:  # asked four times per control tick
            a = np.cross(Z_WORLD, bar)
            a = a / np.linalg.norm(a)
            a.flags.writeable = False
            cached = self._spindle_axis = (key, a)
        return cached[1]

    def _start(self, robot: Robot) -> None:
        # Start from the grasp pose as commanded, moved by the hand's deflection from its
        # set-point. Fingers that closed on a bar off their centre push it onto its rest
        # stop, and the arm stays loaded against it (2 mm and 30 N seen): tared in, that
        # preload reads as the lever's resistance once the press relieves it, and a press
        # "met" 70 N with the spring giving 40. Where the bar holds the hand, it does not.
        self.T_grasp = self.target.grasp_pose(self.yaw)
        deflection = robot.hand_pose()[:3, 3] - robot.hand_pose_commanded()[:3, 3]
        shift = float(np.linalg.norm(deflection))
        if shift <= self.MAX_DEFLECTION:
            self.T_grasp[:3, 3] += deflection
        self.T_pressed = None
        self.fault_kind, self._release = None, None
        self._law = _UnlatchLaw(self, robot, settle=5e-4 < shift <= self.MAX_DEFLECTION)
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
        if law.gave and law.ajar:
            self.T_pressed = law.T_goal.copy()
            return SkillResult(SUCCESS, f"unlatch: lever pressed to {math.degrees(law.theta):.0f} deg; the door stands "
                                        f"{math.degrees(self.target.initial_angle):.0f} deg ajar, its latch out: no give test")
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


class _UnlatchLaw(ForceLaw):
    """:class:`Unlatch`'s press-and-feel, a HandController run in the robot's 100 Hz loop.

    Phases: ``tare`` (hold still, capture the sensor's bias), ``press`` (turn the lever
    to the current target angle), ``retare`` (hold, capture the load of the pressed
    lever), ``test`` (move the way the door opens until it travelled ``give_travel`` or
    the force reached ``give_force``), ``return`` (back to the pressed pose), ``hold``.
    """

    TARE_S = 0.1
    # s: a retare waits this long for the arm to come to rest first. Taring while the
    # hand still settled from easing off a stop (3 deg in one step) left the test
    # reading the settling as 30-45 N of resistance on doors that had released.
    SETTLE_S = 0.3
    NORM_CAP = 80.0  # N: whatever the direction, a press stops at this |F| (the mission's force limit)
    # s: a give test that has not travelled give_travel by then found no give. A released
    # door follows at give_speed under the hinge's friction (1-2 s, ramp included).
    TEST_S = 5.0
    LOST_WIDTH = 0.006  # m: fingers closed below this hold nothing (AdaptiveOpen's lost_width)
    RETURN_S = 3.0  # s: a return from a give test that has not come back by then stays where it is
    # rad/s: the ease-off from a stop. The hand is held on all sides there (a latched leaf,
    # a lever at its stop), and moving its set-point back at the press's 0.6 rad/s loaded
    # it across the press: 83 -> 94 N on a locked push door (fault seed 199, episode 138);
    # at 0.1 rad/s, 84 N, and none of 13 locked doors from six fault campaigns over 85 N.
    EASE_RATE = 0.1

    def __init__(self, skill: Unlatch, robot: Robot, settle: bool = False):
        self.skill, self.robot = skill, robot
        self._settle0 = self.SETTLE_S if settle else 0.0  # s before the first tare (the set-point moved)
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
        self.ajar = skill.target.initial_angle >= skill.AJAR_UNLATCHED  # the latch is out: no give test
        if self.ajar:
            self.target_theta = min(self.target_theta, skill.AJAR_PRESS)
        self.at_stop = False
        self._stiff: str | None = None  # the "lever too stiff" failure, if the test finds no give
        self._ease_to: float | None = None  # rad: the lever angle an ease-off from the stop goes back to
        self._press: list[tuple[float, float]] = []  # (theta, |F|) of the press, from the start
        self._comply = np.zeros(3)  # m, the set-point's way along the bar (_follow_the_bar)
        self._stay = np.zeros(3)  # m, the way a return did not come back (RETURN_S)
        self._p_test0: np.ndarray | None = None
        self._scale = 1.0
        self._over = 0
        # The pads creep into the bar under the grip and the lever's roll; a bar that
        # slipped out lets the fingers collapse.
        width0 = robot.gripper_width()
        self.grip = GraspMonitor(width0, force_limit=math.inf, width_drop=max(0.004, width0 - self.LOST_WIDTH),
                                 min_width=self.LOST_WIDTH)

    COMPLY = 0.0005  # m/(N s): the set-point gives way along the bar to the bar's pull

    def _pose(self, theta: float, give: float = 0.0) -> np.ndarray:
        T = self.skill.pose_at(theta, give)
        T[:3, 3] += self._comply + self._stay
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
        sample, f = self.sense(wrench, t, T_world_hand)
        self.f_norm = f
        test = self.force_test.update(wrench.force, wrench.R_world_sensor, wrench.stamp, t, self.deflection)
        if self.phase == "hold" or self.gave:
            return self.T_goal, False
        if self.phase not in ("tare", "retare"):  # a tare holds the set-point still
            self._follow_the_bar(sample.force_world, dt)
        if sample.stale_s > self.force.silent_after:
            self._fail("ft_silent", f"F/T sensor silent: no new reading for {sample.stale_s:.2f} s")
            return self.T_goal, False
        grip = self.grip.update(t, sample.force_world, self.robot.gripper_width())
        if not grip.ok:
            self._fail("lost_grasp", f"grasp lost: {grip.message}, the bar slipped out of the fingers")
            return self.T_goal, False
        if self.phase == "retare" and self._ease_to is not None:
            self.theta = max(self._ease_to, self.theta - self.EASE_RATE * dt)
            self.T_goal = self._pose(self.theta)
            if self.theta <= self._ease_to:
                self._ease_to = None
            self._t_phase = t  # the settling counts from the eased pose
        if self.phase == "retare" and t - self._t_phase < self.SETTLE_S:
            self.force_test = WrenchConditioner(tare_samples=round(self.TARE_S * 100))
            return self.T_goal, False
        if self.phase == "tare" and t - self._t_phase < self._settle0:
            self.force = WrenchConditioner(tare_samples=round(self.TARE_S * 100))
            return self.T_goal, False
        if self.phase in ("tare", "retare"):
            if not (sample.taring if self.phase == "tare" else test.taring):
                if self.phase == "retare" and self.ajar:
                    self.gave = True  # the latch is out: nothing to test
                    return self.T_goal, False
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
            if self._over >= 2 or f >= 1.5 * sk.give_force or self.give >= sk.give_travel + 0.015 \
                    or t - self._t_phase > self.TEST_S:
                self.events.append(f"no give at lever {math.degrees(self.theta):.0f} deg: {travelled * 1e3:.1f} mm "
                                   f"in {t - self._t_phase:.1f} s under {f:.0f} N")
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
            if t - self._t_phase > self.RETURN_S and self.give > 0.0:
                # Held near the limit on the way back (the pressed lever's load and the door's
                # together), the governor crept: 6-14 s a return on a locked door, and the unlatch
                # timed out before its last test (fault campaign seed 223, episodes 270 and 330).
                # The set-point stays where the hand came back to; the next press starts there.
                self.events.append(f"{self.give * 1e3:.0f} mm short of the pressed pose after {self.RETURN_S:.0f} s "
                                   f"under {f:.0f} N: going on from there")
                self._stay = self._stay + self.give * sk.target.n_open_world
                self.give = 0.0
            self.T_goal = self._pose(self.theta, self.give)
            if self.give == 0.0 and t - self._t_phase > 0.2:
                if self._stiff is not None:
                    self._fail("stiff_lever", self._stiff)
                elif self.at_stop or self.theta >= sk.max_angle - 1e-9:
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
            # A stiff spring, or a stiff spring at its stop: its latch may have released on
            # the way (a stiff lever with a small release angle). The door's give decides.
            self._stiff = (f"lever too stiff: {forces[-1]:.0f} N at {math.degrees(self.theta):.0f} deg "
                           f"of press, the force growing {slope * 0.0175:.1f} N/deg from the start, "
                           f"and the latch did not release (the door does not give)")
            self.events.append(f"lever stiff at about {math.degrees(self.theta):.0f} deg: testing the door's give")
        else:
            self.events.append(f"lever at its stop at about {math.degrees(self.theta):.0f} deg")
        self.at_stop = True
        # Ease off the stop before testing, at EASE_RATE during the retare's settling: a
        # set-point stepped 3 deg back at once jerked the arm (75 -> 90 N for a tick, locked doors).
        self._ease_to = max(0.0, self.theta - 0.05)
        self.target_theta = self._ease_to
        self._over = 0
        self._enter("retare", t)
        return self.T_goal, False
