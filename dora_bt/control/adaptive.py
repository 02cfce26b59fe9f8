r"""Adaptive force/velocity door opening: thesis eq. (3)-(11), after Karayiannidis et al.,
"Open sesame! Adaptive force/velocity control for opening unknown doors" (IROS 2012).

The hand holds the handle and moves on an arc about a vertical hinge whose position
is only estimated. Everything happens in the horizontal plane (the thesis zeroes
F_z). Per control tick, with ``F`` the filtered, tared force the *environment applies
to the hand* (world frame, :class:`dora_bt.interface.Wrench`), ``p_e`` the hand::

    r     = p0_est - p_e,  r_hat = r / |r|                    (3)-(4)  hand -> hinge
    F_r   = r_hat . F,     dF = F_r - F_r_des                 (5)-(6)
    I    += dt dF                                              (7)    clamped, N s
    F_fb  = dF + beta I                                        (8)
    v_ref = v_des t_hat + clip(alpha F_fb) r_hat               (9)    t_hat: opening tangent
    p0_est += -dt gamma / |r| (k_f dF + k_I I) v_curr          (10)-(11)  SIGN FLIPPED
    p0_est += A^-1 w u (u . (m - p0_est)),  A += w u u^T       chord term (below)

Sign of eq. (10). ``F_r > 0`` means the door pulls the hand towards the hinge. Let the
estimate be off by ``e = p0_est - p0`` (true radius R, true unit tangent t, radial r).
To first order ``t_hat = t - (e.t / R) r``, so commanding ``v_des t_hat`` drives the
hand *away* from the true hinge at ``v_des (e.t) / R`` when ``e.t > 0``; the rigid door
stops it and pulls back, so ``F_r > 0``. The estimate must then move by ``-(e.t) t``,
i.e. *against* ``v_curr``: ``p0_dot = -gamma/|r| (...) v_curr``. An estimate beyond
the true hinge along the door (radius too large) has ``e.t = |e| sin(angle) > 0`` once
the door swings: the arm stretches the door, ``F_r > 0``. One short of the hinge
commands too tight an arc (thesis 4.2.3): the arm pushes along the door, ``F_r < 0``,
and the same law moves the estimate with ``v_curr``, towards the true hinge. Eq. (10)
as printed (``+``) moves it the wrong way and diverges; it holds only for the opposite
force sign (force the hand applies to the door), under which eq. (9) would be
positive feedback.
With this module's sign, eq. (9) is right as printed and eq. (10) flips.

``F_r_des > 0`` (default 2 N): the arm keeps a small pull *away* from the hinge (the
door is in tension). On the usual lever, whose free end points at the hinge, that
load pushes the fingers toward the lever's root, not off its end, and it keeps F_r
clear of zero, where the grasp's play would flip the sign of the signal.

What each estimate term sees. Both the force term (10) and the kinematic *chord term*
observe only ``e.t``, the error along the current tangent. The error along the
radius is invisible until the door has swung far enough for it to become
tangential: the hinge is found from the curvature of the hand's path, not from a
single force reading. The gradient law (10) forgets, so it recovers only part of a
radius error over 90 deg. The chord term is Karayiannidis' constraint (the hand's
velocity is orthogonal to the true radius) in its exact, memory-keeping form: every
chord of the hand's path, of direction ``u``, length ``w`` and midpoint ``m``, has a
perpendicular bisector through the hinge, ``u . (p0 - m) = 0``. Recursive least
squares over these lines, with the perception estimate as a prior worth
``prior_weight`` metres of chord, gives ``p0_est``. It uses the robot's own
kinematics only, so it keeps working with ``force_feedback=False`` (thesis 4.2.1)
and is not fooled by force bias. In the tests' rigid-door model, with the hinge
off by 30 % of the radius along the door, the force term alone (gamma 0.5, chord
term off) leaves 55-83 % of the error after 90 deg and the chord term about 10 %.
The force term stays, at gamma 0.05 rather than Table 2's 0.5: whatever it moves is
kept by the least squares as if it were data, and its input is polluted by the
tangential (door-damping) force that leaks into ``F_r`` through a wrong ``r_hat``.
``v_curr`` is the previous tick's ``v_ref``, as in the thesis code.

Gains for a stiff position-controlled arm at 100 Hz. The radial loop is
``delta_dot = -alpha k delta`` for an arm+door stiffness ``k`` (N/m): it needs
``alpha k dt`` well below 1 and ``alpha k`` (rad/s) well below the filter cutoff. Table 2
(alpha 0.05, dt 0.1 s, v 0.5 m/s) gives ``alpha k dt = 15`` at k = 3000 N/m: unstable.
The defaults (alpha 0.002 m/(N s), dt 0.01 s, v 0.1 m/s after a 1 s ramp, feedback
clipped to 0.05 m/s) give ``alpha k = 6 rad/s`` at 3000 N/m and stay stable to about
15000 N/m with the 5 Hz filter.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import DoraError, InvalidSpec
from .filters import ButterworthLowPass, ForceTare


class ControlError(DoraError):
    """The door-opening law cannot go on (its hinge estimate became meaningless)."""


@dataclass(frozen=True)
class AdaptiveConfig:
    """Gains of the adaptive door-opening law (units as in the module docstring).

    ``alpha`` m/(N s); ``beta`` 1/s; ``gamma`` dimensionless; ``k_f`` m/N;
    ``k_I`` m/(N s); forces N; speeds m/s; times s; lengths m.
    """

    alpha: float = 0.002
    beta: float = 0.5
    gamma: float = 0.05
    k_f: float = 0.1
    k_I: float = 0.05
    f_radial_desired: float = 2.0  # > 0: the arm pulls away from the hinge
    v_desired: float = 0.1
    ramp_time: float = 1.0
    feedback_clip: float = 0.05  # |alpha F_fb| bound, m/s
    integral_limit: float = 20.0  # |I| bound, N s (anti-windup)
    force_feedback: bool = True  # False: v_ref = v_des t_hat only (thesis 4.2.1)
    filter_cutoff_hz: float = 5.0
    tare_samples: int = 10  # held still at the start; 0.1 s at 100 Hz
    chord_length: float = 0.015  # hand travel per chord-term update
    prior_weight: float = 0.005  # perception estimate's weight, m of chord
    kinematic_update: bool = True  # chord term on/off
    min_radius: float = 0.1  # hinge estimate closer to the hand than this: ControlError

    def __post_init__(self):
        positive = ("alpha", "v_desired", "ramp_time", "feedback_clip", "integral_limit", "filter_cutoff_hz",
                    "chord_length", "prior_weight", "min_radius")
        for name in positive:
            if not getattr(self, name) > 0:
                raise InvalidSpec("AdaptiveConfig", name, getattr(self, name), "> 0")
        for name in ("beta", "gamma", "k_f", "k_I"):
            if not getattr(self, name) >= 0:
                raise InvalidSpec("AdaptiveConfig", name, getattr(self, name), ">= 0")
        if self.tare_samples < 1:
            raise InvalidSpec("AdaptiveConfig", "tare_samples", self.tare_samples, ">= 1")


REFERENCE_RADIUS = 0.77  # m, handle to hinge on the 0.9 m door the defaults were found on


def scaled_to_radius(config: AdaptiveConfig, radius: float, reference: float = REFERENCE_RADIUS) -> AdaptiveConfig:
    """``config`` for an object whose handle is ``radius`` m from its hinge: the lengths
    and the speed scaled by ``radius / reference``, so that the hand sweeps the same
    angle per second, per chord and per prior weight as on the door the defaults were
    found on. ``v_desired`` 0.1 m/s on a 0.125 m lid turns it at 46 deg/s; the grasp then
    lags, and each chord of 3 cm spans 14 deg.

    The loop gain ``alpha`` is not a length: it depends on how stiff the arm and the
    object are (module docstring); set it separately."""
    k = float(radius) / reference
    if not k > 0:
        raise InvalidSpec("scaled_to_radius", "radius", radius, "> 0 m")
    return dataclasses.replace(
        config,
        v_desired=config.v_desired * k,
        feedback_clip=config.feedback_clip * k,
        chord_length=config.chord_length * k,
        prior_weight=config.prior_weight * k,
        min_radius=min(config.min_radius, 0.25 * float(radius)),
    )


@dataclass(frozen=True, eq=False)
class ControlOutput:
    """One tick of :class:`AdaptiveDoorController`, world frame. The velocities and unit
    vectors are horizontal (z = 0); ``p_hinge_est`` keeps the perception's height.

    ``v_ref`` (m/s) is the hand velocity to command; ``v_ref_no_feedback`` its tangent
    term alone (thesis Fig. 21). ``r_hat`` (hand -> hinge) and ``tangent`` (opening
    direction) are the unit vectors ``v_ref`` was built from; ``p_hinge_est`` (m) is
    the estimate *after* this tick's update, and ``radius_est`` (m), ``door_angle_est``
    (rad, swept by the hand about ``p_hinge_est`` since the start, > 0 opening) and
    ``hand_yaw_world`` (rad, the start yaw turned with the door, thesis 5.4.6) follow
    from it. ``f_radial`` (N, filtered and tared, > 0 towards the hinge),
    ``f_radial_error = f_radial - f_radial_desired``. ``taring`` is True while the
    bias is being captured (the hand is held still).
    """

    v_ref: np.ndarray
    v_ref_no_feedback: np.ndarray
    p_hinge_est: np.ndarray
    r_hat: np.ndarray
    tangent: np.ndarray
    f_radial: float
    f_radial_error: float
    door_angle_est: float
    radius_est: float
    hand_yaw_world: float
    taring: bool


def _horizontal(v: np.ndarray) -> np.ndarray:
    return np.array([v[0], v[1], 0.0])


def _clip(x: float, limit: float) -> float:
    return max(-limit, min(limit, x))


def _ccw(v: np.ndarray) -> np.ndarray:
    """``z x v`` for a horizontal ``v``: v turned +90 deg about world z."""
    return np.array([-v[1], v[0], 0.0])


class AdaptiveDoorController:
    """Thesis eq. (3)-(11) with the sign of (10) fixed and a kinematic chord term.

    Args:
        config: the gains.
        p_hinge_initial_world: (3,) m, the perception's hinge estimate (any point on
            the vertical hinge axis).
        p_hand_initial_world: (3,) m, the grasp point at the start of the pull.
        opening_direction_world: (3,) the way the handle must first move to open the
            door: towards the robot for a pull door, away for a push door. Only its
            sense matters; it picks which way round the hinge the hand goes, so any
            hinge side and either opening direction work. It must lie within 60 deg
            of the initial arc tangent.
        hand_yaw_initial_world: rad, the hand's yaw about world z at the grasp.

    Feed :meth:`update` at the control rate. Integrate the commanded set-point,
    ``p_cmd += v_ref dt`` from the grasp pose: the accumulated radial mismatch is what
    the arm's stiffness turns into ``F_r`` and what the feedback term regulates.
    """

    def __init__(
        self,
        config: AdaptiveConfig,
        p_hinge_initial_world: np.ndarray,
        p_hand_initial_world: np.ndarray,
        opening_direction_world: np.ndarray,
        hand_yaw_initial_world: float = 0.0,
    ):
        self.config = config
        self._p_hinge = np.array(p_hinge_initial_world, dtype=float).reshape(3)
        self._p_start = _horizontal(np.asarray(p_hand_initial_world, dtype=float).reshape(3))
        x0 = self._p_start - _horizontal(self._p_hinge)
        if np.linalg.norm(x0) < config.min_radius:
            raise InvalidSpec("AdaptiveDoorController", "p_hinge_initial_world", self._p_hinge,
                              f"at least min_radius={config.min_radius} m from the hand")
        d = _horizontal(np.asarray(opening_direction_world, dtype=float).reshape(3))
        cos = float(d @ _ccw(x0)) / (np.linalg.norm(d) * np.linalg.norm(x0) + 1e-12)
        if abs(cos) < 0.5:
            raise InvalidSpec("AdaptiveDoorController", "opening_direction_world", d,
                              "within 60 deg of the arc tangent at the grasp")
        # +1: the door turns counter-clockwise seen from above.
        self._sense = 1.0 if cos > 0 else -1.0
        self._yaw0 = float(hand_yaw_initial_world)
        self._tare = ForceTare(config.tare_samples)
        self._filter = ButterworthLowPass(config.filter_cutoff_hz)
        self._integral = 0.0
        self._v_curr = np.zeros(3)
        self._t_moving = 0.0
        self._info = config.prior_weight * np.eye(2)
        self._chord_start: np.ndarray | None = None

    @property
    def p_hinge_est(self) -> np.ndarray:
        return self._p_hinge.copy()

    def _radial(self, p_hand: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(r_hat hand -> hinge, opening tangent, radius) about the current estimate."""
        r = _horizontal(self._p_hinge) - p_hand
        radius = math.hypot(r[0], r[1])  # horizontal
        if radius < self.config.min_radius:
            raise ControlError(f"hinge estimate {radius:.3f} m from the hand (< {self.config.min_radius} m)")
        r_hat = r / radius
        return r_hat, -self._sense * _ccw(r_hat), radius

    def update(self, p_hand_world: np.ndarray, force_world: np.ndarray, dt: float) -> ControlOutput:
        """One tick: hand position (3,) m, raw force on the hand (3,) N, both world
        frame, and the time since the previous tick ``dt`` (s)."""
        cfg = self.config
        if not dt > 0:
            raise InvalidSpec("AdaptiveDoorController.update", "dt", dt, "> 0 s")
        p = _horizontal(np.asarray(p_hand_world, dtype=float).reshape(3))
        taring = not self._tare.done
        force = _horizontal(self._filter.update(self._tare.update(force_world), dt))
        r_hat, tangent, radius = self._radial(p)
        f_radial = float(r_hat @ force)
        df = f_radial - cfg.f_radial_desired
        if taring:
            v_tan = v_ref = np.zeros(3)
            self._chord_start = p
        else:
            self._t_moving += dt
            v_tan = cfg.v_desired * min(1.0, self._t_moving / cfg.ramp_time) * tangent
            self._integral = _clip(self._integral + dt * df, cfg.integral_limit)
            v_fb = _clip(cfg.alpha * (df + cfg.beta * self._integral), cfg.feedback_clip)
            v_ref = v_tan + v_fb * r_hat if cfg.force_feedback else v_tan
            # eq. (10)-(11), sign flipped (module docstring)
            self._p_hinge -= dt * cfg.gamma / radius * (cfg.k_f * df + cfg.k_I * self._integral) * self._v_curr
            self._v_curr = v_ref.copy()
            if cfg.kinematic_update:
                self._chord_update(p)
        hinge = _horizontal(self._p_hinge)
        x_start = self._p_start - hinge
        x_now = p - hinge
        swept_ccw = math.atan2(float(x_start[0] * x_now[1] - x_start[1] * x_now[0]), float(x_start @ x_now))
        yaw = math.remainder(self._yaw0 + swept_ccw, math.tau)  # wrapped to [-pi, pi]
        return ControlOutput(
            v_ref=v_ref,
            v_ref_no_feedback=v_tan,
            p_hinge_est=self._p_hinge.copy(),
            r_hat=r_hat,
            tangent=tangent,
            f_radial=f_radial,
            f_radial_error=df,
            door_angle_est=self._sense * swept_ccw,
            radius_est=math.hypot(x_now[0], x_now[1]),
            hand_yaw_world=yaw,
            taring=taring,
        )

    def _chord_update(self, p: np.ndarray) -> None:
        """Recursive least squares on ``u . (p0 - m) = 0`` for the chord just travelled."""
        chord = (p - self._chord_start)[:2]
        w = math.hypot(chord[0], chord[1])
        if w < self.config.chord_length:
            return
        u = chord / w
        m = 0.5 * (p + self._chord_start)[:2]
        self._info += w * np.outer(u, u)
        residual = float(u @ (m - self._p_hinge[:2]))
        self._p_hinge[:2] += np.linalg.solve(self._info, w * residual * u)
        self._chord_start = p
