r"""Opening an articulated object whose joint is unknown: a revolute joint of unknown
radius (a cabinet door) or a prismatic one (a drawer), by the adaptive force/velocity
law of Karayiannidis et al. ("Open sesame!", IROS 2012) written for the opening
*direction* rather than the hinge, so that its prismatic limit (infinite radius) is a
point of the estimate like any other.

The hand holds the handle and moves in the horizontal plane. Its path is a circle about
the hinge (curvature ``kappa = +-1/R``) or a straight line (``kappa = 0``), so the
heading of the path at arc length ``s`` is::

    theta(s) = theta0 + kappa s                                  the path model

Every chord of the hand's measured path (direction ``phi_k``, length ``w_k``, its
middle at arc length ``s_k``) observes it exactly for both joints (a circle's chord is
parallel to the tangent at the chord's middle)::

    phi_k = theta0 + kappa s_k                                    one line per chord

and recursive least squares over these lines, weighted by ``w_k``, with the perception's
guess as a prior (``theta0`` the front's normal, ``kappa`` 0 for a drawer or ``1/R`` for
a door hinged on the side the perception says) gives ``(theta0, kappa)``. It uses the
robot's own kinematics only. Per control tick, with ``F`` the tared, filtered force the
environment applies to the hand (world frame)::

    t_hat = (cos theta(s + lead), sin theta(s + lead))           the opening direction
    n_hat = z x t_hat                                            across it
    F_n   = n_hat . F,   I += dt (F_n - F_n_des)                 (5)-(7)
    v_ref = v_des t_hat + clip(alpha (F_n - F_n_des + beta I)) n_hat     (9)

The across term is the law's compliance: a hand commanded off the true path is pushed
back by the constraint, and goes with it, so the path it travels is the joint's and the
chords measure it. (The radial force of the hinge law, eq. (5), is ``F_n`` of a circle;
this law's ``F_n_des`` is 0 by default: a drawer has no inside to pull away from.)

The hand turns about the vertical with the path (``kappa s``): a cabinet door's handle
turns with the leaf, a drawer's does not. The swept angle ``kappa s`` is the door's
angle; a drawer's opening is its travel ``s``. ``radius_est = 1/|kappa|`` (inf for a
drawer) tells the joint: prismatic when it is beyond ``prismatic_radius``.

Gains as :class:`dora_bt.control.AdaptiveConfig`'s (a stiff, position-controlled arm at
100 Hz: ``alpha k dt`` well below 1 for the arm's stiffness ``k``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidSpec
from .filters import ButterworthLowPass, ForceTare


@dataclass(frozen=True)
class JointConfig:
    """Gains of :class:`AdaptiveJointController`. ``alpha`` m/(N s); ``beta`` 1/s; forces N;
    speeds m/s; times s; lengths m; ``kappa_prior_weight`` m^3 (the weight of the prior
    curvature in the least squares: a path of arc length ``s`` brings about ``s^3 / 12``);
    ``theta_prior_weight`` m (of chord)."""

    alpha: float = 0.002
    beta: float = 0.5
    f_cross_desired: float = 0.0
    v_desired: float = 0.06
    ramp_time: float = 1.0
    feedback_clip: float = 0.05
    integral_limit: float = 20.0
    filter_cutoff_hz: float = 5.0
    tare_samples: int = 10
    chord_length: float = 0.01
    theta_prior_weight: float = 0.02
    kappa_prior_weight: float = 2e-5
    lead: float = 0.01  # m of arc ahead at which the direction is taken
    prismatic_radius: float = 2.0  # m: a path straighter than this is a drawer's
    force_feedback: bool = True

    def __post_init__(self):
        for name in ("alpha", "v_desired", "ramp_time", "feedback_clip", "integral_limit", "filter_cutoff_hz",
                     "chord_length", "theta_prior_weight", "kappa_prior_weight", "prismatic_radius"):
            if not getattr(self, name) > 0:
                raise InvalidSpec("JointConfig", name, getattr(self, name), "> 0")
        if self.tare_samples < 1:
            raise InvalidSpec("JointConfig", "tare_samples", self.tare_samples, ">= 1")


@dataclass(frozen=True, eq=False)
class JointOutput:
    """One tick of :class:`AdaptiveJointController` (world frame, horizontal vectors).

    ``v_ref`` (m/s) the hand velocity to command; ``t_hat`` the opening direction and
    ``n_hat`` across it; ``f_cross`` (N, filtered, tared) the force across the direction,
    ``f_along`` the force along it (< 0: the joint resists); ``travel`` (m) the arc length
    the hand has travelled; ``kappa`` (1/m, > 0: the path turns counter-clockwise seen
    from above) and ``theta0`` (rad) the path estimate; ``angle`` (rad) the path's turn
    since the start (``kappa * travel``: a door's angle); ``taring`` while the bias is
    being captured (the hand held still)."""

    v_ref: np.ndarray
    t_hat: np.ndarray
    n_hat: np.ndarray
    f_cross: float
    f_along: float
    travel: float
    kappa: float
    theta0: float
    angle: float
    taring: bool

    @property
    def radius_est(self) -> float:
        return math.inf if self.kappa == 0 else 1.0 / abs(self.kappa)


def _clip(x: float, limit: float) -> float:
    return max(-limit, min(limit, x))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class AdaptiveJointController:
    """The law of the module docstring.

    Args:
        config: the gains.
        p_hand_initial_world: (3,) m, the grasp point at the start.
        opening_direction_world: (3,) the way the handle first moves (out of the front:
            the front's normal towards the robot); its heading is ``theta0``'s prior.
        kappa_prior: 1/m, the prior curvature: 0 for a drawer, ``+-1/R`` for a door
            (> 0: the path turns counter-clockwise seen from above).
    """

    def __init__(self, config: JointConfig, p_hand_initial_world, opening_direction_world, kappa_prior: float = 0.0):
        self.config = config
        d = np.asarray(opening_direction_world, dtype=float).reshape(3)
        if not math.hypot(d[0], d[1]) > 1e-9:
            raise InvalidSpec("AdaptiveJointController", "opening_direction_world", d, "a horizontal direction")
        self._theta_prior = math.atan2(d[1], d[0])
        self._kappa_prior = float(kappa_prior)
        # Least squares on x = (theta0 - theta_prior, kappa): information matrix and vector.
        self._A = np.diag([config.theta_prior_weight, config.kappa_prior_weight])
        self._b = np.array([0.0, config.kappa_prior_weight * self._kappa_prior])
        self._x = np.array([0.0, self._kappa_prior])
        self._p_prev = np.asarray(p_hand_initial_world, dtype=float).reshape(3)[:2].copy()
        self._chord_start = self._p_prev.copy()
        self._s_chord_start = 0.0
        self.travel = 0.0
        self._tare = ForceTare(config.tare_samples)
        self._filter = ButterworthLowPass(config.filter_cutoff_hz)
        self._integral = 0.0
        self._t_moving = 0.0

    @property
    def theta0(self) -> float:
        return self._theta_prior + float(self._x[0])

    @property
    def kappa(self) -> float:
        return float(self._x[1])

    def heading(self, s: float) -> float:
        """The path's heading (rad) at arc length ``s`` (m) by the current estimate."""
        return self.theta0 + self.kappa * s

    def update(self, p_hand_world, force_world, dt: float) -> JointOutput:
        """One tick: the hand's position (3,) m and the raw force on it (3,) N, world
        frame, and the time since the last tick ``dt`` (s)."""
        cfg = self.config
        if not dt > 0:
            raise InvalidSpec("AdaptiveJointController.update", "dt", dt, "> 0 s")
        p = np.asarray(p_hand_world, dtype=float).reshape(3)[:2]
        taring = not self._tare.done
        f3 = self._filter.update(self._tare.update(np.asarray(force_world, dtype=float)), dt)
        force = np.array([f3[0], f3[1]])
        self.travel += math.hypot(*(p - self._p_prev))
        self._p_prev = p.copy()
        self._chord_update(p)
        th = self.heading(self.travel + cfg.lead)
        t_hat = np.array([math.cos(th), math.sin(th)])
        n_hat = np.array([-t_hat[1], t_hat[0]])
        f_cross, f_along = float(n_hat @ force), float(t_hat @ force)
        df = f_cross - cfg.f_cross_desired
        if taring:
            v = np.zeros(2)
            self._chord_start, self._s_chord_start = p.copy(), self.travel
        else:
            self._t_moving += dt
            v = cfg.v_desired * min(1.0, self._t_moving / cfg.ramp_time) * t_hat
            if cfg.force_feedback:
                self._integral = _clip(self._integral + dt * df, cfg.integral_limit)
                v = v + _clip(cfg.alpha * (df + cfg.beta * self._integral), cfg.feedback_clip) * n_hat
        return JointOutput(
            v_ref=np.array([v[0], v[1], 0.0]),
            t_hat=np.array([t_hat[0], t_hat[1], 0.0]),
            n_hat=np.array([n_hat[0], n_hat[1], 0.0]),
            f_cross=f_cross,
            f_along=f_along,
            travel=self.travel,
            kappa=self.kappa,
            theta0=self.theta0,
            angle=self.kappa * self.travel,
            taring=taring,
        )

    def _chord_update(self, p: np.ndarray) -> None:
        chord = p - self._chord_start
        w = math.hypot(chord[0], chord[1])
        if w < self.config.chord_length:
            return
        s_mid = 0.5 * (self._s_chord_start + self.travel)
        # The chord's heading, unwrapped against the heading the estimate expects there.
        expected = self.heading(s_mid)
        phi = expected + _wrap(math.atan2(chord[1], chord[0]) - expected)
        h = np.array([1.0, s_mid])
        self._A += w * np.outer(h, h)
        self._b += w * h * (phi - self._theta_prior)
        self._x = np.linalg.solve(self._A, self._b)
        self._chord_start, self._s_chord_start = p.copy(), self.travel
