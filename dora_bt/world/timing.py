"""What the simulation's parts cost on this machine (``dora-bt bench sim`` prints it).

Lives in ``world/`` because it times MuJoCo and mink directly: ms per mj_step, per IK
solve (arm only and whole body), per 640x480 RGB and depth render, per depth-noise pass
and per noisy RGB-D frame, and the real-time factor of physics (400 Hz) + arm IK (100 Hz)
tracking a moving hand target without rendering.

:class:`Breakdown` splits one mission's wall time into parts (``dora-bt bench sim``):
the world charges physics (mj_step) to it when ``World.timing`` is set, the tick loop
charges the tree and the post-tick handlers, and :func:`instrument` wraps the rest
(IK, rendering, perception) for the one world it benchmarks. Nothing is timed unless a
benchmark asks.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from .scenes import build_scene
from .sim import World, _noisy_depth


class Breakdown:
    """Exclusive wall time per part (s): a part's time excludes the parts that ran inside
    it (rendering inside perception is rendering), so the parts add up to the time spent
    inside any of them; ``wall_s`` is the tick loop's whole time, the rest is "other"."""

    def __init__(self, split: bool = True):
        self.split = split  # False: the loop's wall and CPU time only, no part wrapped
        self.seconds: dict[str, float] = {}
        self.wall_s = 0.0
        self.cpu_s = 0.0  # the process's CPU time over the loop, all threads
        self.main_thread_cpu_s = 0.0  # the loop's own thread's share of it
        self._stack: list[list] = []  # [name, start, time charged to parts inside]

    def begin(self, name: str) -> None:
        self._stack.append([name, time.perf_counter(), 0.0])

    def end(self) -> None:
        name, t0, inner = self._stack.pop()
        elapsed = time.perf_counter() - t0
        self.seconds[name] = self.seconds.get(name, 0.0) + elapsed - inner
        if self._stack:
            self._stack[-1][2] += elapsed

    def charge(self, name: str, seconds: float) -> None:
        """``seconds`` measured directly, inside whatever part is open."""
        self.seconds[name] = self.seconds.get(name, 0.0) + seconds
        if self._stack:
            self._stack[-1][2] += seconds

    def wrap(self, name: str, fn):
        """``fn``, with its calls charged to ``name``."""

        def timed(*args, **kwargs):
            self.begin(name)
            try:
                return fn(*args, **kwargs)
            finally:
                self.end()

        timed.__wrapped__ = fn
        return timed

    def start(self) -> None:
        self._wall0, self._cpu0, self._thread0 = time.perf_counter(), time.process_time(), time.thread_time()

    def stop(self) -> None:
        self.stopped_at = time.perf_counter()
        self.wall_s += self.stopped_at - self._wall0
        self.cpu_s += time.process_time() - self._cpu0
        self.main_thread_cpu_s += time.thread_time() - self._thread0

    def parts(self, order=()) -> dict[str, float]:
        """Seconds per part in ``order`` (then the others), and "other": the wall time no
        part took (the loop itself, scoring handlers, the base servo's set-points)."""
        out = {name: self.seconds.get(name, 0.0) for name in order}
        out.update({k: v for k, v in self.seconds.items() if k not in out})
        out["other"] = self.wall_s - sum(out.values())
        return out


def instrument(world: World, timing: Breakdown):
    """Charge ``world``'s parts to ``timing`` (physics by ``World.step`` itself): IK solves
    ("ik"), the hand controllers that skills run at the control rate ("hand_controller":
    the adaptive opening law, its F/T conditioning), the rest of the control step
    ("control": set-points, sensor reads), the camera's renders ("rendering") and the
    rest of an RGB-D frame ("perception": depth noise). Returns a function that takes
    the wrappers off again."""
    world.timing = timing
    world.ik.solve = timing.wrap("ik", world.ik.solve)
    world._control = timing.wrap("control", world._control)
    world.render_camera = timing.wrap("rendering", world.render_camera)
    world.robot.rgbd = timing.wrap("perception", world.robot.rgbd)
    run_hand_controller = world.run_hand_controller

    def run_timed_hand_controller(controller):
        if controller is not None and "update" not in vars(controller):
            controller.update = timing.wrap("hand_controller", controller.update)
        return run_hand_controller(controller)

    world.run_hand_controller = run_timed_hand_controller

    def undo():
        world.timing = None
        for owner, name in ((world.ik, "solve"), (world, "_control"), (world, "render_camera"), (world.robot, "rgbd"),
                            (world, "run_hand_controller")):
            vars(owner).pop(name, None)

    return undo


def physics_ik_realtime_factor(world: World | None = None, sim_s: float = 5.0, cpu: bool = False,
                               stock_ik: bool = False):
    """Simulated s per wall s of physics (400 Hz) + arm IK (100 Hz) alone: the hand tracks
    a target moving on a 10 cm circle, commanded every 50 ms, nothing rendered. With
    ``cpu``, ``(that, simulated s per CPU s of this thread)``; with ``stock_ik``, the IK
    solved as :func:`mink.solve_ik` solves it (:meth:`ArmIK.solve_mink`: the same
    velocities, the cost before dora-bt posed the QP itself)."""
    own = world is None
    world = World(build_scene("workshop")) if own else world
    if stock_ik:
        world.ik.solve = world.ik.solve_mink
    try:
        return _physics_ik(world, sim_s, cpu)
    finally:
        vars(world.ik).pop("solve", None)
        if own:
            world.close()


def _physics_ik(world: World, sim_s: float, cpu: bool):
    world.reset()
    T0 = world.robot.hand_pose()
    t0, c0 = time.perf_counter(), time.thread_time()
    for k in range(int(sim_s / 0.05)):
        T = T0.copy()
        T[:3, 3] += 0.1 * np.array([np.sin(0.05 * k), 0.0, np.cos(0.05 * k) - 1])
        world.robot.command_hand(T)
        world.step(0.05)
    wall, thread = time.perf_counter() - t0, time.thread_time() - c0
    return (sim_s / wall, sim_s / thread) if cpu else sim_s / wall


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
    figures["physics_ik_100hz_realtime_factor"] = physics_ik_realtime_factor(world)
    world.close()
    return figures
