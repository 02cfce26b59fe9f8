"""Force/torque conditioning and grasp supervision for contact tasks (numpy only).

* :class:`ButterworthLowPass` -- 2nd-order Butterworth low-pass, sample-time aware
  (thesis 5.4.5: the raw F/T signal was too noisy for the door-opening law).
* :class:`ForceTare` -- bias capture, averaged over the first few samples of a pull
  (the pressed lever's spring alone puts about 8 N on the wrist sensor).
* :class:`GraspMonitor` -- a settable force limit and lost-grasp detection, fed plain
  numbers by the behaviour layer.
* :class:`WrenchConditioner` -- what a contact controller does with its F/T stream before
  it trusts it: a silent sensor (no new reading) is noticed, the bias is tared in the
  sensor's own frame, single-sample spikes are rejected and a bias step is tared away.
* :func:`force_governor` -- the speed scale that keeps a position-controlled arm under
  its force limit instead of overshooting it.

All forces follow :class:`dora_bt.interface.Wrench`: the force the *environment
applies to the hand*, in N, here expressed in the world frame.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidSpec


class ButterworthLowPass:
    """2nd-order Butterworth low-pass filter on arrays of a fixed shape (per element).

    Bilinear transform with the cutoff pre-warped, so the -3 dB point sits at
    ``cutoff_hz`` for any sample time. With ``K = tan(pi f_c dt)``::

        b = [K^2, 2 K^2, K^2] / n,   a = [1, 2 (K^2 - 1) / n, (1 - sqrt2 K + K^2) / n],
        n = 1 + sqrt2 K + K^2.

    The coefficients are recomputed whenever ``dt`` changes, so a jittery control
    loop keeps its cutoff. The state starts at the first sample (no start-up step).
    """

    def __init__(self, cutoff_hz: float):
        if not cutoff_hz > 0:
            raise InvalidSpec("ButterworthLowPass", "cutoff_hz", cutoff_hz, "> 0")
        self.cutoff_hz = float(cutoff_hz)
        self._dt: float | None = None
        self._b = self._a = (0.0, 0.0, 0.0)
        self._z1: np.ndarray | None = None
        self._z2: np.ndarray | None = None

    def _design(self, dt: float) -> None:
        if not 0 < self.cutoff_hz < 0.5 / dt:
            raise InvalidSpec("ButterworthLowPass", "cutoff_hz", self.cutoff_hz, f"in (0, Nyquist={0.5 / dt:g} Hz)")
        k = np.tan(np.pi * self.cutoff_hz * dt)
        n = 1.0 + np.sqrt(2.0) * k + k * k
        b0 = k * k / n
        self._b = (b0, 2.0 * b0, b0)
        self._a = (1.0, 2.0 * (k * k - 1.0) / n, (1.0 - np.sqrt(2.0) * k + k * k) / n)
        self._dt = dt

    def update(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Filter one sample ``x`` taken ``dt`` seconds after the previous one."""
        if not dt > 0:
            raise InvalidSpec("ButterworthLowPass", "dt", dt, "> 0 s")
        x = np.asarray(x, dtype=float)
        if dt != self._dt:
            self._design(dt)
        (b0, b1, b2), (_, a1, a2) = self._b, self._a
        if self._z1 is None:
            # Steady state of the transposed direct form II for a constant input x.
            self._z1, self._z2 = (1.0 - b0) * x, (b2 - a2) * x
        y = b0 * x + self._z1
        self._z1 = b1 * x - a1 * y + self._z2
        self._z2 = b2 * x - a2 * y
        return y


class ForceTare:
    """Sensor bias captured as the mean of the first ``n_samples`` readings.

    Feed it while the hand holds still at the start of a pull: whatever is on the
    sensor then (gripper weight, the pressed lever's spring, the sensor's own offset)
    is subtracted from every later reading. While capturing, the output is the
    reading minus the running mean, i.e. about zero.
    """

    def __init__(self, n_samples: int = 10):
        if n_samples < 1:
            raise InvalidSpec("ForceTare", "n_samples", n_samples, ">= 1")
        self.n_samples = int(n_samples)
        self._sum: np.ndarray | None = None
        self._count = 0
        self._mean: np.ndarray | None = None  # _sum / _count

    @property
    def done(self) -> bool:
        return self._count >= self.n_samples

    @property
    def bias(self) -> np.ndarray | None:
        """The captured bias (same units and frame as the input), ``None`` until done."""
        return self._sum / self._count if self.done else None

    def update(self, force: np.ndarray) -> np.ndarray:
        """Tared reading: ``force - bias``."""
        force = np.asarray(force, dtype=float)
        if not self.done:
            self._sum = force.copy() if self._sum is None else self._sum + force
            self._count += 1
            self._mean = self._sum / self._count
        return force - self._mean


class GraspState(enum.Enum):
    OK = "ok"
    FORCE_LIMIT = "force_limit"
    LOST_GRASP = "lost_grasp"


@dataclass(frozen=True)
class GraspStatus:
    """What :class:`GraspMonitor` concluded at ``stamp`` (s); ``message`` says why."""

    state: GraspState
    stamp: float
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.state is GraspState.OK


class GraspMonitor:
    """Force limit and lost-grasp detection during a contact task.

    A fault is reported once its condition has held for ``persist_s`` (so one noisy
    sample does not abort a pull, while a real fault is reported well within 0.2 s),
    and then latches: a grasp that was lost stays lost until a new monitor is made.

    Conditions, checked every :meth:`update`:

    * force limit: ``|force| > force_limit`` (N; feed the filtered, tared force);
    * lost grasp: the fingers closed more than ``width_drop`` (m) below
      ``grasp_width`` (the handle slipped out and the fingers collapsed), or below
      ``min_width`` (m; an empty grip, whatever width the fingers started at: a grasp
      handed over already collapsing is lost), or the hand-to-handle distance grew
      beyond ``max_slip`` (m).
    """

    def __init__(
        self,
        grasp_width: float,
        *,
        force_limit: float = 80.0,
        width_drop: float = 0.004,
        max_slip: float = 0.03,
        persist_s: float = 0.05,
        min_width: float = 0.0,
    ):
        for name, value in (("force_limit", force_limit), ("width_drop", width_drop), ("max_slip", max_slip)):
            if not value > 0:
                raise InvalidSpec("GraspMonitor", name, value, "> 0")
        # The fingers' width as measured: an empty grip reads about 0, a hair below it too.
        if not math.isfinite(grasp_width):
            raise InvalidSpec("GraspMonitor", "grasp_width", grasp_width, "a finite width (m)")
        if not 0 <= min_width < 0.1:
            raise InvalidSpec("GraspMonitor", "min_width", min_width, "in [0, 0.1) m")
        if not 0 <= persist_s < 0.2:
            raise InvalidSpec("GraspMonitor", "persist_s", persist_s, "in [0, 0.2) s")
        self.grasp_width = float(grasp_width)
        self.force_limit = float(force_limit)
        self.width_drop = float(width_drop)
        self.min_width = float(min_width)
        self.max_slip = float(max_slip)
        self.persist_s = float(persist_s)
        self._since: dict[GraspState, float] = {}
        self._latched: GraspStatus | None = None

    def update(
        self, stamp: float, force_world: np.ndarray, gripper_width: float, hand_to_handle: float | None = None
    ) -> GraspStatus:
        """Check one sample. ``hand_to_handle`` (m) is ``None`` where it is not known."""
        if self._latched is not None:
            return self._latched
        force = float(np.linalg.norm(force_world))
        conditions = (
            (GraspState.FORCE_LIMIT, force > self.force_limit),
            (GraspState.LOST_GRASP, gripper_width < self.grasp_width - self.width_drop
             or gripper_width < self.min_width
             or (hand_to_handle is not None and hand_to_handle > self.max_slip)),
        )
        for state, active in conditions:
            if not active:
                self._since.pop(state, None)
                continue
            since = self._since.setdefault(state, stamp)
            if stamp - since >= self.persist_s - 1e-9:
                # The message is built here only: at 100 Hz, formatting it on every sample cost more than the checks.
                if state is GraspState.FORCE_LIMIT:
                    message = f"|F|={force:.1f} N > limit {self.force_limit:.1f} N"
                else:
                    message = (f"gripper width {gripper_width * 1e3:.1f} mm (grasped at {self.grasp_width * 1e3:.1f} mm)"
                               + ("" if hand_to_handle is None else f", hand-to-handle {hand_to_handle * 1e3:.1f} mm"))
                self._latched = GraspStatus(state, stamp, message)
                return self._latched
        return GraspStatus(GraspState.OK, stamp)


@dataclass(frozen=True)
class ForceSample:
    """One conditioned F/T reading (:class:`WrenchConditioner`).

    ``force_world`` (N): tared, spikes rejected, in the world frame; ``taring``: the bias
    is still being captured (hold the hand still); ``stale_s``: how long ago the sensor
    delivered its last new reading (s); ``event``: what the conditioner noticed on this
    sample (a bias step tared away), or ``None``.
    """

    force_world: np.ndarray
    taring: bool
    stale_s: float
    event: str | None = None
    tared_world: np.ndarray | None = None  # N, the newest sample tared, without the median (for a control law)
    rise: float = 0.0  # N, how much |F| of the newest sample (before the median) rose over the one before
    rise_before: float = 0.0  # N, how much the sample before rose over its own predecessor


class WrenchConditioner:
    """An F/T stream made fit for a force limit, fed at the control rate.

    * Silence: a reading whose stamp does not advance is stale; ``stale_s`` says for how
      long (a driver that stopped publishing, a dead sensor). The caller decides when
      that is too long (:attr:`silent_after`).
    * Tare: the mean of the first ``tare_samples`` readings, in the *sensor* frame, so
      that a sensor offset stays tared while the hand turns about the vertical (the
      gripper's weight does too: it lies along the turn's axis).
    * Spikes: the median of the last three samples per axis. A single-sample spike
      never reaches the output; the price is one sample (10 ms at 100 Hz) of delay. For
      limits and monitors: inside a control loop the median's lag, with the loop's own
      low-pass, made the door law's radial force ring (36 N instead of 5 N on a push
      door); laws take ``tared_world``, the same reading without it.
    * Bias steps: three flat samples, then two flat samples ``step_threshold`` N or more
      away from them, is taken for a jump of the sensor, not of the load: the difference
      is added to the bias and reported as an ``event``. Contact makes such jumps too,
      smaller: the pads' stick-slip on a lever bar while a door swings shows 8-12 N
      flat-to-flat jumps with the hand's motion smooth to 0.05 mm, so the hand's
      kinematics cannot tell them apart, and the threshold sits above them (25 N; 20-22 N
      jumps were seen near the end of an opening).
      A smaller sensor step stays in the reading, inside the force limit's margin.
      A load that changes by as much in one sample (a bar sliding out of the fingers, a
      leaf meeting a block) moves the hand: the arm gives under a load, and the hand's
      deflection from its commanded pose (``deflection``, where the caller has it) jumps with
      the force. Where the deflection's second difference at the jump is
      ``load_jerk`` m or more, the step is the load's: it stays in the reading (an event says
      so). Taring a real 45 N drop away once made the reading run 45 N above the load
      (grasp_slip episode 17, fault campaign seed 157: a stop at a "104 N" never felt).
      A sensor's step cannot move the hand on the sample it appears in: the law has not yet
      seen it.
    """

    silent_after = 0.05  # s without a new reading: five missed samples at 100 Hz

    def __init__(self, tare_samples: int = 10, step_threshold: float = 25.0, flat_tolerance: float = 3.0,
                 load_jerk: float = 2e-4):
        if tare_samples < 1:
            raise InvalidSpec("WrenchConditioner", "tare_samples", tare_samples, ">= 1")
        if not load_jerk > 0:
            raise InvalidSpec("WrenchConditioner", "load_jerk", load_jerk, "> 0 m")
        self.tare_samples = int(tare_samples)
        self.step_threshold, self.flat_tolerance = float(step_threshold), float(flat_tolerance)
        self.load_jerk = float(load_jerk)
        self._deflections: list[np.ndarray | None] = []  # the hand's deflection at each sample of _history
        self._sum = np.zeros(3)
        self._count = 0
        self._bias: np.ndarray | None = None  # _sum / _count, kept while neither changes
        self._history: list[np.ndarray] = []  # tared sensor-frame samples, newest last
        self._norms: list[float] = []  # their norms
        self._last_stamp: float | None = None
        self._stale_since: float | None = None
        self.steps_tared = 0

    @property
    def taring(self) -> bool:
        return self._count < self.tare_samples

    def update(self, force_sensor: np.ndarray, R_world_sensor: np.ndarray, stamp: float, t: float,
               deflection: np.ndarray | None = None) -> ForceSample:
        """One reading: the force in the sensor frame (3,), the sensor's orientation, the
        reading's stamp and the time now (s); optionally the hand's deflection from its
        commanded pose when it was taken (m, (3,), any fixed frame). Called at 100 Hz: small
        arrays, no np.median."""
        f = np.asarray(force_sensor, dtype=float).reshape(3)
        if self._last_stamp is not None and stamp <= self._last_stamp:
            stale = t - self._last_stamp
        else:
            stale, self._last_stamp = 0.0, float(stamp)
        event, stepped = None, False
        if self.taring:
            self._sum += f
            self._count += 1
            self._bias = None
        bias = self._bias
        if bias is None:
            bias = self._bias = self._sum / self._count
        tared = f - bias
        h = self._history
        if stale == 0.0:  # only new readings enter the history (and their norms)
            h.append(tared)
            self._norms.append(_norm(tared))
            self._deflections.append(deflection)
            if len(h) > 5:
                del h[0], self._norms[0], self._deflections[0]
        n = self._norms
        # A step: the jump is between the third and the fourth of the last five samples.
        if not self.taring and len(h) == 5 and _norm(h[3] - h[2]) >= 0.8 * self.step_threshold:
            before, after = _median3(h[0], h[1], h[2]), 0.5 * (h[3] + h[4])
            jump = after - before
            flat = all(_norm(x - before) <= self.flat_tolerance for x in h[:3]) and \
                _norm(h[4] - h[3]) <= 2 * self.flat_tolerance
            moved = self._hand_jerk()
            if flat and _norm(jump) >= self.step_threshold and moved is not None and moved >= self.load_jerk:
                event = (f"F/T reading jumped by {_norm(jump):.1f} N in one sample, and the hand's deflection with "
                         f"it ({moved * 1e3:.2f} mm): a change of the load, kept")
            elif flat and _norm(jump) >= self.step_threshold:
                self._sum += jump * self._count
                bias = self._bias = self._sum / self._count
                self._history = h = [x - jump for x in h[3:]]
                self._norms = n = [_norm(x) for x in h]
                self._deflections = self._deflections[3:]
                self.steps_tared += 1
                stepped = True
                event = (f"F/T reading jumped by {_norm(jump):.1f} N in one sample, flat before and after: "
                         f"a bias step, tared away")
        force = _median3(h[-3], h[-2], h[-1]) if len(h) >= 3 else (h[-1] if h else tared)
        rise = n[-1] - n[-2] if len(n) >= 2 else 0.0
        before = n[-2] - n[-3] if len(n) >= 3 else 0.0
        R = np.asarray(R_world_sensor)
        tared_now = f - bias if stepped else tared  # a tared step moved the bias
        return ForceSample(R @ force, self.taring, float(stale), event, R @ tared_now, rise, before)

    def _hand_jerk(self) -> float | None:
        """The second difference (m) of the hand's deflection at the sample the jump came in
        (the fourth of the last five), or None where the caller gave no deflection."""
        d = self._deflections
        if len(d) < 5 or d[1] is None or d[2] is None or d[3] is None:
            return None
        return _norm(d[3] - 2.0 * d[2] + d[1])


def _norm(v: np.ndarray) -> float:
    return math.sqrt(float(v @ v))


def _median3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Per-axis median of three vectors."""
    return np.maximum(np.minimum(a, b), np.minimum(np.maximum(a, b), c))


def force_governor(force: float, limit: float, margin: float = 0.3) -> float:
    """Speed scale in [0, 1] for a motion against a force limit: 1 below
    ``(1 - margin) * limit``, falling linearly to 0 at the limit.

    A position-controlled arm pushing into something stiff builds force at its speed
    times the stiffness (600 N/s at 0.03 m/s into a latched door); a limit checked
    after the fact overshoots by that rate times the detection delay. Scaling the speed
    by the remaining margin makes the force approach the limit instead of crossing it."""
    if not limit > 0:
        raise InvalidSpec("force_governor", "limit", limit, "> 0 N")
    return float(min(1.0, max(0.0, (limit - force) / (margin * limit))))
