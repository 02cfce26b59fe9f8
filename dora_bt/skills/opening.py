"""Opening the unlatched door: :class:`AdaptiveOpen`, the adaptive arc
(:mod:`dora_bt.control`) at 100 Hz in the robot's loop, the base following (its
``base`` option); :class:`OpenTrace` logs it per control tick.
"""

from __future__ import annotations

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
from ..navigation import ObstacleWatch
from .grasping import Release, _let_go_text
from .skill import FAILURE, GRIPPER_OPEN, RUNNING, SUCCESS, ForceLaw, LawSkill, SkillResult
from .target import Z_WORLD, DoorTarget, _EYE4, _rotation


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


def _against(jump: np.ndarray, v: np.ndarray, cos_min: float) -> bool:
    """Whether the force ``jump`` (N) points against the velocity ``v`` to within ``acos(cos_min)``."""
    n = float(np.linalg.norm(jump)) * float(np.linalg.norm(v))
    return n > 0.0 and -float(jump @ v) >= cos_min * n


class _OpenLaw(ForceLaw):
    """The :class:`dora_bt.world.HandController` run inside the robot's control loop."""

    REFLEX_RISE = 25.0  # N over two samples (20 ms): an impact, not the pads' 8-12 N stick-slip
    BRACE_RISE = 15.0  # N in one sample: perhaps the first of an impact's (see update)
    IMPACT_CEILING = 0.75  # of the force limit: the governor's after an impact (see update)
    # m: the set-point leads the hand by at most this. The pull's own lead is 1.5-5 mm; a bar
    # that slid in the fingers left the hand 9 mm behind, and the force rose 48 -> 111 N in
    # 0.12 s at a fifth of the speed (grasp_slip episode 353 of fault campaign seed 131).
    LEAD_MAX = 0.006
    BRACE_COS = 0.7  # a jump within 45 deg of straight against the hand's way is an impact's
    BACKSET = 0.08  # m, at most, a lever's spindle to the leaf's free edge (60-70 mm on most doors)
    INNER = 0.3  # m, how far inside the hand the leaf is guarded (see _room)
    EDGE_AGREE = 0.05  # m, see __init__
    # m/s: the fastest the leaf and the robot's body close on each other (hand 0.1, base 0.3,
    # the leaf's free edge 0.3, an arm link swung by the IK 0.4, all at once, and a hinge
    # estimate that moves the believed leaf: generous)
    CLOSING_SPEED = 1.5
    # s between two looks at the laser (a scan costs as much as the clearance check itself); the
    # pulling arm and the backing base move 1-3 cm in that time
    LOOK_PERIOD = 0.1
    SWING_MARGIN = 0.15  # m beyond the leaf's width from the hinge: the laser's returns there are the leaf's
    REACH_STOP = 0.99  # of the arm's reach (RobotDimensions.arm_reach): see update
    HELD_LEAD_S = 0.3  # s of the set-point at LEAD_MAX ahead of the hand: see update
    SCAN_REACH = 1.0  # m beyond the leaf's width from the hinge: the returns the following base keeps clear of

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
        # roll; a handle that slipped out lets the fingers collapse to ~0. Below
        # ``lost_width`` the grasp is lost, whatever width the opening started from (a
        # bar that slipped out during the unlatch hands over fingers already closing).
        drop = max(0.004, grasp_width - skill.lost_width)
        self.monitor = GraspMonitor(grasp_width, force_limit=skill.force_limit, width_drop=drop, persist_s=0.03,
                                    min_width=skill.lost_width)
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
        # A one-sample jump that braced the hand: (the speed scale before it, |F| before it (the
        # median of the three samples before), the jump (N)); None when not braced.
        self._braced: tuple[float, float, float] | None = None
        self._norms = [0.0, 0.0, 0.0]  # N, |F| of the last three tared samples
        self._f_prev = np.zeros(3)  # N, the last tared sample (world)
        # Travel of the hand along its path (m, horizontal): a 90 deg opening sweeps about
        # radius * pi/2 whatever the hinge estimate does; see AdaptiveOpen.
        self.radius0 = float(np.linalg.norm((T_start[:3, 3] - tg.p_hinge_world)[:2]))
        self.travel = 0.0
        self._p_prev = T_start[:3, 3].copy()
        # A pulled leaf swings towards the robot (a pushed one away from it): the robot keeps its
        # own body (base and arm links) clear of the leaf as it believes it to stand. The leaf's
        # face through the hinge; the handle's axis stands ``standoff`` m in front of it.
        self.guard = tg.opens == "pull" and skill.clearance_stop > 0 and hasattr(robot, "body_boxes")
        closed = tg.closed()
        rel = (closed.p_handle_world - closed.p_hinge_world)[:2]
        n_robot = closed.n_robot_world[:2]
        self._standoff = max(0.0, float(rel @ n_robot))
        latch = closed.latch_dir_world[:2]
        self._face_side = 1.0 if float(-latch[1] * n_robot[0] + latch[0] * n_robot[1]) >= 0 else -1.0
        # The free edge beyond the hand: the spindle, a backset beyond it (the lever, seen close up,
        # not the hinge estimate, which may be far off at the start).
        # The free edge, twice: a backset beyond the spindle from the hinge perception measured
        # (the leaf's width), and beyond the hand by the lever (seen close up). Both hold where
        # they agree to EDGE_AGREE; beyond that the lever's bounds it (a hinge estimate 50 %
        # off at the start put the free edge 0.5 m past the true one, through the base).
        spindle = float((tg.spindle_world - tg.p_handle_world)[:2] @ tg.latch_dir_world[:2])
        self._beyond = max(0.0, spindle) + self.BACKSET
        self._width = float(np.linalg.norm((tg.spindle_world - tg.p_hinge_world)[:2])) + self.BACKSET
        self.clearance = math.inf  # m, the body's nearest part to the leaf (clearance_part)
        self.clearance_part = ""
        self.clearance_to = "the leaf"  # what the body came near: the leaf, or an obstacle the laser saw
        # What the base's laser has seen since the start that the map does not, outside the
        # leaf's swing (looked at with the clearance checks, LOOK_PERIOD apart): the arm swings out over it
        # as a pulled door comes (a box the base had driven round met the forearm at 85 deg,
        # 21 -> 125 N in a sample: path_obstacle episode 166, fault campaign seed 173). A 2-D
        # laser cannot tell how tall it is: a column, to the guard. (Inside the swing it is the
        # leaf's to meet: a blocked door.)
        self._watch = ObstacleWatch(robot.static_map(), corridor=0.0) if self.guard and hasattr(robot, "scan") else None
        self._obstacles = np.zeros((0, 2))
        self._look_at = -math.inf  # s: the next time the laser is looked at (LOOK_PERIOD)
        self._clear_since: float | None = None
        self._recheck_at = -math.inf  # s: the next time _room measures the clearance
        # A pushed leaf swings away from the robot, and the base follows it into the doorway:
        # there the base keeps clear of the leaf (_base_room), the arm pushing on alone. The
        # base drove on into a 0.72 m leaf at 80 deg and loaded the hand from 18 to 88 N in
        # 60 ms (clean campaign seed 33, episode 494).
        self.base_guard = tg.opens == "push" and skill.base == "follow" and skill.clearance_stop > 0 \
            and hasattr(robot, "body_boxes")
        self.base_clearance = math.inf  # m, the base to the leaf as believed (push doors)
        self._base_recheck_at = -math.inf
        self._base_stopped = False
        # And off the jambs, the casing and the wall by the doorway, as its laser sees them.
        self._keepout = BaseKeepout.around(robot, tg.p_hinge_world, self._width + self.SCAN_REACH,
                                           skill.clearance_stop) if self.base_guard else None
        self._keepout_held = False
        self._keepout_told_at = -math.inf
        self._lead_since: float | None = None  # s: since when the set-point leads the hand by LEAD_MAX

    def _look_for_obstacles(self, p_hinge: np.ndarray) -> None:
        """Adds the laser's returns that neither the map nor the leaf explains (world, 2 cm
        apart at most) to ``_obstacles``."""
        points = self._watch.unmapped(self.robot.scan().points_world())
        points = points[np.linalg.norm(points - p_hinge[:2], axis=1) > self._width + self.SWING_MARGIN]
        if len(points):
            self._obstacles = np.unique(np.round(np.concatenate([self._obstacles, points]) / 0.02), axis=0) * 0.02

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
        sample, f_norm = self.sense(wrench, t, T_world_hand)
        force = sample.force_world
        whole_body = self.skill.base == "whole_body" and not self._arm_only
        if self.T_hold is not None:
            self.T_hold[:3, 3] += self._yield(force, dt) * dt
            return self.T_hold, whole_body
        if sample.stale_s > self.force.silent_after:
            self._stop(T_world_hand, "ft_silent", f"F/T sensor silent: no new reading for {sample.stale_s:.2f} s", t)
            return self.T_hold, whole_body
        held = self.arm_held(t, f_norm)
        if held:
            self._stop(T_world_hand, "arm_held", held, t)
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
            last = self.skill.last_output
            open_enough = self.skill.open_enough
            if kind == "lost_grasp" and open_enough is not None and last is not None \
                    and last.door_angle_est >= open_enough:
                # The door stands open already (by the law's own estimate, past ``open_enough``):
                # the grasp that slipped off it on the way to the margin is not a failed opening.
                self._done(T_world_hand, t, f"{message} at {math.degrees(last.door_angle_est):.0f} deg (estimated), "
                                            f"past {math.degrees(open_enough):.0f}: the door stands open")
                return self.T_hold, whole_body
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
        # After an impact the leaf may stand against whatever stopped it: the hand comes back
        # to it under a lower ceiling. At 90 % the recovering pull reloaded the stopped leaf
        # from 32 to 88 N within 0.12 s at a fifth of its speed (blocked_door episode 211).
        ceiling = (self.IMPACT_CEILING if self._impact is not None else 0.9) * self.skill.force_limit
        governed = force_governor(f_norm, ceiling, margin=0.4)
        scale = self._scale = min(governed, self._scale + dt)
        rise2 = sample.rise + sample.rise_before
        two_up = sample.rise > 10.0 and sample.rise_before > 10.0
        held_up = False  # the jump that braced the hand held: an impact's
        f_tared = math.hypot(*sample.tared_world)
        if self._braced is not None and not two_up:
            scale_before, level_before, jump_up = self._braced
            if f_tared - level_before < 0.5 * jump_up:
                # The jump of one sample was not followed by another, and |F| came back: a
                # spike of the sensor. The speed comes back at once (the lead the brace took
                # regrows in a tick or two).
                scale = self._scale = max(scale, min(scale_before, governed))
            else:
                # Not back either: a leaf that met an obstacle rings on it, and the sample after
                # the jump fell a little (21 -> 50 -> 38 N) before the next rose again (70, 87 N).
                # Read as a spike, full speed came back for that tick and the impact was seen a
                # tick later, the base still backing: 114.5 N raw, 90.6 N conditioned (blocked_door
                # episode 139, fault campaign seed 197).
                held_up, rise2 = True, jump_up
        self._braced = None
        jump, self._f_prev = sample.tared_world - self._f_prev, sample.tared_world
        level = sorted(self._norms)[1]  # |F| before this sample (a dip of one sample left out)
        self._norms = self._norms[1:] + [f_tared]
        if sample.rise > self.BRACE_RISE and sample.rise_before <= 10.0 and not self._arm_only \
                and _against(jump, out.v_ref, self.BRACE_COS):
            # One sample up by BRACE_RISE or more, after a flat one, and against the hand's way:
            # the first sample of an impact (or a spike of the sensor that happens to point so).
            # Brace for the impact: the set-point comes back to where the hand is, for this
            # tick; the next sample tells which it was (above). Waiting for it cost 30-35 N: a
            # leaf that met an obstacle behind it peaked at 89.7-89.9 N (fault campaign seed
            # 88, blocked_door episodes 43, 211 and 271). Not for a jump of any direction: a
            # brace while the leaf swings loads the grasp by itself (30-45 N for two or three
            # samples), and braced on every spike of a spike train, pulls peaked 15-26 N higher.
            self.p_cmd = T_world_hand[:3, 3].copy()
            self._braced, scale, self._scale = (scale, level, sample.rise), 0.0, 0.0
        if (held_up or two_up and rise2 > self.REFLEX_RISE) and not self._arm_only:
            # Two samples up, one after the other (a spike of the sensor is one sample): an impact.
            # Each of the two, not their sum: a spike that dips |F| is one sample down and the
            # next up by as much, then flat, and read as an impact it stopped the base for good
            # (the pull then went on arm only and met the force limit at 69 deg: ft_spikes
            # episode 75 of a fault campaign, 87.7 N).
            # An impact (the leaf met something): the set-point runs a few mm ahead of the
            # hand, and that lag alone would add ~100 N. Pull it back to where the hand is.
            # A base backing away (whole-body) would keep loading the grasp: stop it; the
            # arm-only IK keeps the hand where it is while the base comes to rest.
            self.p_cmd = T_world_hand[:3, 3].copy()
            scale = self._scale = 0.0
            self._impact = (t, math.degrees(out.door_angle_est), rise2)
            if whole_body:
                self._arm_only, whole_body = True, False
                # The whole-body IK left the hand's roll about the bar to the grip: the arm
                # alone takes the roll the hand has now, not turn it back against the door.
                self.R0 = _rotation(Z_WORLD, out.hand_yaw_world).T @ T_world_hand[:3, :3]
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
        room = self._room(t, T_world_hand, out) if self.guard else 1.0
        if self.T_hold is not None:
            return self.T_hold, whole_body
        self.p_cmd = self.p_cmd + (out.v_ref * scale * room + self._yield(force, dt)) * dt
        lead = self.p_cmd - T_world_hand[:3, 3]
        ahead = float(np.linalg.norm(lead))
        if ahead > self.LEAD_MAX:
            # A hand that does not follow its set-point is held back by something: the lead it
            # would run up is force on the grasp once it gives (see LEAD_MAX).
            self.p_cmd = T_world_hand[:3, 3] + lead * (self.LEAD_MAX / ahead)
            if self._lead_since is None:
                self._lead_since = t
        else:
            self._lead_since = None
        T = _EYE4.copy()
        T[:3, :3] = _rotation(Z_WORLD, out.hand_yaw_world) @ self.R0
        T[:3, 3] = self.p_cmd
        near_done = out.door_angle_est >= self.skill.target_angle - self.skill.near_done
        if self.guard and room == 0.0 and near_done:
            # Open as far as the robot takes it: held as a door that reached its goal is (the
            # pose commanded, not the hand's, which lags it by a few mm: a jump to the hand
            # loaded the grasp with 80 N while the base came to rest).
            self._done(T, t, f"{self._clear_text(out)}: open as far as the robot takes it")
            return T, whole_body
        held_back = self._lead_since is not None and t - self._lead_since >= self.HELD_LEAD_S
        base_held = self._base_stopped or self._keepout_held
        at_reach = base_held and self._at_reach(T_world_hand)
        if base_held and (at_reach or held_back):
            # The base stands (the leaf or the doorway too near it) and the arm has pushed on
            # to its reach: further on, its elbow straightens and the grasp takes the load (the
            # hand stopped dead, 76 and 101 N a sample apart, on the push door of BaseKeepout),
            # or the hand no longer follows its set-point, which the arm cannot reach in that
            # orientation (57 N held, then 98 N, 1.28 m from the shoulder: ajar campaign seed
            # 317, episode 19).
            how = "the arm at its reach" if at_reach else "the hand no longer follows"
            text = (f"{how} ({self._extension:.2f} m from the shoulder) with the base stopped "
                    f"at {math.degrees(out.door_angle_est):.0f} deg (estimated)")
            if near_done:
                self._done(T, t, f"{text}: open as far as the robot takes it")
                return T, whole_body
            self._stop(T_world_hand, "reach", text, t)
            return self.T_hold, whole_body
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
            self._done(T, t)
        follows = self.skill.base == "follow" or self._following
        # After an impact (or braced for one) the base halts until the speed is back to half:
        # a push door's base, following the hand into the doorway, drove on after the leaf had
        # stopped dead on an obstacle behind it and loaded the hand from 31 to 93 N in 40 ms with
        # its set-point held where the hand was (blocked_door episode 91, fault campaign seed 151).
        halted = (self._impact is not None or self._braced is not None) and scale < 0.5
        if follows and not halted and (self.skill.base == "follow" or scale >= 0.5):
            self._follow(T_world_hand, self._base_room(t, T_world_hand, out) if self.base_guard else 1.0)
        elif follows:
            self.robot.command_base(0.0, 0.0)
        return T, whole_body

    def _room(self, t: float, T_world_hand: np.ndarray, out: ControlOutput) -> float:
        """The speed scale (0-1) the leaf leaves the robot's body: 1 beyond ``clearance_slow`` m,
        down to 0.2 towards ``clearance_stop``, 0 there. Stopped there, the door is open as far
        as the robot takes it within ``near_done`` of the goal; short of that, the stop lasts until
        the leaf is ``clearance_slow`` away again, and after ``stall_s`` it is a fault.

        The leaf as the robot believes it to stand: its face from the hinge estimate, turned so
        that the hand stands ``standoff`` in front of it, from ``INNER`` m inside the hand out to
        the spindle and a backset beyond. Where the hand is, the leaf is; the
        estimate's errors grow towards the hinge (a hinge estimate 3 deg off moves the free edge
        1 cm). The leaf met the robot with its free edge in each campaign case (upper arm, base)."""
        sk = self.skill
        if t < self._recheck_at:
            return 1.0  # the leaf cannot have come within clearance_slow yet (see below)
        a, u, edge = self._leaf(T_world_hand, out)
        boxes = {k: v for k, v in self.robot.body_boxes().items() if k in sk.clearance_parts}
        # The leaf's outer part only, from INNER m inside the hand to the free edge: the part that
        # sweeps the widest arc towards the robot, and where the estimate holds. Nearer the hinge
        # it does not: with the hinge estimate 50 % off, the whole leaf read 0 cm from the base.
        inner = max(0.0, a - self.INNER)
        p_inner = out.p_hinge_est[:2] + inner * u
        self.clearance, self.clearance_part = leaf_clearance(boxes, p_inner, u, edge - inner)
        self.clearance_to = "the leaf"
        if self._watch is not None and t >= self._look_at:
            self._look_at = t + self.LOOK_PERIOD
            self._look_for_obstacles(out.p_hinge_est)
        if len(self._obstacles):
            near, part = points_clearance(boxes, self._obstacles)
            if near < self.clearance:
                self.clearance, self.clearance_part, self.clearance_to = near, part, "an obstacle the laser saw"
        # Down to a fifth of the speed, not to nothing: a scale that fades to 0 leaves the hand
        # creeping for ever just short of the stop, the hinge estimate wandering with it.
        room = min(1.0, max(0.2, (self.clearance - sk.clearance_stop) / (sk.clearance_slow - sk.clearance_stop)))
        if self._clear_since is not None and self.clearance > sk.clearance_slow:
            self._clear_since = None  # room again (the base moved off): the opening goes on
        if self._clear_since is None and self.clearance > sk.clearance_slow:
            # Far from the leaf, look again only when it could be near: leaf and body close on
            # each other at most CLOSING_SPEED (the check costs 0.4 ms; every control tick, it
            # took more of the mission's wall time than physics and IK together).
            self._recheck_at = t + (self.clearance - sk.clearance_slow) / self.CLOSING_SPEED
        if self._clear_since is None and self.clearance > sk.clearance_stop:
            return room
        if out.door_angle_est >= sk.target_angle - sk.near_done:
            return 0.0  # done: update holds the pose commanded
        # Stopped until the leaf is clearance_slow away again (no chatter about the stop).
        if self._clear_since is None:
            self._clear_since = (t, self.robot.odometry().xy.copy())
            self.events.append(f"{self._clear_text(out)}: the hand stops, the leaf would meet it")
        elif t - self._clear_since[0] >= sk.stall_s:
            moved = float(np.linalg.norm(self.robot.odometry().xy - self._clear_since[1]))
            why = ("the base did not move (its path blocked)" if moved < 0.02
                   else f"the base moved {moved * 100:.0f} cm and made no room")
            self._stop(T_world_hand, "clearance", f"{self._clear_text(out)} for {sk.stall_s:.0f} s: {why}", t)
        return 0.0

    def _leaf(self, T_world_hand: np.ndarray, out: ControlOutput) -> tuple[float, np.ndarray, float]:
        """The leaf as the robot believes it to stand, seen from above: (the hand's distance
        along it from the hinge estimate (m), its unit direction (2,), the free edge's distance
        (m)). Its face through the hinge estimate, turned so that the hand stands ``standoff`` in
        front of it; the free edge a backset beyond the spindle (see __init__)."""
        d = (T_world_hand[:3, 3] - out.p_hinge_est)[:2]
        r2 = float(d @ d)
        a = math.sqrt(max(r2 - self._standoff ** 2, 1e-6))
        b = self._standoff * self._face_side
        u = (a * d - b * np.array([-d[1], d[0]])) / max(r2, 1e-9)
        edge = min(max(self._width, a + self._beyond - self.EDGE_AGREE), a + self._beyond + self.EDGE_AGREE)
        return a, u, edge

    def _base_room(self, t: float, T_world_hand: np.ndarray, out: ControlOutput) -> float:
        """A push door's: the speed scale (0-1) the leaf leaves the following base, 1 beyond
        ``clearance_slow`` m of it, 0 at ``clearance_stop``. The whole leaf as believed, from the
        hinge out: in the doorway the base passes the part by the hinge too. Stopped, the base
        stands and the arm pushes on alone, within its reach."""
        sk = self.skill
        if t < self._base_recheck_at:
            return 1.0
        _, u, edge = self._leaf(T_world_hand, out)
        base = {k: v for k, v in self.robot.body_boxes().items() if k == "base"}
        self.base_clearance, _ = leaf_clearance(base, out.p_hinge_est[:2], u, edge)
        if self.base_clearance > sk.clearance_slow:
            self._base_recheck_at = t + (self.base_clearance - sk.clearance_slow) / self.CLOSING_SPEED
        room = min(1.0, max(0.0, (self.base_clearance - sk.clearance_stop) / (sk.clearance_slow - sk.clearance_stop)))
        if room == 0.0 and not self._base_stopped:
            self.events.append(f"the leaf {self.base_clearance * 100:.1f} cm from the robot's base at "
                               f"{math.degrees(out.door_angle_est):.0f} deg (estimated): the base stops, "
                               f"the arm pushes on")
        self._base_stopped = room == 0.0
        return room

    def _done(self, T: np.ndarray, t: float, why: str | None = None) -> None:
        """The door opened (or as far as the robot takes it: ``why``): held at ``T``."""
        if why is not None:
            self.events.append(why)
        self.reached, self.t_reached = True, t
        self._stop(T, None, None, t)

    def _at_reach(self, T_world_hand: np.ndarray) -> bool:
        """Whether the hand stands ``REACH_STOP`` of the arm's reach or more from its shoulder."""
        dims = self.robot.dims
        odo = self.robot.odometry()
        c, s = math.cos(odo.yaw), math.sin(odo.yaw)
        sh = dims.T_base_shoulder[:3, 3]
        shoulder = np.array([odo.xy[0] + c * sh[0] - s * sh[1], odo.xy[1] + s * sh[0] + c * sh[1], sh[2]])
        self._extension = float(np.linalg.norm(T_world_hand[:3, 3] - shoulder))
        return self._extension >= self.REACH_STOP * dims.arm_reach

    def _clear_text(self, out: ControlOutput) -> str:
        part = self.clearance_part.replace("_", " ")
        return (f"{self.clearance_to} {self.clearance * 100:.1f} cm from the robot's {part} "
                f"at {math.degrees(out.door_angle_est):.0f} deg (estimated)")

    def _follow(self, T_world_hand: np.ndarray, room: float = 1.0) -> None:
        """Base servo (no sideways motion) that keeps the hand between ``reach`` m
        ahead of the base centre and within ``bearing_max`` rad of its heading: backs
        off and turns as a pulled door comes, drives into the doorway behind a pushed
        one. The arm-only IK sees the moving base at the next tick.

        The bearing bound matters on pulled doors: the hand goes round the leaf's free
        edge and ends up beside the base, not ahead of it. Backing off along the heading
        alone (no bound) left the hand 0.5 m ahead and 0.75 m to the side on a 1.2 m
        door, the elbow straight at 90 deg and the force limit tripped (67-83 N on
        random rooms); turning the base once the bearing passes 40 deg keeps the arm
        bent (peaks 13-47 N on the same rooms). ``room`` (0-1) scales its speed and turn rate
        (:meth:`_base_room`); a push door's base keeps off what its laser sees by the doorway
        (:class:`BaseKeepout`)."""
        sk = self.skill
        follow_base(self.robot, T_world_hand[:3, 3], sk.reach, sk.bearing_max, gain=sk.base_gain,
                    speed=sk.base_speed * room, turn_rate=sk.base_turn_rate * room, keepout=self._keepout)
        k = self._keepout
        if k is not None and k.held != self._keepout_held:
            self._keepout_held = k.held
            if k.held and self.robot.time >= self._keepout_told_at + 2.0:  # once, not on every stop and go
                self._keepout_told_at = self.robot.time
                self.events.append(f"what the laser sees by the doorway {k.clearance * 100:.1f} cm from the robot's "
                                   f"base: the base holds back, the arm pushes on")


def follow_command(robot: Robot, p_hand_world: np.ndarray, reach: tuple[float, float], bearing_max: float, *,
                   gain: float = 1.0, speed: float = 0.3, turn_rate: float = 0.2) -> tuple[float, float]:
    """The base servo of :meth:`_OpenLaw._follow` (no sideways motion): (v m/s, omega rad/s)
    that drive along the heading to keep the hand between ``reach`` = (lo, hi) m ahead of the
    base centre, and turn to keep it within ``bearing_max`` rad of the heading; ``gain`` 1/s,
    ``speed`` m/s and ``turn_rate`` rad/s bound them."""
    odo = robot.odometry()
    c, s = math.cos(odo.yaw), math.sin(odo.yaw)
    d = np.asarray(p_hand_world, dtype=float)[:2] - odo.xy
    ahead, left = float(c * d[0] + s * d[1]), float(-s * d[0] + c * d[1])
    lo, hi = reach
    v = gain * (ahead - min(max(ahead, lo), hi))
    bearing = math.atan2(left, max(ahead, 0.05))
    w = gain * (bearing - min(max(bearing, -bearing_max), bearing_max))
    return max(-speed, min(speed, v)), max(-turn_rate, min(turn_rate, w))


def follow_base(robot: Robot, p_hand_world: np.ndarray, reach: tuple[float, float], bearing_max: float, *,
                gain: float = 1.0, speed: float = 0.3, turn_rate: float = 0.2,
                keepout: "BaseKeepout | None" = None) -> None:
    """One step of :func:`follow_command`, commanded; ``keepout`` scales its drive and its turn
    each by the room the base's laser leaves them (:class:`BaseKeepout`).
    :class:`dora_bt.skills.pushing.PushLeaf` uses it too."""
    v, w = follow_command(robot, p_hand_world, reach, bearing_max, gain=gain, speed=speed, turn_rate=turn_rate)
    if keepout is not None:
        v, w = keepout.scale(v, w)
    robot.command_base(v, w)


class BaseKeepout:
    """Keeps a base that follows the hand into a doorway off what its laser sees there: the
    jambs, the casing, the wall beside the doorway, the leaf's foot. A velocity damper, as
    mink's collision-avoidance limit is for the arm: the drive and the turn are each scaled
    so that the clearance they close (its rate, from the clearance after ``DT`` s of that
    motion alone) closes no faster than ``GAIN`` times what is left above ``stop`` m. A motion
    that opens the clearance up keeps its speed, so a corner by the casing turns the base off
    it, or backs it off, rather than stopping it for good; the base comes to rest ``stop`` m
    from what it meets.

    A base following a push door's hand in, turned to keep the hand ahead, met the latch
    side's casing with a front corner: 87 ticks of contact and 92-103 N on the hand, a push
    door ajar at 34 deg (ajar campaign seed 311, episode 16). The leaf as the robot believes it
    to stand (:meth:`_OpenLaw._base_room`) does not show the casing.

    ``center`` (x-y, world) and ``radius`` (m): the returns kept, those near the doorway. The
    laser is read every ``PERIOD`` s (at 0.3 m/s the base moves 1.5 cm in that time); beyond
    ``FAR`` m nothing is near enough to matter before the next reading."""

    PERIOD = 0.05
    DT = 0.1  # s: the motion the closing rate is measured over
    GAIN = 2.0  # 1/s: 8 cm from the stop, the base closes at most 0.16 m/s
    FAR = 0.3  # m
    HELD = 0.25

    def __init__(self, robot: Robot, center: np.ndarray, radius: float, stop: float = 0.03):
        self.robot, self.center, self.radius = robot, np.asarray(center, dtype=float)[:2], radius
        self.stop = stop
        self._points = np.zeros((0, 2))
        self._at = -math.inf
        self.clearance = math.inf  # m, the base to the nearest return now
        self.held = False  # the last command was cut to under HELD of itself, drive and turn both

    @classmethod
    def around(cls, robot: Robot, center: np.ndarray, radius: float, stop: float = 0.03) -> "BaseKeepout | None":
        """The keepout for ``robot``, or None where it has no laser or no model of its body."""
        if not (hasattr(robot, "scan") and hasattr(robot, "body_boxes")):
            return None
        return cls(robot, center, radius, stop)

    def _look(self) -> None:
        t = self.robot.time
        if t >= self._at:
            self._at = t + self.PERIOD
            p = self.robot.scan().points_world()
            self._points = p[np.linalg.norm(p - self.center, axis=1) < self.radius]

    def _factor(self, after: float) -> float:
        closing = (self.clearance - after) / self.DT  # m/s
        if closing <= 0.0:
            return 1.0
        return min(1.0, self.GAIN * max(0.0, self.clearance - self.stop) / closing)

    def scale(self, v: float, w: float) -> tuple[float, float]:
        """(v, w) scaled by the room each leaves (see the class)."""
        self._look()
        self.held = False
        if not len(self._points) or (v == 0.0 and w == 0.0):
            return v, w
        corners = self.robot.body_boxes()["base"][:, :2]
        self.clearance, _ = points_clearance({"base": corners}, self._points)
        if self.clearance > self.FAR:
            return v, w
        odo = self.robot.odometry()
        c, s = math.cos(odo.yaw), math.sin(odo.yaw)
        ahead, _ = points_clearance({"base": corners + v * self.DT * np.array([c, s])}, self._points)
        a = w * self.DT
        R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        turned, _ = points_clearance({"base": (corners - odo.xy) @ R.T + odo.xy}, self._points)
        fv, fw = self._factor(ahead), self._factor(turned)
        self.held = (v == 0.0 or fv < self.HELD) and (w == 0.0 or fw < self.HELD)
        return v * fv, w * fw


# The 12 edges of a box whose corner k has the signs of the bits of k (SimRobot.body_boxes).
_BOX_EDGES = np.array([(k, k | b) for b in (1, 2, 4) for k in range(8) if not k & b])


def _segment_distances(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Distances (n,) in the plane between the segment a0-a1 (2,) and the segments b0-b1 (n, 2)
    (0 where they cross). Squared sums on columns, one root at the end: with np.linalg.norm
    and np.clip per pair of ends, this cost 2.4 times as much (it runs at the control rate
    while the leaf is near)."""
    da, db = a1 - a0, b1 - b0
    # the ends of every b to the segment a, both ends at once
    p = np.concatenate((b0, b1)) - a0
    t = np.minimum(np.maximum(p @ da / max(float(da @ da), 1e-12), 0.0), 1.0)
    qx, qy = p[:, 0] - t * da[0], p[:, 1] - t * da[1]
    d_ends = qx * qx + qy * qy
    n = len(b0)
    d2 = np.minimum(d_ends[:n], d_ends[n:])
    # the two ends of a to every b
    dbx, dby = db[:, 0], db[:, 1]
    length2 = np.maximum(dbx * dbx + dby * dby, 1e-12)
    for a in (a0, a1):
        w = a - b0
        t = np.minimum(np.maximum((w[:, 0] * dbx + w[:, 1] * dby) / length2, 0.0), 1.0)
        qx, qy = w[:, 0] - t * dbx, w[:, 1] - t * dby
        d2 = np.minimum(d2, qx * qx + qy * qy)
    # crossing: the ends of a on either side of b, and those of b on either side of a
    c0 = da[0] * (b0[:, 1] - a0[1]) - da[1] * (b0[:, 0] - a0[0])
    c1 = da[0] * (b1[:, 1] - a0[1]) - da[1] * (b1[:, 0] - a0[0])
    w0, w1 = a0 - b0, a1 - b0
    e0 = dbx * w0[:, 1] - dby * w0[:, 0]
    e1 = dbx * w1[:, 1] - dby * w1[:, 0]
    d2[(np.sign(c0) != np.sign(c1)) & (np.sign(e0) != np.sign(e1))] = 0.0
    return np.sqrt(d2)


def _box_edges(boxes: dict[str, np.ndarray]) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Every part's boxes seen from above at once: (part names, the part of each edge, the
    edges' two ends (n, 2) each)."""
    names = list(boxes)
    corners = [np.asarray(boxes[k], dtype=float)[:, :2].reshape(-1, 8, 2) for k in names]
    owner = np.repeat(np.arange(len(names)), [len(c) * len(_BOX_EDGES) for c in corners])
    e = np.concatenate(corners)[:, _BOX_EDGES]  # (boxes, 12, 2 ends, 2)
    return names, owner, e[..., 0, :].reshape(-1, 2), e[..., 1, :].reshape(-1, 2)


def leaf_clearance(boxes: dict[str, np.ndarray], p_hinge: np.ndarray, u_leaf: np.ndarray,
                   length: float) -> tuple[float, str]:
    """(m, part): how far the robot's body (:meth:`dora_bt.world.SimRobot.body_boxes`: corners of
    boxes, per part) stands from a leaf seen from above, the segment from ``p_hinge`` along the
    unit ``u_leaf`` (x-y) for ``length`` m, and the nearest part. Heights are left out: a leaf
    reaches from the floor to above the robot."""
    if not boxes:
        return math.inf, ""
    a0 = np.asarray(p_hinge, dtype=float)[:2]
    a1 = a0 + length * np.asarray(u_leaf, dtype=float)[:2]
    names, owner, b0, b1 = _box_edges(boxes)  # one numpy pass over all edges: per part, 2 ms a tick
    dist = _segment_distances(a0, a1, b0, b1)
    i = int(np.argmin(dist))
    return float(dist[i]), names[owner[i]]


def points_clearance(boxes: dict[str, np.ndarray], points: np.ndarray) -> tuple[float, str]:
    """(m, part): how far the robot's body (as in :func:`leaf_clearance`) stands from the
    nearest of ``points`` (N, 2), seen from above, and its nearest part."""
    if not boxes or not len(points):
        return math.inf, ""
    names, owner, s0, s1 = _box_edges(boxes)
    d = s1 - s0
    p = np.asarray(points, dtype=float)
    wx, wy = p[:, 0, None] - s0[:, 0], p[:, 1, None] - s0[:, 1]  # (points, edges)
    length2 = np.maximum(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1], 1e-12)
    t = np.minimum(np.maximum((wx * d[:, 0] + wy * d[:, 1]) / length2, 0.0), 1.0)
    qx, qy = wx - t * d[:, 0], wy - t * d[:, 1]
    d2 = (qx * qx + qy * qy).min(axis=0)  # per edge, its nearest point
    i = int(np.argmin(d2))
    return math.sqrt(float(d2[i])), names[owner[i]]


class AdaptiveOpen(LawSkill):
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
    A pulled leaf swings towards the robot: the robot keeps its own body (base, shoulder, upper
    arm, forearm: ``clearance_parts`` of ``robot.body_boxes()``) clear of the leaf as it believes
    it to stand (from the hinge estimate through the hand, :meth:`_OpenLaw._room`). The hand
    slows from ``clearance_slow`` m and stops at ``clearance_stop``: within ``near_done`` of the
    goal the door is open as far as the robot takes it (SUCCESS), short of it a stop that lasts
    ``stall_s`` is a fault (``"clearance"``: a base that cannot back away). An estimate that
    reads low (wheel slip, a door ajar taken for closed) otherwise swung the free edge into the
    upper arm at 97-102 deg (113-152 N in one sample, faster than any reflex); normal pulls end
    with the upper arm 1-14 cm from the leaf. A pushed leaf swings away from the robot, and the
    base following it into the doorway keeps clear of it the same way (:meth:`_OpenLaw._base_room`:
    the base slows from ``clearance_slow`` and stands at ``clearance_stop``; the arm pushes on
    alone). ``clearance_stop = 0`` turns both off.

    The force limit holds. The wrist's force is conditioned first
    (:class:`dora_bt.control.WrenchConditioner`: tared in the sensor frame, single-sample
    spikes rejected, a bias step tared away, a silent sensor noticed). The hand's speed
    then scales down as |F| nears 90 % of the limit (:func:`dora_bt.control.force_governor`),
    and above that the set-point gives way along the force. A latched door, an obstacle
    or a person pushing back brings the hand to a stop below the limit, rather than
    through it. An impact (|F| up 25 N over two samples, one after the other) stops the
    base at once (whole-body motion resumes once the load is gone): a base backing away
    at 0.1 m/s would otherwise keep loading the grasp for the 0.2 s it takes to stop. Its
    first sample (15 N up, against the hand's way) already brings the set-point back to the
    hand for a tick; after an impact the governor's ceiling is 75 % of the limit, and a
    following base waits for half the speed. The set-point never leads the hand by more
    than ``_OpenLaw.LEAD_MAX`` (6 mm).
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
    ``"control"``, ``"estimate"``, ``"clearance"``, ``"arm_held"``, ``"timeout"``), ``fault_time`` and ``t_pull_start`` (s,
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
                 min_travel_frac: float = 0.6, stall_s: float = 3.0, clearance_stop: float = 0.03,
                 clearance_slow: float = 0.08, near_done: float = math.radians(10.0),
                 clearance_parts: tuple[str, ...] = ("base", "shoulder", "upper_arm", "forearm"),
                 open_enough: float | None = None):
        super().__init__()
        self.stall_s = float(stall_s)
        self.open_enough = None if open_enough is None else float(open_enough)
        if clearance_stop > 0 and not clearance_slow > clearance_stop:
            raise InvalidSpec("AdaptiveOpen", "clearance_slow", clearance_slow, f"> clearance_stop={clearance_stop} m")
        self.clearance_stop, self.clearance_slow, self.near_done = clearance_stop, clearance_slow, near_done
        self.clearance_parts = tuple(clearance_parts)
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
                   "clearance": "no room", "arm_held": "arm held", "reach": "out of reach",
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
