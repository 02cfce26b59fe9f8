"""What the simulation's parts cost on this machine (``dora-bt bench sim`` prints it).

Lives in ``world/`` because it times MuJoCo and mink directly: ms per mj_step, per IK
solve (arm only and whole body), per 640x480 RGB and depth render, per depth-noise pass
and per noisy RGB-D frame, and the real-time factor of physics (400 Hz) + arm IK (100 Hz)
tracking a moving hand target without rendering.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from .scenes import build_scene
from .sim import World, _noisy_depth


def _ms(fn, n: int) -> float:
    fn()  # warm-up (first render creates buffers, first solve caches)
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e3


def simulation_timings() -> dict[str, float]:
    """The figures above, keyed by name with their unit as suffix."""
    world = World(build_scene("workshop"))
    m, d = world.model, world.data
    figures = {"mj_step_ms": _ms(lambda: mujoco.mj_step(m, d), 2000)}
    world.reset()
    target = world.robot.hand_pose()
    target[:3, 3] += (0.1, 0.05, -0.1)
    q = world._q_for_ik()
    figures["ik_solve_ms"] = _ms(lambda: world.ik.solve(q, target, 0.01, False), 300)
    figures["ik_solve_whole_body_ms"] = _ms(lambda: world.ik.solve(q, target, 0.01, True), 300)
    r = world.renderer()

    def render():
        r.update_scene(d, camera=world._cam)
        r.render()

    figures["rgb_640x480_ms"] = _ms(render, 30)
    r.enable_depth_rendering()
    figures["depth_640x480_ms"] = _ms(render, 30)
    r.disable_depth_rendering()
    _, depth = world.render_camera()
    figures["depth_noise_ms"] = _ms(lambda: _noisy_depth(depth, world.noise, world.rng), 30)
    figures["rgbd_frame_ms"] = _ms(world.robot.rgbd, 20)
    world.reset()
    T0 = world.robot.hand_pose()
    sim_s = 5.0
    t0 = time.perf_counter()
    for k in range(int(sim_s / 0.05)):
        T = T0.copy()
        T[:3, 3] += 0.1 * np.array([np.sin(0.05 * k), 0.0, np.cos(0.05 * k) - 1])
        world.robot.command_hand(T)
        world.step(0.05)
    figures["physics_ik_100hz_realtime_factor"] = sim_s / (time.perf_counter() - t0)
    world.close()
    return figures
