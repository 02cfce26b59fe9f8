"""The simulated world: physics, the robot's sensors and servos, and scoring truth.

:class:`World` owns the MuJoCo model and data. It hands out two views, deliberately
separate:

* ``world.robot`` (:class:`SimRobot`), the :class:`dora_bt.interface.Robot` that
  behaviours, perception and control get: camera frames, wrench, encoders, odometry,
  the static map, and motion commands. Nothing in it reveals where a door is.
* ``world.truth`` (:class:`GroundTruth`), for scoring and benchmarks only: the true
  door, handle and hinge poses, door angle and latch state.

Time: physics at 400 Hz (``timestep`` 2.5 ms); the arm's IK and any hand controller at
``control_rate`` (100 Hz); the base's velocity servo every physics step.
"""

from __future__ import annotations

from dataclasses import dataclass

import copy
import dataclasses
import math
import time

import cv2
import mujoco
import numpy as np

from ..errors import DoraError, InvalidSpec, UnknownName
from ..interface import (
    BaseOdometry,
    CameraIntrinsics,
    HandController,
    JointState,
    LaserScan,
    OccupancyGrid,
    RGBDFrame,
    RobotDimensions,
    Wrench,
)
from .door import LID_BODY, LID_BOX, LID_GRASP, LID_HINGE, STATIC, WALL_THICKNESS
from .faults import FAULTS, WheelSlip
from .injection import FaultInjector, InjectorState
from .motion import ArmIK, BaseController
from .robot import (
    ARM_JOINTS,
    ARM_MOUNT,
    BASE_BODY,
    BASE_JOINTS,
    BASE_LENGTH,
    BASE_WIDTH,
    CAMERA,
    CAMERA_FY,
    CAMERA_HEIGHT,
    CAMERA_WIDTH,
    FINGER_JOINTS,
    FT_SITE,
    GRIPPER_FORCE,
    GRIPPER_STROKE,
    HAND_SITE,
)
from .scenes import Scene

# Arm posture for looking ahead: the hand 0.75 m ahead of the base centre at 1.2 m,
# pointing along the heading, fingers closing vertically, the wrist camera level
# (found once with this module's IK from a standard UR "up" posture).
HOME_Q = np.array([-0.6548, -2.0441, 1.5056, 0.5386, 0.9169, 3.1409])
MAX_HAND_SPEED = 0.25  # m/s, Cartesian set-point rate limit
MAX_HAND_TURN = 1.0  # rad/s
HOME_JOINT_SPEED = 0.8  # rad/s, joint-space moves to home
ARM_COLLISION_LINKS = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link")
_LATCH_ANGLE = np.deg2rad(0.5)  # rad, door angle under which the latch bolt re-engages


@dataclass(frozen=True)
class SensorNoise:
    """Sensor imperfections, on by default.

    Depth: Gaussian error with ``sigma = depth_k * z**2`` (RealSense-like; 0.01 /m gives
    4 cm = 2% at 2 m), pixels next to depth edges dropped (a jump between neighbours
    above ``edge_jump`` times the depth, at least 3 cm), nothing outside ``depth_range``.
    F/T: white noise of ``force_std`` N / ``torque_std`` N m plus a bias drawn once per
    episode, up to ``force_bias`` N and ``torque_bias`` N m per axis.
    """

    depth: bool = True
    depth_k: float = 0.01
    edge_jump: float = 0.02
    depth_range: tuple[float, float] = (0.2, 6.0)
    ft: bool = True
    force_std: float = 0.5
    torque_std: float = 0.03
    force_bias: float = 1.5
    torque_bias: float = 0.1

    @classmethod
    def off(cls) -> "SensorNoise":
        return cls(depth=False, ft=False)

    def with_overrides(self, overrides: dict[str, str]) -> "SensorNoise":
        """A copy with fields set from strings (``--noise depth_k=0.02 --noise ft=false``)."""
        kwargs = {}
        for f in dataclasses.fields(self):
            if f.name not in overrides:
                continue
            text = str(overrides[f.name])
            current = getattr(self, f.name)
            try:
                if isinstance(current, bool):
                    if text.lower() not in ("true", "false", "1", "0"):
                        raise ValueError
                    kwargs[f.name] = text.lower() in ("true", "1")
                elif isinstance(current, tuple):
                    kwargs[f.name] = tuple(float(v) for v in text.split(","))
                else:
                    kwargs[f.name] = float(text)
                    if kwargs[f.name] < 0:
                        raise ValueError
            except ValueError:
                raise InvalidSpec("SensorNoise", f.name, text, f"like {current!r} (>= 0)") from None
        unknown = set(overrides) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise UnknownName("sensor noise field", sorted(unknown)[0], [f.name for f in dataclasses.fields(self)])
        return dataclasses.replace(self, **kwargs)


IMPLEMENTED_FAULTS: set[str] = set(FAULTS)  # the faults World simulates (dora_bt.world.injection)


@dataclass(frozen=True)
class WorldState:
    """A checkpoint of a :class:`World` (see :meth:`World.save_state`)."""

    physics: np.ndarray
    controllers: dict
    ik: tuple
    rng: dict
    torque_rng: dict
    gripper_range: np.ndarray
    latch_angles: np.ndarray
    last_frame: object = None
    faults: InjectorState | None = None

    @property
    def time(self) -> float:
        return float(self.physics[0])  # mjSTATE_TIME comes first


class World:
    """Physics + sensors + servos of one scene. See the module docstring."""

    def __init__(self, scene: Scene, *, noise: SensorNoise = SensorNoise(), seed: int = 0, control_rate: float = 100.0,
                 faults: tuple = ()):
        self.scene = scene
        self.faults = tuple(faults)  # dora_bt.world.faults: what goes wrong in this world
        for fault in self.faults:
            if fault.name not in IMPLEMENTED_FAULTS:
                raise DoraError(f"fault {fault.name} is not simulated yet")
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        # The arm's joint-torque estimate's noise (SimRobot.arm_contact_torque) has a stream of
        # its own: a law that reads it leaves every other sensor's noise as it was.
        self.torque_rng = np.random.default_rng([seed, 1])
        self.control_dt = 1.0 / control_rate
        self._steps_per_control = max(1, round(self.control_dt / self.model.opt.timestep))
        m = self.model
        self._arm_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in ARM_JOINTS])
        self._arm_act = np.array([m.actuator(n).id for n in ARM_JOINTS])
        self._base_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in BASE_JOINTS])
        self._base_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in BASE_JOINTS])
        self._base_act = np.array([m.actuator(n).id for n in BASE_JOINTS])
        assert np.array_equal(self._base_act, self._base_act[0] + np.arange(3)), "base actuators must be contiguous"
        self._finger_qpos = m.jnt_qposadr[m.joint(FINGER_JOINTS[0]).id]
        self._gripper_act = m.actuator("gripper").id
        self._hand_site = m.site(HAND_SITE).id
        self._ft_site = m.site(FT_SITE).id
        self._body_boxes = None  # SimRobot.body_boxes: per part, (geom, corners in the geom frame)
        self._base_body = m.body(BASE_BODY).id
        self._cam = m.camera(CAMERA).id
        self._ft_force_adr = m.sensor_adr[m.sensor("ft_force").id]
        self._ft_torque_adr = m.sensor_adr[m.sensor("ft_torque").id]
        # Collision avoidance in whole-body IK: the arm's links that can swing into a
        # leaf (not the wrist's last link and gripper, which hold the handle) vs every leaf.
        links = {m.body(f"ur_{name}").id for name in ARM_COLLISION_LINKS}
        arm_geoms = [i for i in range(m.ngeom) if m.geom_bodyid[i] in links and m.geom_contype[i] != 0]
        door_geoms = [m.geom(f"{door.prefix}leaf").id for door in scene.doors]
        if scene.kitchen is not None:  # the cabinets' doors swing too (a stretched forearm met one at 90 deg)
            door_geoms += [m.geom(f.front_geom).id for f in scene.kitchen.fronts if f.spec.kind == "cabinet_door"]
        frame_geoms = [m.geom(n).id for door in scene.doors for n in door.static_boxes]
        self.ik = ArmIK(m, door_geoms=door_geoms, arm_geoms=arm_geoms, frame_geoms=frame_geoms)
        self._arm_dofs = np.array(self.ik.arm_dofs)  # an index array: a list is converted on every use
        self._arm_link_bodies = np.array([b for b in range(m.nbody) if m.body(b).name.startswith("ur_")])
        self._is_arm_link = np.zeros(m.nbody, dtype=bool)  # body id -> on the arm (a lookup, not np.isin)
        self._is_arm_link[self._arm_link_bodies] = True
        # Contiguous index sets as slices (a view, not a gather), where they are.
        self._arm_qpos_at = _as_slice(self._arm_qpos)
        self._arm_act_at = _as_slice(self._arm_act)
        self._base_dof_list = [int(i) for i in self._base_dof]
        # (equality id, lever qpos, hinge qpos, release angle) of each latched door.
        self._latches = [
            (
                m.equality(door.latch_equality).id,
                m.jnt_qposadr[m.joint(door.lever_joint).id],
                m.jnt_qposadr[m.joint(door.hinge_joint).id],
                door.spec.release_angle,
            )
            for door in scene.doors
            if door.spec.latch
        ]
        self._fk_data = mujoco.MjData(m)
        self.base = BaseController()
        self._renderer: mujoco.Renderer | None = None
        self.intrinsics = CameraIntrinsics(
            CAMERA_WIDTH, CAMERA_HEIGHT, CAMERA_FY, CAMERA_FY, CAMERA_WIDTH / 2 - 0.5, CAMERA_HEIGHT / 2 - 0.5
        )
        self.robot = SimRobot(self)
        self.truth = GroundTruth(self)
        self.injector = FaultInjector(self, self.faults, seed=seed)
        self.reset()

    # -- episode -----------------------------------------------------------------
    def reset(self, base_pose: tuple[float, float, float] | None = None) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.truth._cache = None
        x, y, yaw = base_pose if base_pose is not None else self.scene.start
        self.data.qpos[self._base_qpos] = (x, y, yaw)
        self.data.qpos[self._arm_qpos] = HOME_Q
        self.data.qpos[self._finger_qpos] = GRIPPER_STROKE / 2
        self.data.qpos[self.model.jnt_qposadr[self.model.joint(FINGER_JOINTS[1]).id]] = GRIPPER_STROKE / 2
        self.q_cmd = HOME_Q.copy()
        self.data.ctrl[self._arm_act] = HOME_Q
        self.data.ctrl[self._gripper_act] = GRIPPER_STROKE / 2
        self.base = BaseController()
        self.robot.last_frame = None
        self._mode = "hold"
        self._hand_goal: np.ndarray | None = None
        self._hand_setpoint: np.ndarray | None = None
        self._whole_body = False
        self._avoid = False  # command_hand's avoid_collisions
        self._controller: HandController | None = None
        self._joint_goal: np.ndarray | None = None
        self._ik_idle = False
        self._since_control = 0
        for door in self.scene.doors:
            eq = self.model.equality(door.latch_equality).id
            self.data.eq_active[eq] = door.spec.latch
            self.model.eq_data[eq, 0] = 0.0
        self.ik.set_posture(self._q_for_ik())
        self._ft_bias = np.zeros(6)
        if self.noise.ft:
            self._ft_bias = self.rng.uniform(-1, 1, 6) * np.repeat([self.noise.force_bias, self.noise.torque_bias], 3)
        initial = np.deg2rad(self.scene.door.spec.initial_angle)
        if initial > 0:  # a door ajar: its latch is out of the strike
            self.data.qpos[self.model.jnt_qposadr[self.model.joint(self.scene.door.hinge_joint).id]] = initial
            self.data.eq_active[self.model.equality(self.scene.door.latch_equality).id] = 0
        mujoco.mj_forward(self.model, self.data)
        self.injector.reset()

    @property
    def time(self) -> float:
        return float(self.data.time)

    def hand_pose_commanded_true(self) -> np.ndarray:
        """Forward kinematics of the commanded joints, in the simulator's world."""
        data = self._fk_data
        data.qpos[:] = self._q_for_ik()
        mujoco.mj_kinematics(self.model, data)
        return _pose(data.site_xpos[self._hand_site], data.site_xmat[self._hand_site])

    def true_base_pose(self) -> np.ndarray:
        """(x, y, yaw) of the base in the simulator's world (not the robot's odometry)."""
        return self.data.qpos[self._base_qpos].copy()

    # -- checkpoints ----------------------------------------------------------------
    _CONTROLLER_STATE = ("q_cmd", "base", "_mode", "_hand_goal", "_hand_setpoint", "_whole_body", "_controller",
                         "_joint_goal", "_ik_idle", "_since_control", "_ft_bias")

    def save_state(self) -> "WorldState":
        """The whole world at this instant: the physics (MuJoCo's ``mj_getState``, its full
        integration state), the robot's controllers, the IK's posture targets, the sensors'
        noise generator, and the model fields the robot and the world write (the gripper's
        force range, the angle each latch caught its leaf at)."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, physics, spec)
        keep = {id(self): self, id(self.robot): self.robot, id(self.model): self.model, id(self.data): self.data,
                id(self.truth): self.truth}  # a running hand controller points at the robot: share it, copy the rest
        controllers = copy.deepcopy({name: getattr(self, name) for name in self._CONTROLLER_STATE}, keep)
        return WorldState(
            physics=physics,
            controllers=controllers,
            ik=self.ik.state(),
            rng=copy.deepcopy(self.rng.bit_generator.state),
            torque_rng=copy.deepcopy(self.torque_rng.bit_generator.state),
            gripper_range=self.model.actuator_forcerange[self._gripper_act].copy(),
            last_frame=self.robot.last_frame,
            faults=self.injector.save(),
            latch_angles=self.model.eq_data[:, 0].copy(),
        )

    def restore_state(self, state: "WorldState") -> None:
        """Put the world back as :meth:`save_state` found it (a state of this world's model)."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        mujoco.mj_setState(self.model, self.data, state.physics, spec)
        keep = {id(self): self, id(self.robot): self.robot, id(self.model): self.model, id(self.data): self.data,
                id(self.truth): self.truth}
        for name, value in copy.deepcopy(state.controllers, keep).items():
            setattr(self, name, value)
        self.ik.set_state(state.ik)
        self.rng.bit_generator.state = copy.deepcopy(state.rng)
        self.torque_rng.bit_generator.state = copy.deepcopy(state.torque_rng)
        self.model.actuator_forcerange[self._gripper_act] = state.gripper_range
        self.model.eq_data[:, 0] = state.latch_angles
        self.robot.last_frame = state.last_frame
        self.truth._cache = None
        if state.faults is not None:
            self.injector.restore(state.faults)
        mujoco.mj_forward(self.model, self.data)

    # -- stepping ----------------------------------------------------------------
    timing = None  # a dora_bt.world.timing.Breakdown while a benchmark splits the wall time

    def step(self, dt: float) -> None:
        """Advance the simulation by ``dt`` s (rounded to whole physics steps)."""
        m, d = self.model, self.data
        h = m.opt.timestep
        base = self.base
        yaw_adr = int(self._base_qpos[2])
        a0 = int(self._base_act[0])  # the base's three actuators are contiguous (x, y, yaw)
        timing = self.timing if self.timing is not None and self.timing.split else None
        physics_s = 0.0
        ctrl, qpos = d.ctrl, d.qpos  # views of the data's buffers, fetched once
        mj_step, steps_per_control, faults = mujoco.mj_step, self._steps_per_control, self.faults
        for _ in range(max(1, round(dt / h))):
            if self._since_control == 0:
                self._control()
                self._update_latches()
                if faults:
                    self.injector.on_control()
            self._since_control = (self._since_control + 1) % steps_per_control
            # The velocity set-point follows the heading every physics step (no sideways
            # drift while turning); a base at rest with nothing commanded needs no update.
            if base.v or base.omega or base.v_cmd or base.omega_cmd:
                ctrl[a0], ctrl[a0 + 1], ctrl[a0 + 2] = base.update(qpos[yaw_adr], h)
            if timing is None:
                mj_step(m, d)
            else:
                t0 = time.perf_counter()
                mj_step(m, d)
                physics_s += time.perf_counter() - t0
        if timing is not None:
            timing.charge("physics", physics_s)

    def _q_for_ik(self) -> np.ndarray:
        q = self.data.qpos.copy()
        q[self._arm_qpos_at] = self.q_cmd
        return q

    def _control(self) -> None:
        dt = self.control_dt
        if self._mode == "joint":
            step = np.clip(self._joint_goal - self.q_cmd, -HOME_JOINT_SPEED * dt, HOME_JOINT_SPEED * dt)
            self.q_cmd = self.q_cmd + step
        elif self._mode == "hand":
            if self._controller is not None:
                was_whole_body = self._whole_body
                goal, self._whole_body = self._controller.update(
                    self.time, self.robot.hand_pose(), self.robot.wrench(), dt
                )
                if was_whole_body and not self._whole_body:
                    self.base.halt(brake=True)  # the controller no longer drives the base: stop it, the arm holds the hand
                self._hand_goal = self.robot.to_true(np.asarray(goal, dtype=float))  # the robot's frame drifts (wheel slip)
            setpoint = _approach(self._hand_setpoint, self._hand_goal, MAX_HAND_SPEED * dt, MAX_HAND_TURN * dt)
            # Arm-only IK depends on q_cmd and the set-point alone: once it has converged on
            # a set-point that stays put, the next solve would return the same zero velocity.
            # (Not while the base moves: the arm must then make up for it.)
            qvel = self.data.qvel
            base_moving = any(abs(qvel[i]) > 1e-4 for i in self._base_dof_list)
            settled = (
                not self._whole_body and self._ik_idle and not base_moving
                and np.array_equal(setpoint, self._hand_setpoint)
            )
            self._hand_setpoint = setpoint
            if settled:
                return
            # A hand controller that drops from whole body to arm only (a stop under load)
            # keeps the arm's posture target: home would pull the hand off its set-point.
            self.ik.keep_posture = self._controller is not None
            q = self._q_for_ik()
            if not self._whole_body and base_moving:
                # Arm only on a moving base (following a door, coasting to a stop): solve for
                # where the base will be at the end of this step, not where it was.
                q[self._base_qpos] += self.data.qvel[self._base_dof] * dt
            avoid = _avoid_of(self._controller) if self._controller is not None else self._avoid
            v = self.ik.solve(q, setpoint, dt, self._whole_body, avoid=avoid)
            v_arm = v[self._arm_dofs]
            self._ik_idle = float(np.max(np.abs(v_arm))) < 1e-4  # rad/s: a 1 microradian step
            self.q_cmd = self.q_cmd + v_arm * dt
            if self._whole_body:
                yaw = self.data.qpos[self._base_qpos[2]]
                vx, vy, wz = v[self.ik.base_dofs]
                self.base.command(vx * np.cos(yaw) + vy * np.sin(yaw), wz)
        self.data.ctrl[self._arm_act_at] = self.q_cmd

    def _update_latches(self) -> None:
        qpos = self.data.qpos
        locked = self.injector.locked
        for eq, lever, hinge, release in self._latches:
            if qpos[lever] >= release and not locked:
                self.data.eq_active[eq] = 0
            elif qpos[hinge] < _LATCH_ANGLE and not self.data.eq_active[eq]:
                # The latch bolt snaps back into the strike and catches the leaf where it
                # stands (within the strike's play). Holding it at 0 instead pulled a leaf
                # that had given a few mm back in one step: 220 N on the wrist.
                self.model.eq_data[eq, 0] = max(float(qpos[hinge]), 0.0)
                self.data.eq_active[eq] = 1

    # -- commands (through SimRobot) ----------------------------------------------
    def command_hand(self, T_world_hand: np.ndarray, whole_body: bool = False, avoid_collisions: bool = False) -> None:
        T = np.asarray(T_world_hand, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise DoraError("hand target must be a finite 4x4 pose")
        if self._mode != "hand" or self._hand_setpoint is None:
            self._hand_setpoint = self.hand_pose_commanded_true()
        if self._hand_goal is None or not np.array_equal(T, self._hand_goal) or whole_body != self._whole_body:
            self._ik_idle = False  # a new goal: solve again (the same goal re-sent changes nothing)
        self._mode, self._hand_goal, self._whole_body, self._controller = "hand", T, whole_body, None
        self._avoid = bool(avoid_collisions)
        if not whole_body:
            self.base.halt()

    def run_hand_controller(self, controller: HandController | None) -> None:
        if controller is None:
            self.hold()
            return
        if self._mode != "hand" or self._hand_setpoint is None:
            self._hand_setpoint = self.hand_pose_commanded_true()
        self._hand_goal = self._hand_setpoint
        self._mode, self._controller = "hand", controller

    def command_arm_joints(self, q: np.ndarray) -> None:
        self._mode, self._joint_goal, self._controller = "joint", np.asarray(q, dtype=float).copy(), None
        self.base.halt()

    def hold(self) -> None:
        """Arm holds its commanded posture, base stops, controller removed."""
        self._mode, self._controller, self._whole_body = "hold", None, False
        self._hand_setpoint = None
        self.base.halt()

    # -- rendering ----------------------------------------------------------------
    _one_pass: bool | None = None  # see _one_pass_depth

    def renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, CAMERA_HEIGHT, CAMERA_WIDTH)
            # Shadows and reflections cost ~8x per frame in software GL; a D435i sees neither.
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        return self._renderer

    def preview(self, width: int = 320, height: int = 240) -> np.ndarray:
        """The wrist camera's view, small and noise-free (H,W,3 uint8): for people watching a
        recording, not a sensor (behaviours take frames with ``robot.rgbd()``)."""
        renderer = self.renderer()  # the camera's own: a second GL context costs more in switches than it saves
        renderer.update_scene(self.data, camera=self._cam)
        if width * CAMERA_HEIGHT == height * CAMERA_WIDTH and width <= CAMERA_WIDTH and hasattr(renderer, "_mjr_context"):
            # The camera's aspect ratio: draw into a corner of the framebuffer at that size
            # (a quarter of the pixels for 320x240) instead of drawing it all and shrinking.
            r = renderer
            if r._gl_context:
                r._gl_context.make_current()
            rect = mujoco.MjrRect(0, 0, width, height)
            rgb = np.empty((height, width, 3), dtype=np.uint8)
            mujoco.mjr_render(rect, r.scene, r._mjr_context)
            mujoco.mjr_readPixels(rgb, None, rect, r._mjr_context)
            return np.ascontiguousarray(rgb[::-1]) if r._gl_context else rgb
        return cv2.resize(renderer.render(), (width, height), interpolation=cv2.INTER_AREA)

    def render_camera(self) -> tuple[np.ndarray, np.ndarray]:
        """True (noise-free) RGB (H,W,3 uint8) and depth (H,W float32, m) of the wrist camera."""
        r = self.renderer()
        r.update_scene(self.data, camera=self._cam)
        if self._one_pass_depth():
            return self._render_rgb_and_depth(r)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(self.data, camera=self._cam)
        depth = r.render().astype(np.float32)
        r.disable_depth_rendering()
        return rgb, depth

    def _one_pass_depth(self) -> bool:
        """Whether one render gives both images: its depth buffer is the one the Renderer's
        depth mode draws (segmentation colours, same geometry) when every visible geom is
        opaque; a translucent one is drawn without writing depth there, so it needs the
        second pass. Both ways give the same pixels (checked in tests/test_world.py)."""
        if self._one_pass is None:
            m = self.model
            alpha = np.concatenate([m.geom_rgba[:, 3], m.mat_rgba[:, 3]])
            perspective = not (hasattr(m, "cam_orthographic") and m.cam_orthographic[self._cam])
            self._one_pass = bool(np.all((alpha == 0) | (alpha == 1))) and perspective and hasattr(self._renderer, "_mjr_context")
        return self._one_pass

    def _render_rgb_and_depth(self, r: mujoco.Renderer) -> tuple[np.ndarray, np.ndarray]:
        """One mjr_render, then both buffers read back; depth turned into metres as
        ``mujoco.Renderer.render`` does (reversed Z, float64, then float32)."""
        if r._gl_context:
            r._gl_context.make_current()
        rgb = np.empty((r.height, r.width, 3), dtype=np.uint8)
        depth = np.empty((r.height, r.width), dtype=np.float32)
        mujoco.mjr_render(r._rect, r.scene, r._mjr_context)
        mujoco.mjr_readPixels(rgb, depth, r._rect, r._mjr_context)
        extent = self.model.stat.extent
        zfar = np.float32(self.model.vis.map.zfar * extent)
        znear = np.float32(self.model.vis.map.znear * extent)
        c_coef = np.float32(-0.5) * (-(zfar + znear) / (zfar - znear)) - np.float32(0.5)
        d_coef = np.float32(-0.5) * (-(np.float32(2) * zfar * znear) / (zfar - znear))
        depth = (d_coef / (depth.astype(np.float64) + c_coef)).astype(np.float32)
        if r._gl_context:  # EGL and OSMesa read bottom row first
            return np.ascontiguousarray(rgb[::-1]), np.ascontiguousarray(depth[::-1])
        return rgb, depth

    def T_world_camera(self) -> np.ndarray:
        """Optical frame (x right, y down, z forward) of the wrist camera."""
        T = np.zeros((4, 4))
        T[:3, :3] = self.data.cam_xmat[self._cam].reshape(3, 3)
        T[:3, 1:3] *= -1.0  # MuJoCo's camera looks along its -z with y up: flip y and z
        T[:3, 3] = self.data.cam_xpos[self._cam]
        T[3, 3] = 1.0
        return T

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _avoid_of(controller) -> bool | str:
    """The arm-only IK's ``avoid`` for a hand controller: its ``avoid_collisions``, the
    leaves alone where its ``avoid_frames`` is False (:class:`dora_bt.interface.HandController`)."""
    if not getattr(controller, "avoid_collisions", False):
        return False
    return True if getattr(controller, "avoid_frames", True) else "leaves"


def _approach(T_from: np.ndarray, T_to: np.ndarray, max_step: float, max_turn: float) -> np.ndarray:
    """Move pose ``T_from`` towards ``T_to`` by at most ``max_step`` m and ``max_turn`` rad."""
    T = T_to.copy()
    d = T_to[:3, 3] - T_from[:3, 3]
    dist = math.sqrt(d @ d)  # np.linalg.norm's sum for a vector, without its checks
    if dist > max_step:
        T[:3, 3] = T_from[:3, 3] + d * (max_step / dist)
    q_from, q_to = np.empty(4), np.empty(4)
    mujoco.mju_mat2Quat(q_from, T_from[:3, :3].flatten())
    mujoco.mju_mat2Quat(q_to, T_to[:3, :3].flatten())
    dq = np.empty(3)
    mujoco.mju_subQuat(dq, q_to, q_from)  # rotation vector taking q_from to q_to
    angle = math.sqrt(dq @ dq)
    if angle > max_turn:
        q = q_from.copy()
        mujoco.mju_quatIntegrate(q, dq / angle, max_turn)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, q)
        T[:3, :3] = mat.reshape(3, 3)
    return T


class SimRobot:
    """The :class:`dora_bt.interface.Robot` of the simulated DORA (no ground truth here)."""

    def __init__(self, world: World):
        self._w = world
        self.dims = RobotDimensions(
            base_length=BASE_LENGTH,
            base_width=BASE_WIDTH,
            base_radius=float(np.hypot(BASE_LENGTH / 2, BASE_WIDTH / 2)),
            turn_radius=_turn_radius(world.model, world._base_body, world._arm_qpos_at),
            arm_reach=1.3,
            gripper_max_width=GRIPPER_STROKE,
            T_base_shoulder=_translation(ARM_MOUNT[0], ARM_MOUNT[1], ARM_MOUNT[2] + 0.1273),
        )
        self._map: OccupancyGrid | None = None
        self.last_frame: RGBDFrame | None = None  # the latest rgbd(), for recorders
        self._ft_std: tuple = (None, None)  # (the SensorNoise, its F/T white noise's sigma per axis)
        self._f6, self._jacp = np.zeros(6), np.zeros((3, world.model.nv))  # arm_contact_torque's buffers

    @property
    def time(self) -> float:
        return self._w.time

    def step(self, dt: float) -> None:
        self._w.step(dt)

    # The robot's world frame is its odometry's. Without wheel slip that is the
    # simulator's world; with it, every pose read goes through to_robot and every pose
    # commanded through to_true (dora_bt.world.injection).
    def to_robot(self, T_true: np.ndarray) -> np.ndarray:
        D = self._w.injector.odom_to_true() if self._w.faults else None
        return T_true if D is None else np.linalg.solve(D, T_true)

    def to_true(self, T_robot: np.ndarray) -> np.ndarray:
        D = self._w.injector.odom_to_true() if self._w.faults else None
        return T_robot if D is None else D @ T_robot

    # sensors
    def rgbd(self) -> RGBDFrame:
        w = self._w
        rgb, depth = w.render_camera()
        n = w.noise
        if n.depth:
            depth = _noisy_depth(depth, n, w.rng)
        else:
            depth = np.where((depth >= n.depth_range[0]) & (depth <= n.depth_range[1]), depth, 0).astype(np.float32)
        if w.faults:
            rgb, depth = w.injector.frame(rgb, depth, w.time)
        self.last_frame = RGBDFrame(rgb=rgb, depth=depth, intrinsics=w.intrinsics,
                                    T_world_camera=self.to_robot(w.T_world_camera()), stamp=w.time)
        return self.last_frame

    def wrench(self) -> Wrench:
        """Wrench the environment applies to the hand, in the F/T site frame.

        MuJoCo's force/torque sensors report what the parent (the sensor body) applies
        to the gripper; the gripper applies the opposite to the sensor, which is what a
        real sensor measures: external load plus the gripper's weight.
        """
        w = self._w
        d = w.data.sensordata
        a, b = w._ft_force_adr, w._ft_torque_adr
        reading = -d[a : a + 6] if b == a + 3 else -np.concatenate([d[a : a + 3], d[b : b + 3]])
        noise = w.noise
        if noise.ft:
            if self._ft_std[0] is not noise:
                self._ft_std = (noise, np.repeat([noise.force_std, noise.torque_std], 3))
            reading = reading + w._ft_bias + w.rng.normal(0, 1, 6) * self._ft_std[1]
        R = w.data.site_xmat[w._ft_site].reshape(3, 3).copy()
        if w.faults:
            D = w.injector.odom_to_true()
            R = R if D is None else D[:3, :3].T @ R
            return w.injector.wrench(Wrench(force=reading[:3], torque=reading[3:], R_world_sensor=R, stamp=w.time))
        return Wrench(force=reading[:3], torque=reading[3:], R_world_sensor=R, stamp=w.time)

    # The front safety scanner: 270 deg at 1 deg, 10 m, 20 cm above the floor at the
    # base's front edge (a SICK S300 on a MiR200); returns within 1 cm (sigma).
    SCAN_ANGLES = np.deg2rad(np.arange(-135.0, 135.5, 1.0))
    SCAN_RANGE, SCAN_HEIGHT, SCAN_SIGMA = 10.0, 0.2, 0.01

    def scan(self) -> LaserScan:
        w = self._w
        x, y, yaw = w.data.qpos[w._base_qpos]
        c, s = np.cos(yaw), np.sin(yaw)
        origin = np.array([x + c * BASE_LENGTH / 2, y + s * BASE_LENGTH / 2, self.SCAN_HEIGHT])
        a = yaw + self.SCAN_ANGLES
        vec = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1).reshape(-1)
        n = len(self.SCAN_ANGLES)
        geom = np.zeros(n, dtype=np.int32)
        dist = np.zeros(n)
        mujoco.mj_multiRay(w.model, w.data, origin, vec, None, True, w._base_body, geom, dist, None, n,
                           self.SCAN_RANGE)
        ranges = np.where((geom >= 0) & (dist >= 0) & (dist <= self.SCAN_RANGE), dist, np.inf)
        if w.noise.depth:  # range sensors: noisy with the depth camera
            ranges = ranges + w.rng.normal(0.0, self.SCAN_SIGMA, n) * np.isfinite(ranges)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = origin
        return LaserScan(self.SCAN_ANGLES.copy(), ranges, self.SCAN_RANGE, self.to_robot(T), w.time)

    JOINT_TORQUE_SIGMA = 0.5  # N m, the estimate's noise per joint (with the F/T sensor's)

    def arm_contact_torque(self) -> np.ndarray:
        """N m per arm joint (``ARM_JOINTS`` order): the torque of whatever presses on the
        arm's links, the wrist's last link included, not through the F/T sensor and the gripper
        below it. What a UR's collision detection estimates from its joint currents and its
        dynamic model, with the load at the tool (which the wrist's sensor measures) taken out."""
        w = self._w
        m, d = w.model, w.data
        tau = np.zeros(len(ARM_JOINTS))
        n = d.ncon
        if n:
            links = w._is_arm_link
            b1 = m.geom_bodyid[d.contact.geom1[:n]]
            b2 = m.geom_bodyid[d.contact.geom2[:n]]
            on1, on2 = links[b1], links[b2]
            f6, jacp = self._f6, self._jacp
            for i in np.nonzero(on1 != on2)[0]:
                mujoco.mj_contactForce(m, d, int(i), f6)
                # the contact frame's normal points from geom1 to geom2: f6 acts on geom2
                f = d.contact.frame[i].reshape(3, 3).T @ f6[:3]
                body, f = (int(b2[i]), f) if on2[i] else (int(b1[i]), -f)
                mujoco.mj_jac(m, d, jacp, None, d.contact.pos[i], body)
                tau += jacp[:, w._arm_dofs].T @ f
        if w.noise.ft:
            tau = tau + w.torque_rng.normal(0.0, self.JOINT_TORQUE_SIGMA, len(tau))
        return tau

    def joint_state(self) -> JointState:
        w = self._w
        m = w.model
        dof = [m.jnt_dofadr[m.joint(n).id] for n in ARM_JOINTS]
        return JointState(ARM_JOINTS, w.data.qpos[w._arm_qpos].copy(), w.data.qvel[dof].copy())

    def odometry(self) -> BaseOdometry:
        w = self._w
        x, y, yaw = w.data.qpos[w._base_qpos]
        vx, vy, wz = w.data.qvel[w._base_dof]
        c, s = np.cos(yaw), np.sin(yaw)
        v, lateral = float(c * vx + s * vy), float(-s * vx + c * vy)
        slip = w.injector.get(WheelSlip) if w.faults else None
        if slip is not None:  # dead reckoning with slipping wheels
            w.injector.odom_to_true()
            x, y, yaw = w.injector.state.odom
            v, wz = v * (1 + slip.drift), wz + slip.yaw_drift * abs(v)
        return BaseOdometry(float(x), float(y), float(yaw), v, float(wz), lateral)

    def hand_pose(self) -> np.ndarray:
        w = self._w
        return self.to_robot(_pose(w.data.site_xpos[w._hand_site], w.data.site_xmat[w._hand_site]))

    def hand_pose_commanded(self) -> np.ndarray:
        """Hand pose that the commanded joints would give (forward kinematics of q_cmd)."""
        return self.to_robot(self._w.hand_pose_commanded_true())

    def gripper_width(self) -> float:
        return float(2 * self._w.data.qpos[self._w._finger_qpos])

    def body_boxes(self) -> dict[str, np.ndarray]:
        """The robot's own body as it stands now: per part (``"base"`` and the arm's links that
        can swing into a leaf, :data:`ARM_COLLISION_LINKS`; not the wrist's last link and the
        gripper, which hold the handle), the 8 corners (8, 3) of a box bounding its collision
        geometry, m, world frame (odometry's). What a real robot has from its collision model,
        its joint encoders and its odometry; nothing of the world around it."""
        w = self._w
        d = w.data
        if w._body_boxes is None:
            w._body_boxes = _body_box_model(w.model)
        parts, geoms, corners = w._body_boxes
        R = d.geom_xmat[geoms].reshape(-1, 3, 3)
        pts = d.geom_xpos[geoms][:, None, :] + np.einsum("gij,gkj->gki", R, corners)
        out = {part: pts[i].reshape(-1, 3) for part, i in parts.items()}
        D = w.injector.odom_to_true() if w.faults else None
        if D is not None:
            Dinv = np.linalg.inv(D)
            out = {k: v @ Dinv[:3, :3].T + Dinv[:3, 3] for k, v in out.items()}
        return out

    def static_map(self) -> OccupancyGrid:
        if self._map is None:
            self._map = _rasterize_static(self._w.model, resolution=0.05)
        return self._map

    # commands
    def command_base(self, v: float, omega: float) -> None:
        w = self._w
        if w._mode == "hand" and w._whole_body:
            w.hold()
        w.base.command(v, omega)

    def command_hand(self, T_world_hand: np.ndarray, whole_body: bool = False, avoid_collisions: bool = False) -> None:
        T = np.asarray(T_world_hand, dtype=float)
        self._w.command_hand(self.to_true(T) if T.shape == (4, 4) else T, whole_body, avoid_collisions)

    def run_hand_controller(self, controller: HandController | None) -> None:
        self._w.run_hand_controller(controller)

    def command_arm_home(self) -> None:
        self._w.command_arm_joints(HOME_Q)

    def command_gripper(self, width: float, force: float | None = None) -> None:
        """Open/close to ``width`` m (0 closes fully) with a grip force of ``force`` N
        (3-40 N, the RG2's range; None keeps the last, initially 40 N)."""
        w = self._w
        if force is not None:
            if not 3.0 <= force <= GRIPPER_FORCE:
                raise DoraError(f"grip force {force} N is outside the RG2's 3-{GRIPPER_FORCE:.0f} N")
            # Through the finger coupling each pad squeezes with half the actuator's force.
            w.model.actuator_forcerange[w._gripper_act] = (-2 * force, 2 * force)
        w.data.ctrl[w._gripper_act] = float(np.clip(width, 0.0, GRIPPER_STROKE)) / 2

    def stop(self) -> None:
        self._w.hold()


def _as_slice(index: np.ndarray):
    """``index`` (ascending, contiguous) as a slice, else as it is."""
    index = np.asarray(index)
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


_EYE4 = np.eye(4)  # copied, not rebuilt: np.eye costs more than the pose it starts


def _body_box_model(model: mujoco.MjModel) -> tuple[dict[str, list[int]], np.ndarray, np.ndarray]:
    """For :meth:`SimRobot.body_boxes`: per part of the robot, the rows of its collision geoms;
    the geoms (n,); and the 8 corners of each one's bounding box in its own frame (n, 8, 3)."""
    bodies = {"base": BASE_BODY, **{name.removesuffix("_link"): f"ur_{name}" for name in ARM_COLLISION_LINKS}}
    parts, geoms = {}, []
    for part, body in bodies.items():
        bid = model.body(body).id
        mine = [g for g in range(model.ngeom) if model.geom_bodyid[g] == bid and model.geom_contype[g]]
        parts[part] = list(range(len(geoms), len(geoms) + len(mine)))
        geoms += mine
    geoms = np.array(geoms, dtype=int)
    return parts, geoms, _box_corners(model, geoms)


def _box_corners(model: mujoco.MjModel, geoms: np.ndarray) -> np.ndarray:
    """The 8 corners of each geom's bounding box, in the geom's own frame (n, 8, 3)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return model.geom_aabb[geoms, None, :3] + signs[None] * model.geom_aabb[geoms, None, 3:]


def _translation(x, y, z) -> np.ndarray:
    T = _EYE4.copy()
    T[:3, 3] = (x, y, z)
    return T


def _turn_radius(model: mujoco.MjModel, base_body: int, arm_qpos_at) -> float:
    """The robot's circumscribed radius about the base's centre with the arm at home (m): the
    farthest corner of any of its geoms' boxes, seen from above (the gripper, ahead of the base)."""
    d = mujoco.MjData(model)
    d.qpos[arm_qpos_at] = HOME_Q
    mujoco.mj_kinematics(model, d)
    root = model.body_rootid[base_body]
    geoms = np.array([g for g in range(model.ngeom) if model.body_rootid[model.geom_bodyid[g]] == root], dtype=int)
    R = d.geom_xmat[geoms].reshape(-1, 3, 3)
    pts = d.geom_xpos[geoms][:, None, :] + np.einsum("gij,gkj->gki", R, _box_corners(model, geoms))
    return float(np.max(np.hypot(*(pts[..., :2] - d.xpos[base_body][:2]).reshape(-1, 2).T)))


def _pose(pos, xmat) -> np.ndarray:
    T = _EYE4.copy()
    T[:3, :3] = np.asarray(xmat).reshape(3, 3)
    T[:3, 3] = pos
    return T


def _noisy_depth(depth: np.ndarray, n: SensorNoise, rng: np.random.Generator) -> np.ndarray:
    """RealSense-like depth: sigma = k z^2, dropouts at depth edges, range cut."""
    z = np.ascontiguousarray(depth, dtype=np.float32)
    limit = np.maximum(z * np.float32(n.edge_jump), np.float32(0.03))
    # A jump to the left or upper neighbour (|dz| above the limit), dilated by a pixel. cv2
    # does the elementwise passes: float32 |a - b| and its compares, the same bits as numpy's.
    jump = np.zeros(z.shape, dtype=np.uint8)
    jump[:, 1:] = cv2.compare(cv2.absdiff(z[:, 1:], z[:, :-1]), limit[:, 1:], cv2.CMP_GT)
    cv2.bitwise_or(jump[1:, :], cv2.compare(cv2.absdiff(z[1:, :], z[:-1, :]), limit[1:, :], cv2.CMP_GT), dst=jump[1:, :])
    jump = cv2.dilate(jump, np.ones((3, 3), np.uint8)).astype(bool)
    noisy = z * np.float32(n.depth_k)  # z + N(0, 1) (k z z), in place
    noisy *= z
    noisy *= rng.standard_normal(z.shape, dtype=np.float32)
    noisy += z
    bad = jump | (z < n.depth_range[0]) | (z > n.depth_range[1])
    noisy[bad] = 0.0
    return noisy


def _rasterize_static(model: mujoco.MjModel, resolution: float) -> OccupancyGrid:
    """Occupancy of static boxes (walls, casing, furniture, closed door leaves) between
    1 cm and 2 m above the floor, as a mapping run would record them."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    boxes = []
    for i in range(model.ngeom):
        if model.geom_type[i] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        body = model.geom_bodyid[i]
        static = model.geom_contype[i] == STATIC or (model.geom_contype[i] == 2 and "leaf" in model.geom(i).name)
        if not static or model.body_rootid[body] == model.body(BASE_BODY).id:
            continue
        R = data.geom_xmat[i].reshape(3, 3)
        half = model.geom_size[i]
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        world = corners @ R.T + data.geom_xpos[i]
        if world[:, 2].max() < 0.01 or world[:, 2].min() > 2.0:
            continue
        boxes.append((data.geom_xpos[i][:2].copy(), R[:2, :2].copy(), half[:2].copy()))
    allxy = np.array([b[0] for b in boxes])
    lo = allxy.min(axis=0) - 3.0
    hi = allxy.max(axis=0) + 3.0
    shape = (int(np.ceil((hi[1] - lo[1]) / resolution)), int(np.ceil((hi[0] - lo[0]) / resolution)))
    ys = lo[1] + (np.arange(shape[0]) + 0.5) * resolution
    xs = lo[0] + (np.arange(shape[1]) + 0.5) * resolution
    X, Y = np.meshgrid(xs, ys)
    occupied = np.zeros(shape, dtype=bool)
    for center, R, half in boxes:
        # A cell is occupied when its centre lies within the box's half sizes (+ half a
        # cell) along the box's own in-plane axes (boxes here only turn about z).
        dx, dy = X - center[0], Y - center[1]
        u = dx * R[0, 0] + dy * R[1, 0]
        v = dx * R[0, 1] + dy * R[1, 1]
        occupied |= (np.abs(u) <= half[0] + resolution / 2) & (np.abs(v) <= half[1] + resolution / 2)
    return OccupancyGrid(occupied=occupied, resolution=resolution, origin=(float(lo[0]), float(lo[1])))


@dataclass(frozen=True)
class DoorTruth:
    """True state of a door at one instant (world frame; scoring only).

    ``center``: centre of the leaf's face on the robot's side when closed; ``normal``:
    unit normal towards the side the door opens to; ``hinge_point``: a point of the hinge
    axis at handle height; ``handle_point``: the grasp point on the robot-side lever bar;
    ``lever_direction``: unit vector along that bar from the spindle to its free end;
    ``handle_point_closed``: where ``handle_point`` is with the door shut and the lever up;
    ``edges``: (2, 3) points at mid-height of the leaf's vertical edges (hinge edge first).
    """

    angle: float
    lever_angle: float
    latch_engaged: bool
    opens: str
    hinge_side: str
    width: float
    height: float
    center: np.ndarray
    normal: np.ndarray
    hinge_point: np.ndarray
    handle_point: np.ndarray
    lever_direction: np.ndarray
    handle_point_closed: np.ndarray
    edges: np.ndarray
    T_world_door: np.ndarray


class GroundTruth:
    """Simulator truth for scoring. Never hand this to a behaviour or to perception."""

    def __init__(self, world: World):
        self._w = world
        self._cache: tuple | None = None
        self._passage: tuple | None = None
        m = world.model
        self._ids = [
            dict(
                frame=m.body(door.frame_body).id,
                lever=m.body(door.lever_body).id,
                site=m.site(door.grasp_site_front if door.spec.opens == "pull" else door.grasp_site_back).id,
                hinge=m.jnt_qposadr[m.joint(door.hinge_joint).id],
                lever_q=m.jnt_qposadr[m.joint(door.lever_joint).id],
                eq=m.equality(door.latch_equality).id,
                # Leaf, lever and site frames carry no rotation at zero joint angles: offsets add up.
                offset=m.body(door.leaf_body).pos
                + m.body(door.lever_body).pos
                + m.site(door.grasp_site_front if door.spec.opens == "pull" else door.grasp_site_back).pos,
            )
            for door in world.scene.doors
        ]

    def door(self, index: int = 0) -> DoorTruth:
        w = self._w
        _m, d = w.model, w.data
        door = w.scene.doors[index]
        ids = self._ids[index]
        spec = door.spec
        T_wd = _pose(d.xpos[ids["frame"]], d.xmat[ids["frame"]])
        n = T_wd[:3, 1]
        hs = spec.hinge_sign
        y_robot_face = WALL_THICKNESS / 2 if spec.opens == "pull" else WALL_THICKNESS / 2 - spec.thickness
        p = lambda x, y, z: T_wd[:3, :3] @ np.array([x, y, z]) + T_wd[:3, 3]
        center = p(0.0, y_robot_face, 0.005 + (spec.height - 0.01) / 2)
        hinge_point = p(hs * spec.width / 2, WALL_THICKNESS / 2, spec.handle_height)
        handle = d.site_xpos[ids["site"]].copy()
        handle_closed = T_wd[:3, :3] @ ids["offset"] + T_wd[:3, 3]
        lever_x = d.xmat[ids["lever"]].reshape(3, 3)[:, 0] * hs
        mid = 0.005 + (spec.height - 0.01) / 2
        edges = np.array([p(hs * spec.width / 2, y_robot_face, mid), p(-hs * spec.width / 2, y_robot_face, mid)])
        hinge_q = d.qpos[ids["hinge"]]
        lever_q = d.qpos[ids["lever_q"]]
        eq = ids["eq"]
        return DoorTruth(
            angle=float(hinge_q),
            lever_angle=float(lever_q),
            latch_engaged=bool(d.eq_active[eq]),
            opens=spec.opens,
            hinge_side=spec.hinge,
            width=spec.width,
            height=spec.height,
            center=center,
            normal=n.copy(),
            hinge_point=hinge_point,
            handle_point=handle,
            lever_direction=lever_x,
            handle_point_closed=handle_closed,
            edges=edges,
            T_world_door=T_wd,
        )

    def door_angle(self, index: int = 0) -> float:
        """``door(index).angle`` (rad) without the rest of the door's truth."""
        return float(self._w.data.qpos[self._ids[index]["hinge"]])

    def base_door_clearance(self, index: int = 0, reach: float = 1.0) -> tuple[float, bool]:
        """(the smallest distance, m, between the base's hull and the door's leaf, casing or
        the wall round the doorway, capped at ``reach``; whether the base touches any of
        them now). Scoring only: a robot passing a doorway must touch neither."""
        m, d = self._w.model, self._w.data
        _, pairs = self._door_geoms(index)
        clearance = min(mujoco.mj_geomDistance(m, d, b, o, reach, None) for b, o in pairs)
        return float(clearance), self.base_touches_door(index)

    def _door_geoms(self, index: int) -> tuple[set, list]:
        """(the door's leaf, casing and wall geoms; every (base geom, one of them) pair)."""
        w = self._w
        m = w.model
        if self._passage is None or self._passage[0] != index:
            door = w.scene.doors[index]
            base = [g for g in range(m.ngeom) if m.geom_bodyid[g] == w._base_body and m.geom_contype[g]]
            others = [m.geom(f"{door.prefix}leaf").id] + [m.geom(n).id for n in door.static_boxes]
            self._passage = (index, set(others), [(b, o) for b in base for o in others])
        return self._passage[1], self._passage[2]

    def base_touches_door(self, index: int = 0) -> bool:
        """Whether the base touches the door's leaf, casing or the wall round the doorway
        now (a contact of MuJoCo's). Scoring only."""
        w = self._w
        m, d = w.model, w.data
        if not d.ncon:
            return False
        others, _ = self._door_geoms(index)
        geom1, geom2 = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]
        body1, body2 = m.geom_bodyid[geom1], m.geom_bodyid[geom2]
        return any((g1 in others and b2 == w._base_body) or (g2 in others and b1 == w._base_body)
                   for g1, g2, b1, b2 in zip(geom1.tolist(), geom2.tolist(), body1.tolist(), body2.tolist()))

    def base_in_door_frame(self, index: int = 0) -> np.ndarray:
        """(4, 2): the base footprint's corners in the door's frame (x along the wall, y
        towards the side the door opens to; the wall's faces at y = +-WALL_THICKNESS/2)."""
        w = self._w
        T = self.door(index).T_world_door
        x, y, yaw = self.base_pose()
        c, s = math.cos(yaw), math.sin(yaw)
        corners = np.array([[sx * BASE_LENGTH / 2, sy * BASE_WIDTH / 2] for sx in (1, -1) for sy in (1, -1)])
        world_xy = np.array([x, y]) + corners @ np.array([[c, s], [-s, c]])
        rel = world_xy - T[:2, 3]
        return rel @ T[:2, :2]

    def lid(self) -> DoorTruth:
        """The thesis's box lid (``door-opening`` scene, :func:`dora_bt.world.door.add_box_lid`)
        as a :class:`DoorTruth`: a pull "door" 0.15 m wide with no latch; ``handle_point``
        is the grasp point on its bar, ``lever_direction`` along the bar towards the hinge
        side, ``T_world_door`` the box's frame (``y`` towards the side the lid opens to)."""
        w = self._w
        m, d = w.model, w.data
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, LID_BODY) < 0:
            raise DoraError(f"scene {w.scene.name!r} has no lid (the door-opening scene has the thesis's box)")
        box, lid = m.body(LID_BOX).id, m.body(LID_BODY).id
        T_wd = _pose(d.xpos[box], d.xmat[box])
        R_lid = d.xmat[lid].reshape(3, 3)
        size = 2.0 * float(m.body(LID_BODY).pos[0])
        handle = d.site_xpos[m.site(LID_GRASP).id].copy()
        hinge = d.xpos[lid].copy()
        hinge[2] = handle[2]
        p_closed = T_wd[:3, :3] @ (m.body(LID_BODY).pos + m.site(LID_GRASP).pos) + T_wd[:3, 3]
        mid = lambda x: d.xpos[lid] + R_lid @ np.array([x, 0.0, size / 2])
        return DoorTruth(
            angle=float(d.qpos[m.jnt_qposadr[m.joint(LID_HINGE).id]]),
            lever_angle=0.0,
            latch_engaged=False,
            opens="pull",
            hinge_side="left",
            width=size,
            height=size,
            center=mid(-size / 2),
            normal=T_wd[:3, 1].copy(),
            hinge_point=hinge,
            handle_point=handle,
            lever_direction=R_lid[:, 0].copy(),
            handle_point_closed=p_closed,
            edges=np.array([mid(0.0), mid(-size)]),
            T_world_door=T_wd,
        )

    def cabinet(self, index: int | None = None):
        """The kitchen scene's front ``index`` (default the mission's target) as a
        :class:`dora_bt.world.kitchen.CabinetTruth`."""
        from .kitchen import cabinet_truth

        w = self._w
        if w.scene.kitchen is None:
            raise DoraError(f"scene {w.scene.name!r} has no cabinets (the kitchen scene has)")
        return cabinet_truth(w.model, w.data, w.scene.kitchen, index)

    def base_pose(self) -> tuple[float, float, float]:
        x, y, yaw = self._w.data.qpos[self._w._base_qpos]
        return float(x), float(y), float(yaw)


@dataclass(frozen=True, eq=False)
class GeomVisual:
    """One visible geom for loggers: its body, shape and pose in the body frame.

    ``kind`` is box | cylinder | capsule | sphere | plane | mesh; ``size`` is MuJoCo's
    (half sizes, radius/half length); ``quat`` is wxyz; meshes carry vertices/faces.
    """

    body: str
    kind: str
    size: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    rgba: np.ndarray
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


_GEOM_KINDS = {
    mujoco.mjtGeom.mjGEOM_BOX.value: "box",
    mujoco.mjtGeom.mjGEOM_CYLINDER.value: "cylinder",
    mujoco.mjtGeom.mjGEOM_CAPSULE.value: "capsule",
    mujoco.mjtGeom.mjGEOM_SPHERE.value: "sphere",
    mujoco.mjtGeom.mjGEOM_PLANE.value: "plane",
    mujoco.mjtGeom.mjGEOM_MESH.value: "mesh",
}


def geom_visuals(model: mujoco.MjModel) -> list[GeomVisual]:
    """Every geom with a visible colour, in its body's frame (for recorders)."""
    out = []
    for i in range(model.ngeom):
        kind = _GEOM_KINDS.get(int(model.geom_type[i]))
        if kind is None or model.geom_rgba[i, 3] == 0:
            continue
        verts = faces = None
        if kind == "mesh":
            mid = model.geom_dataid[i]
            v0, nv = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
            f0, nf = model.mesh_faceadr[mid], model.mesh_facenum[mid]
            verts = model.mesh_vert[v0 : v0 + nv].copy()
            faces = model.mesh_face[f0 : f0 + nf].copy()
        out.append(
            GeomVisual(
                body=model.body(model.geom_bodyid[i]).name or "world",
                kind=kind,
                size=model.geom_size[i].copy(),
                pos=model.geom_pos[i].copy(),
                quat=model.geom_quat[i].copy(),
                rgba=model.geom_rgba[i].copy(),
                vertices=verts,
                faces=faces,
            )
        )
    return out


def body_names(model: mujoco.MjModel) -> list[str]:
    """Names of the non-world bodies, in the row order of :func:`body_poses`."""
    return [model.body(b).name for b in range(1, model.nbody)]


def body_poses(world: World) -> np.ndarray:
    """(nbody - 1, 7): world position and quaternion (wxyz) of every non-world body."""
    d = world.data
    return np.hstack([d.xpos[1:], d.xquat[1:]])
