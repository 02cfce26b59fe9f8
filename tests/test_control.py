"""Tests for dora_bt.control: the adaptive door-opening law against a rigid door model,
the force filters, the tare and the grasp monitor. Synthetic data, no simulator.

The door model (100 Hz): the hand is held on the true circle about the true hinge.
The arm is a spring of stiffness ``k`` pulling the hand towards the commanded
set-point ``p_cmd`` (integrated from ``v_ref``); the door balances it, so the force
the environment applies to the hand is ``-k (p_cmd - p)``. Its radial part is the
door's rigidity; its tangential part moves the door against viscous damping and a
closer. The sensor adds a bias and white noise; the hand position has encoder-sized
noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from dora_bt.control import (
    AdaptiveConfig,
    AdaptiveDoorController,
    ButterworthLowPass,
    ForceTare,
    GraspMonitor,
    GraspState,
)
from dora_bt.errors import InvalidSpec

DT = 0.01  # s
YAW0 = 0.3  # rad, hand yaw at the grasp
BIAS = np.array([5.0, -6.0, 3.0])  # N, sensor bias incl. the pressed lever's spring


@dataclass(frozen=True)
class DoorRun:
    angle_true: float  # rad, true door angle when the controller stopped
    angle_est: float  # rad, controller's estimate then
    peak_force: float  # N, max |horizontal force on the hand|
    median_f_radial: float  # N, true radial force (> 0 towards the hinge), after the ramp
    hinge_error_initial: float  # m
    hinge_error_final: float  # m
    yaw_error: float  # rad, hand yaw command vs the handle's true yaw at the end


def _ccw(v):
    return np.array([-v[1], v[0], 0.0])


def open_door(
    config: AdaptiveConfig = AdaptiveConfig(),
    *,
    offset: float = 0.0,
    push: bool = False,
    hinge_on_right: bool = False,
    radius: float = 0.8,
    k: float = 3000.0,
    damping: float = 60.0,
    f_closer: float = 5.0,
    dt: float = DT,
    t_max: float = 30.0,
    seed: int = 0,
) -> DoorRun:
    """Open a door in the plane y = 0 from a robot at y < 0 until the controller
    estimates 90 deg. ``offset``: hinge estimate error along the door, in radii,
    > 0 beyond the true hinge (estimated radius too large)."""
    rng = np.random.default_rng(seed)
    p_hinge = np.array([0.0, 0.0, 1.0])
    p_hand0 = p_hinge - (1.0 if hinge_on_right else -1.0) * np.array([radius, 0.0, 0.0])
    opening = np.array([0.0, 1.0 if push else -1.0, 0.0])
    p_hinge_est0 = p_hinge + offset * (p_hinge - p_hand0)
    ctrl = AdaptiveDoorController(config, p_hinge_est0, p_hand0, opening, hand_yaw_initial_world=YAW0)
    x0 = p_hand0 - p_hinge
    sense = np.sign(opening @ _ccw(x0))  # +1: the door turns counter-clockwise
    angle, p_cmd = 0.0, p_hand0.copy()
    forces, f_radial = [], []
    for i in range(int(t_max / dt)):
        c, s = np.cos(sense * angle), np.sin(sense * angle)
        p = p_hinge + np.array([c * x0[0] - s * x0[1], s * x0[0] + c * x0[1], 0.0])
        t_true = sense * _ccw((p - p_hinge) / radius)
        f_env = -k * (p_cmd - p) * np.array([1.0, 1.0, 0.0])
        out = ctrl.update(p + 2e-4 * rng.standard_normal(3), f_env + BIAS + rng.standard_normal(3), dt)
        forces.append(np.linalg.norm(f_env))
        if i * dt > 1.5 * config.ramp_time:
            f_radial.append(f_env @ (p_hinge - p) / radius)
        if out.door_angle_est >= np.pi / 2:
            break
        p_cmd = p_cmd + out.v_ref * dt
        # Implicit Euler on the tangential lag: the door moves when the arm's pull beats the closer.
        ds = dt * (-f_env @ t_true - f_closer) / (damping + k * dt)
        angle = max(0.0, angle + ds / radius)
    return DoorRun(
        angle_true=float(angle),
        angle_est=out.door_angle_est,
        peak_force=float(max(forces)),
        median_f_radial=float(np.median(f_radial)),
        hinge_error_initial=abs(offset) * radius,
        hinge_error_final=float(np.linalg.norm((out.p_hinge_est - p_hinge)[:2])),
        yaw_error=float(np.angle(np.exp(1j * (out.hand_yaw_world - YAW0 - sense * angle)))),
    )


def _assert_opened(run: DoorRun):
    assert np.degrees(run.angle_est) >= 90.0
    assert abs(np.degrees(run.angle_true) - 90.0) < 4.0, np.degrees(run.angle_true)
    assert run.peak_force <= 60.0
    assert abs(run.median_f_radial - AdaptiveConfig().f_radial_desired) <= 3.0


@pytest.mark.parametrize("push", [False, True], ids=["pull", "push"])
@pytest.mark.parametrize("hinge_on_right", [False, True], ids=["hinge-left", "hinge-right"])
def test_exact_hinge_opens_to_90_deg(push, hinge_on_right):
    run = open_door(push=push, hinge_on_right=hinge_on_right)
    print(f"exact hinge {push=} {hinge_on_right=}: hinge error {run.hinge_error_final * 1e3:.1f} mm,"
          f" true angle {np.degrees(run.angle_true):.1f} deg, peak {run.peak_force:.1f} N,"
          f" median F_r {run.median_f_radial:.2f} N, yaw error {np.degrees(run.yaw_error):.2f} deg")
    _assert_opened(run)
    assert run.hinge_error_final < 0.01
    assert abs(np.degrees(run.yaw_error)) < 1.0


@pytest.mark.parametrize(
    ("offset", "push", "hinge_on_right"),
    [(e, False, False) for e in (-0.3, -0.2, -0.1, 0.1, 0.2, 0.3)] + [(-0.3, True, True), (0.3, True, True)],
)
def test_hinge_offset_converges_and_door_opens(offset, push, hinge_on_right):
    run = open_door(offset=offset, push=push, hinge_on_right=hinge_on_right)
    print(f"offset {offset:+.1f} R {push=} {hinge_on_right=}:"
          f" final/initial hinge error {run.hinge_error_final / run.hinge_error_initial:.2f},"
          f" true angle {np.degrees(run.angle_true):.1f} deg, peak {run.peak_force:.1f} N,"
          f" median F_r {run.median_f_radial:.2f} N")
    _assert_opened(run)
    assert run.hinge_error_final <= 0.5 * run.hinge_error_initial
    assert abs(np.degrees(run.yaw_error)) < 5.0


@pytest.mark.parametrize("offset", [-0.3, 0.3])
def test_force_term_alone_reduces_hinge_error(offset):
    """Eq. (10) with the sign derived in adaptive.py (the thesis's sign diverges)."""
    run = open_door(AdaptiveConfig(gamma=0.5, kinematic_update=False), offset=offset)
    ratio = run.hinge_error_final / run.hinge_error_initial
    print(f"force term only, offset {offset:+.1f} R: final/initial hinge error {ratio:.2f}")
    assert ratio < 0.9


def test_force_feedback_keeps_the_force_down():
    """Thesis 4.2: without feedback the arm fights the door along the radius. At a 50 %
    offset: the chord term's quicker estimate (prior 0.005 m, chords 0.015 m) takes the
    no-feedback peak at 30 % from 53 N to 34 N, 2.4x the feedback's 14 N."""
    with_fb = open_door(offset=0.5)
    without = open_door(AdaptiveConfig(force_feedback=False), offset=0.5)
    print(f"peak force with feedback {with_fb.peak_force:.1f} N, without {without.peak_force:.1f} N")
    assert without.peak_force > 3.0 * with_fb.peak_force
    # The hinge estimate is still adapted without feedback (thesis 4.2.1).
    assert without.hinge_error_final < 0.9 * without.hinge_error_initial


def test_table2_gains_are_unstable_on_a_stiff_arm():
    """alpha 0.05 at dt 0.1 s: alpha k dt = 15 at 3000 N/m, far beyond the loop's limit of 2."""
    table2 = AdaptiveConfig(alpha=0.05, beta=0.1, gamma=0.5, v_desired=0.5, kinematic_update=False,
                            feedback_clip=10.0, filter_cutoff_hz=2.0)
    assert open_door(table2, dt=0.1, t_max=5.0).peak_force > 500.0


def _settled(ctrl: AdaptiveDoorController, force_world, p_hand, n=100):
    for _ in range(ctrl.config.tare_samples):
        ctrl.update(p_hand, np.zeros(3), DT)
    for _ in range(n):
        out = ctrl.update(p_hand, force_world, DT)
    return out


def test_sign_convention_of_radial_force_and_feedback():
    p_hinge, p_hand = np.array([0.0, 0.0, 1.0]), np.array([0.8, 0.0, 1.0])
    # gamma 0: the hand is held still here, so eq. (10) must not walk the estimate.
    ctrl = AdaptiveDoorController(AdaptiveConfig(gamma=0.0), p_hinge, p_hand, np.array([0.0, -1.0, 0.0]))
    # The door pushes the hand away from the hinge (+x) with 10 N: F_r = -10 N.
    out = _settled(ctrl, np.array([10.0, 0.0, 4.0]), p_hand)
    np.testing.assert_allclose(out.r_hat, [-1.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(out.f_radial, -10.0, atol=0.05)
    np.testing.assert_allclose(out.f_radial_error, -12.0, atol=0.05)
    # ... so the feedback backs the hand off, away from the hinge, and the opening
    # tangent points towards the robot (-y) as asked.
    assert out.v_ref @ out.r_hat < 0.0
    np.testing.assert_allclose(out.tangent, [0.0, -1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(out.v_ref_no_feedback @ out.r_hat, 0.0, atol=1e-12)


def test_taring_holds_the_hand_still_and_removes_the_bias():
    p_hinge, p_hand = np.array([0.0, 0.0, 1.0]), np.array([0.8, 0.0, 1.0])
    ctrl = AdaptiveDoorController(AdaptiveConfig(), p_hinge, p_hand, np.array([0.0, -1.0, 0.0]))
    outs = [ctrl.update(p_hand, BIAS, DT) for _ in range(ctrl.config.tare_samples)]
    assert all(o.taring for o in outs)
    np.testing.assert_allclose([o.v_ref for o in outs], 0.0)
    out = ctrl.update(p_hand, BIAS, DT)
    assert not out.taring
    np.testing.assert_allclose(out.f_radial, 0.0, atol=1e-9)


def test_rejects_bad_arguments():
    with pytest.raises(InvalidSpec):
        AdaptiveConfig(alpha=0.0)
    with pytest.raises(InvalidSpec):
        AdaptiveConfig(tare_samples=0)
    # An opening direction along the door (the radius) says nothing about which way round.
    with pytest.raises(InvalidSpec):
        AdaptiveDoorController(AdaptiveConfig(), np.zeros(3), np.array([0.8, 0.0, 0.0]), np.array([1.0, 0.1, 0.0]))


def test_butterworth_attenuates_noise_and_has_its_cutoff_at_minus_3_db():
    rng = np.random.default_rng(1)
    lp = ButterworthLowPass(cutoff_hz=5.0)
    noise = rng.standard_normal((10000, 3))
    filtered = np.array([lp.update(x, DT) for x in noise])
    # Noise-equivalent bandwidth of a 2nd-order Butterworth is 1.11 f_c: std ratio sqrt(1.11 * 5 / 50).
    ratio = filtered[1000:].std(axis=0) / noise.std(axis=0)
    print(f"Butterworth 5 Hz @ 100 Hz: noise std ratio {ratio}")
    np.testing.assert_allclose(ratio, np.sqrt(1.11 * 5.0 / 50.0), rtol=0.1)
    t = np.arange(3000) * DT
    lp = ButterworthLowPass(cutoff_hz=5.0)
    y = np.array([lp.update(np.sin(2 * np.pi * 5.0 * ti), DT) for ti in t])
    np.testing.assert_allclose(np.abs(y[1000:]).max(), np.sqrt(0.5), rtol=0.01)


def test_butterworth_starts_at_steady_state():
    lp = ButterworthLowPass(cutoff_hz=5.0)
    np.testing.assert_allclose([lp.update(np.array([3.0, -2.0]), DT) for _ in range(5)], [[3.0, -2.0]] * 5)
    with pytest.raises(InvalidSpec):
        ButterworthLowPass(cutoff_hz=60.0).update(np.zeros(3), DT)  # above Nyquist


def test_tare_captures_the_mean_of_its_window():
    rng = np.random.default_rng(2)
    tare = ForceTare(n_samples=20)
    for _ in range(20):
        tare.update(BIAS + rng.standard_normal(3))
    assert tare.done
    np.testing.assert_allclose(tare.bias, BIAS, atol=3.0 / np.sqrt(20))
    np.testing.assert_allclose(tare.update(BIAS + np.array([0.0, 4.0, 0.0])), [0.0, 4.0, 0.0], atol=3.0 / np.sqrt(20))


def test_grasp_monitor_force_limit_ignores_a_spike_and_latches():
    monitor = GraspMonitor(grasp_width=0.02, force_limit=50.0)
    assert monitor.update(0.00, np.array([0.0, 70.0, 0.0]), 0.02).ok  # one sample: noise
    assert monitor.update(0.01, np.array([0.0, 10.0, 0.0]), 0.02).ok
    states = [monitor.update(0.02 + i * DT, np.array([0.0, 55.0, 0.0]), 0.02) for i in range(20)]
    first = next(s for s in states if not s.ok)
    assert first.state is GraspState.FORCE_LIMIT and first.stamp - 0.02 <= 0.2
    assert monitor.update(1.0, np.zeros(3), 0.02).state is GraspState.FORCE_LIMIT


@pytest.mark.parametrize(("width", "hand_to_handle"), [(0.005, None), (0.02, 0.05)], ids=["fingers-collapse", "slip"])
def test_grasp_monitor_reports_a_lost_grasp_within_0_2_s(width, hand_to_handle):
    monitor = GraspMonitor(grasp_width=0.02)
    assert monitor.update(0.0, np.zeros(3), 0.02, 0.0).ok
    stamps = np.arange(1, 30) * DT
    first = next(s for s in (monitor.update(t, np.zeros(3), width, hand_to_handle) for t in stamps) if not s.ok)
    assert first.state is GraspState.LOST_GRASP
    assert first.stamp - stamps[0] <= 0.2


@pytest.mark.parametrize("grasp_width", [0.0029, -0.0003], ids=["closing", "closed"])
def test_grasp_monitor_takes_a_grasp_handed_over_empty_for_lost(grasp_width):
    # A bar that slipped out just before the monitor starts hands it fingers at 3 mm or at a
    # hair below 0: 4 mm "below the grasp" never comes; below min_width the grip holds nothing.
    monitor = GraspMonitor(grasp_width=grasp_width, width_drop=0.004, min_width=0.006)
    states = [monitor.update(i * DT, np.zeros(3), grasp_width) for i in range(20)]
    assert not states[-1].ok and states[-1].state is GraspState.LOST_GRASP
    assert GraspMonitor(grasp_width=grasp_width, width_drop=0.004).update(0.0, np.zeros(3), grasp_width).ok


def _conditioned(steps, *, with_deflection: bool):
    """A wrist held still (identity orientation) under a 30 N load; at sample 20 either the
    sensor's reading steps by 40 N (``"sensor"``) or the load drops by 40 N (``"load"``, a bar
    sliding out of the fingers). The arm is a 30 N/mm spring: its deflection is the load / k."""
    from dora_bt.control import WrenchConditioner

    k = 30e3  # N/m
    cond = WrenchConditioner(tare_samples=10)
    rng = np.random.default_rng(4)
    out = []
    for i in range(40):
        load = np.array([0.0, 0.0, 30.0 if (steps != "load" or i < 20) else -10.0])
        reading = load + (np.array([0.0, 0.0, -40.0]) if steps == "sensor" and i >= 20 else 0.0)
        noise = rng.normal(0.0, 0.3, 3)
        deflection = load / k + rng.normal(0.0, 2e-6, 3) if with_deflection else None
        out.append(cond.update(reading + noise, np.eye(3), stamp=i * DT, t=i * DT, deflection=deflection))
    return cond, out


def test_a_step_of_the_load_moves_the_hand_and_is_kept_a_step_of_the_sensor_is_tared():
    # the sensor's step: the hand did not move, so the step is the sensor's and is tared away
    cond, out = _conditioned("sensor", with_deflection=True)
    assert cond.steps_tared == 1
    assert abs(out[-1].force_world[2]) < 3.0  # the 30 N load tared at the start, the step too
    # the load's step: the hand sprang back with it, so it stays in the reading
    cond, out = _conditioned("load", with_deflection=True)
    assert cond.steps_tared == 0
    assert out[-1].force_world[2] == pytest.approx(-40.0, abs=2.0)
    assert any(s.event and "a change of the load, kept" in s.event for s in out)
    # without the hand's deflection the two cannot be told apart: the load's step is tared too
    cond, out = _conditioned("load", with_deflection=False)
    assert cond.steps_tared == 1
    with pytest.raises(InvalidSpec):
        from dora_bt.control import WrenchConditioner

        WrenchConditioner(load_jerk=0.0)
