"""How the simulated world makes the faults of :mod:`dora_bt.world.faults` happen.

:class:`FaultInjector` sits between the physics and the robot's view of it. It changes
what the sensors report (black frames, dropped depth, a biased, spiking or frozen F/T
sensor, drifting odometry) and what the physics does (a latch that never releases, a
lever spring too stiff, a slippery bar, a person pushing the door, an obstacle that
appears). It never tells a behaviour anything: the robot notices a fault or it does not.

Each fault draws its randomness (spike times, dropped pixels) from its own generator,
seeded from the world's seed, so that adding a fault does not change the sensor noise
of an episode. Odometry drift makes the robot's world frame (its odometry frame) part
from the simulator's: every pose the robot reads and every pose it commands goes
through :meth:`FaultInjector.odom_to_true`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import InvalidSpec
from ..interface import Wrench
from . import faults as F
from .door import lever_springref
from .robot import FINGER_JOINTS

OBSTACLE_BODY = "fault_obstacle"  # the path_obstacle's box, a mocap body parked under the floor
BLOCKER_BODY = "fault_blocker"  # the blocked_door's box, behind the leaf
PARKED = (0.0, 0.0, -10.0)


@dataclass
class InjectorState:
    """What the injector remembers during an episode (checkpointed with the world)."""

    slip_since: float | None = None  # grasp_slip: when the bar's friction dropped
    slip_over: bool = False
    push_since: float | None = None  # door_pushback: when the pulse began
    push_over: bool = False
    push_torque: float = 0.0  # N m the person applies now (on top of anything else)
    obstacle_placed: bool = False
    frozen: Wrench | None = None  # ft_dead: the reading the sensor froze at
    odom: np.ndarray | None = None  # wheel_slip: (x, y, yaw) the odometry reports
    last_true: np.ndarray | None = None  # wheel_slip: the true base pose at the last update


class FaultInjector:
    """The faults of one world. ``world`` is a :class:`dora_bt.world.sim.World`."""

    def __init__(self, world, faults: tuple, seed: int = 0):
        self.world = world
        self.faults = tuple(faults)
        self._by_name = {f.name: f for f in self.faults}
        if len(self._by_name) != len(self.faults):
            raise InvalidSpec("--fault", "name", ",".join(f.name for f in self.faults), "each fault at most once")
        m = world.model
        door = world.scene.doors[0]
        self._hinge_qpos = m.jnt_qposadr[m.joint(door.hinge_joint).id]
        self._hinge_dof = m.jnt_dofadr[m.joint(door.hinge_joint).id]
        self._closing_sign = -1.0  # hinge angles grow as the door opens
        # MuJoCo takes the larger friction of two geoms in contact: the bar's and the pads' drop together.
        self._bars = [m.geom(f"{door.prefix}bar_{face}").id for face in ("f", "b")] + [
            m.geom(f"{finger}_pad").id for finger in FINGER_JOINTS]
        self._bar_friction = m.geom_friction[self._bars].copy()
        stiff = self.get(F.StiffLever)
        if stiff is not None:
            lever = m.joint(door.lever_joint)
            m.jnt_stiffness[lever.id] = stiff.stiffness
            # the spring's wind-up carries the lever's weight as the stiffer spring's does
            m.qpos_spring[lever.qposadr[0]] = lever_springref(stiff.stiffness, door.spec.handle_length,
                                                             -float(m.opt.gravity[2]))
        self._obstacle = m.body(OBSTACLE_BODY).mocapid[0] if self.get(F.PathObstacle) else None
        rng = np.random.default_rng([int(seed), 0xFA17])
        self._rng = rng
        spikes = self.get(F.FtSpikes)
        self._spikes = np.zeros(0)
        self._spike_dirs = np.zeros((0, 3))
        if spikes is not None and spikes.rate > 0:
            n = rng.poisson(spikes.rate * 600.0)
            times = np.sort(spikes.start + rng.uniform(0.0, 600.0, n))
            # Single-sample spikes: isolated, at least three 100 Hz samples apart.
            keep = np.concatenate([[True], np.diff(times) >= 0.03]) if n else np.zeros(0, bool)
            self._spikes = times[keep]
            n = len(self._spikes)
            dirs = rng.normal(size=(n, 3))
            self._spike_dirs = dirs / np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-9)
        self.state = InjectorState()

    def get(self, cls):
        return self._by_name.get(cls.name)

    @property
    def active(self) -> bool:
        return bool(self.faults)

    # -- episode -------------------------------------------------------------------
    def reset(self) -> None:
        self.state = InjectorState()
        if self.get(F.WheelSlip) is not None:
            pose = self.world.true_base_pose()
            self.state.odom, self.state.last_true = pose.copy(), pose.copy()
        self._apply_model()

    def save(self) -> InjectorState:
        return copy.deepcopy(self.state)

    def restore(self, state: InjectorState) -> None:
        self.state = copy.deepcopy(state)
        self._apply_model()

    def _apply_model(self) -> None:
        """Model fields that follow the state (the bar's friction)."""
        m = self.world.model
        slip = self.get(F.GraspSlip)
        low = slip is not None and self.state.slip_since is not None and not self.state.slip_over
        m.geom_friction[self._bars] = self._bar_friction
        if low:
            m.geom_friction[self._bars, 0] = slip.friction
        if self._obstacle is not None and not self.state.obstacle_placed:
            self.world.data.mocap_pos[self._obstacle] = PARKED

    # -- physics, every control step (100 Hz) --------------------------------------------
    @property
    def locked(self) -> bool:
        """locked_door: the latch does not release, whatever the lever does."""
        return F.LockedDoor.name in self._by_name

    def on_control(self) -> None:
        if not self.faults:
            return
        w, st = self.world, self.state
        t = w.time
        angle = math.degrees(w.data.qpos[self._hinge_qpos])
        slip = self.get(F.GraspSlip)
        if slip is not None and not st.slip_over:
            if st.slip_since is None and angle >= slip.angle:
                st.slip_since = t
                self._apply_model()
            elif st.slip_since is not None and t - st.slip_since >= slip.duration:
                st.slip_over = True
                self._apply_model()
        push = self.get(F.DoorPushback)
        if push is not None and not st.push_over:
            if st.push_since is None and angle >= push.angle:
                st.push_since = t
            if st.push_since is not None:
                # A person's push builds up and fades: sin^2 over the pulse, peak ``torque``.
                phase = (t - st.push_since) / max(push.duration, 1e-9)
                on = phase < 1.0
                torque = self._closing_sign * (push.torque * math.sin(math.pi * phase) ** 2 if on else 0.0)
                # Added to whatever else pushes on the hinge (the injector's own share only).
                w.data.qfrc_applied[self._hinge_dof] += torque - st.push_torque
                st.push_torque = torque
                st.push_over = not on
        obstacle = self.get(F.PathObstacle)
        if obstacle is not None and not st.obstacle_placed and t >= obstacle.at:
            x, y, yaw = w.true_base_pose()
            w.data.mocap_pos[self._obstacle] = (x + obstacle.distance * math.cos(yaw),
                                                y + obstacle.distance * math.sin(yaw), 0.4)
            w.data.mocap_quat[self._obstacle] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
            st.obstacle_placed = True
        if self.get(F.WheelSlip) is not None:
            self._integrate_odometry()

    # -- odometry -----------------------------------------------------------------------
    def _integrate_odometry(self) -> None:
        """Dead reckoning with slipping wheels: each step's true motion, in the base frame,
        over-reported by ``drift`` along the heading, plus ``yaw_drift`` rad per m driven."""
        slip = self.get(F.WheelSlip)
        st = self.state
        now = self.world.true_base_pose()
        x0, y0, a0 = st.last_true
        c, s = math.cos(a0), math.sin(a0)
        dx, dy = now[0] - x0, now[1] - y0
        forward, lateral = c * dx + s * dy, -s * dx + c * dy
        turn = _wrap(now[2] - a0)
        forward *= 1.0 + slip.drift
        turn += slip.yaw_drift * abs(forward)
        ox, oy, oa = st.odom
        co, so = math.cos(oa), math.sin(oa)
        st.odom = np.array([ox + co * forward - so * lateral, oy + so * forward + co * lateral, _wrap(oa + turn)])
        st.last_true = now

    def odom_to_true(self) -> np.ndarray | None:
        """4x4 transform from the robot's odometry frame to the simulator's world (None:
        they agree, no wheel slip)."""
        if self.state.odom is None:
            return None
        self._integrate_odometry()  # up to this instant
        return _planar(self.state.last_true) @ np.linalg.inv(_planar(self.state.odom))

    # -- sensors -------------------------------------------------------------------------
    def frame(self, rgb: np.ndarray, depth: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        blackout = self.get(F.CameraBlackout)
        if blackout is not None and blackout.start <= t < blackout.start + blackout.duration:
            return np.zeros_like(rgb), np.zeros_like(depth)
        dropout = self.get(F.DepthDropout)
        if dropout is not None and dropout.rate > 0:
            depth = depth.copy()
            depth[self._rng.random(depth.shape) < dropout.rate] = 0.0
        return rgb, depth

    def wrench(self, reading: Wrench) -> Wrench:
        t = reading.stamp
        dead = self.get(F.FtDead)
        if dead is not None and t >= dead.at:
            if self.state.frozen is None:
                self.state.frozen = reading
            return self.state.frozen
        force = reading.force
        step = self.get(F.FtBiasStep)
        if step is not None and t >= step.at:
            force = force + np.array([0.0, 0.0, step.force])  # along the sensor's own z
        spikes = self.get(F.FtSpikes)
        if spikes is not None and len(self._spikes):
            k = int(np.searchsorted(self._spikes, t - 0.005))
            if k < len(self._spikes) and self._spikes[k] < t + 0.005:  # one 100 Hz sample wide
                force = force + spikes.magnitude * self._spike_dirs[k]
        if force is reading.force:
            return reading
        return Wrench(force=force, torque=reading.torque, R_world_sensor=reading.R_world_sensor, stamp=reading.stamp)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _planar(pose) -> np.ndarray:
    x, y, yaw = pose
    T = np.eye(4)
    T[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    T[:2, 3] = (x, y)
    return T


def add_fault_bodies(mj: "mujoco.MjSpec", faults: tuple, door_spec, door_pos, door_yaw: float, unmapped: int,
                     affinity: int) -> None:
    """Bodies that faults need, added to a scene being built: the box a path_obstacle
    moves into the robot's way (a mocap body, parked under the floor until then) and the
    box behind the leaf that stops a blocked door at its angle. Both collide with the
    robot and the leaf (``unmapped``/``affinity`` collision bits) and are not on the
    robot's map (their contype is not STATIC)."""
    names = {f.name: f for f in faults}
    if F.PathObstacle.name in names:
        body = mj.worldbody.add_body(name=OBSTACLE_BODY, pos=list(PARKED), mocap=True)
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.25, 0.4], rgba=[0.85, 0.45, 0.1, 1.0],
                      contype=unmapped, conaffinity=affinity)
    blocked = names.get(F.BlockedDoor.name)
    if blocked is not None:
        from .door import WALL_THICKNESS

        hs = door_spec.hinge_sign
        a = math.radians(blocked.angle)
        u = np.array([-hs * math.cos(a), math.sin(a)])  # along the leaf from the hinge (door frame)
        n = np.array([hs * math.sin(a), math.cos(a)])  # the leaf's opening-side normal
        half = np.array([0.06, 0.06, 0.3])  # a 12 cm block, 60 cm high, on the floor
        hinge = np.array([hs * door_spec.width / 2, WALL_THICKNESS / 2])
        # The contact sits 30 % of the way along the leaf (out of the way of a robot at the
        # latch side of a pull door), 1 cm past the opening face.
        centre_d = hinge + 0.3 * door_spec.width * u + (half[0] + 0.01) * n
        c, s = math.cos(door_yaw), math.sin(door_yaw)
        centre = np.array([door_pos[0] + c * centre_d[0] - s * centre_d[1],
                           door_pos[1] + s * centre_d[0] + c * centre_d[1], half[2]])
        yaw = door_yaw + math.atan2(n[1], n[0])
        body = mj.worldbody.add_body(name=BLOCKER_BODY, pos=list(centre), quat=[math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
        # The block's contact stiffness as MuJoCo takes it, a time constant (priority: not
        # mixed with the leaf's): tau = sqrt(m / k) with m the leaf's mass seen at the
        # contact, I / r^2 = mass w^2 / 3 / (0.3 w)^2; critically damped.
        m_eff = door_spec.mass / 3.0 / 0.3**2
        tau = max(0.005, math.sqrt(m_eff / blocked.stiffness))
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), rgba=[0.25, 0.3, 0.7, 1.0],
                      contype=unmapped, conaffinity=affinity, priority=1, solref=[tau, 1.0])
