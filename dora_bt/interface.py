"""The robot interface: what behaviours, perception and control may see and command.

Everything above ``dora_bt/world/`` talks to the robot through :class:`Robot`, and
nothing else. It carries only what a real robot has: its camera (RGB, depth,
intrinsics, the camera pose from its own kinematics), its wrist force/torque sensor,
joint encoders, base odometry, and a static 2-D map of the kind a SLAM run provides.
The simulator's ground truth lives behind a separate scoring interface
(:class:`dora_bt.world.GroundTruth`) that behaviours are never handed.

Conventions (used across the package):

* World frame: z up, metres, radians.
* Rotation matrices are 3x3 numpy arrays; poses are 4x4 homogeneous ``T_a_b``
  (maps points in frame ``b`` to frame ``a``: ``p_a = T_a_b @ p_b``).
  Quaternions, where they appear, are wxyz (MuJoCo, mink); Rerun gets xyzw.
* Camera frame: OpenCV optical (x right, y down, z forward along the view).
* Hand frame (the grasp frame, midway between the fingertip pads): z is the approach
  direction (out of the gripper), y the fingers' closing axis, x = y cross z.
* Wrench: the force and torque that the *environment applies to the hand*, measured
  by the wrist F/T sensor at its origin. A hand pulled towards the robot by a door
  it holds reads a force pointing away from the robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .errors import InvalidSpec


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (no distortion: the simulated D435i has none)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self):
        if self.width <= 0 or self.height <= 0:
            raise InvalidSpec("CameraIntrinsics", "width/height", (self.width, self.height), "> 0")
        if self.fx <= 0 or self.fy <= 0:
            raise InvalidSpec("CameraIntrinsics", "fx/fy", (self.fx, self.fy), "> 0")

    @property
    def K(self) -> np.ndarray:
        """3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, p_camera: np.ndarray) -> np.ndarray:
        """Pixel (u, v) of points in the optical frame, shape (..., 3) -> (..., 2)."""
        p = np.asarray(p_camera, dtype=float)
        return np.stack(
            [self.fx * p[..., 0] / p[..., 2] + self.cx, self.fy * p[..., 1] / p[..., 2] + self.cy], axis=-1
        )

    def backproject(self, u: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Optical-frame points from pixel coordinates and metric depth (thesis eq. 1-2)."""
        u, v, z = (np.asarray(a, dtype=float) for a in (u, v, z))
        return np.stack([(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z], axis=-1)


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One aligned colour + depth frame.

    ``rgb`` is (H, W, 3) uint8; ``depth`` is (H, W) float32 metres along the optical
    axis, 0 where the sensor returned nothing (out of range, edge dropout).
    ``T_world_camera`` comes from the robot's own kinematics at ``stamp``.
    """

    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: CameraIntrinsics
    T_world_camera: np.ndarray
    stamp: float

    def points_world(self, mask: np.ndarray | None = None) -> np.ndarray:
        """World-frame points (N, 3) of valid depth pixels, optionally inside ``mask``."""
        valid = self.depth > 0
        if mask is not None:
            valid &= mask
        v, u = np.nonzero(valid)
        p_cam = self.intrinsics.backproject(u, v, self.depth[v, u])
        return p_cam @ self.T_world_camera[:3, :3].T + self.T_world_camera[:3, 3]


@dataclass(frozen=True)
class Wrench:
    """Force (N) and torque (N m) the environment applies to the hand.

    ``force``/``torque`` are in the sensor frame; ``R_world_sensor`` rotates them into
    the world frame (see :attr:`force_world`).
    """

    force: np.ndarray
    torque: np.ndarray
    R_world_sensor: np.ndarray
    stamp: float

    @property
    def force_world(self) -> np.ndarray:
        return self.R_world_sensor @ self.force

    @property
    def torque_world(self) -> np.ndarray:
        return self.R_world_sensor @ self.torque


@dataclass(frozen=True)
class JointState:
    """Arm joint positions (rad) and velocities (rad/s), in ``names`` order."""

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True, eq=False)
class LaserScan:
    """A planar laser scan, as the MiR200's front safety scanner gives it: ``ranges`` (m;
    ``inf`` where nothing lies within ``max_range``) at ``angles`` (rad in the scanner's
    frame: 0 ahead, counter-clockwise), from the scanner at ``T_world_scanner`` (a few cm
    above the floor, level)."""

    angles: np.ndarray
    ranges: np.ndarray
    max_range: float
    T_world_scanner: np.ndarray
    stamp: float

    def points_world(self) -> np.ndarray:
        """(N, 2): the world x, y of every return within range."""
        ok = np.isfinite(self.ranges)
        r, a = self.ranges[ok], self.angles[ok]
        local = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(r)], axis=1)
        T = self.T_world_scanner
        return (local @ T[:3, :3].T + T[:3, 3])[:, :2]


@dataclass(frozen=True)
class BaseOdometry:
    """Base pose in the world (odometry frame = world here) and body-frame twist.

    ``v`` is forward speed (m/s) and ``omega`` yaw rate (rad/s); ``v_lateral`` is the
    sideways speed in the base frame, which a differential drive keeps near zero.
    """

    x: float
    y: float
    yaw: float
    v: float
    omega: float
    v_lateral: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y])


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A static 2-D map: ``occupied[i, j]`` is the cell whose centre is
    ``origin + (j + 0.5, i + 0.5) * resolution`` (x along columns, y along rows)."""

    occupied: np.ndarray
    resolution: float
    origin: tuple[float, float]

    def cell_of(self, xy) -> tuple[int, int]:
        x, y = xy
        return int(np.floor((y - self.origin[1]) / self.resolution)), int(
            np.floor((x - self.origin[0]) / self.resolution)
        )

    def center_of(self, cell) -> np.ndarray:
        i, j = cell
        return np.array(
            [self.origin[0] + (j + 0.5) * self.resolution, self.origin[1] + (i + 0.5) * self.resolution]
        )


@dataclass(frozen=True)
class RobotDimensions:
    """What the robot knows of its own body (for planning and reach checks)."""

    base_length: float
    base_width: float
    base_radius: float  # circumscribed radius of the footprint, m
    arm_reach: float  # m, from the shoulder
    gripper_max_width: float  # m
    T_base_shoulder: np.ndarray = field(default_factory=lambda: np.eye(4))
    turn_radius: float = 0.0  # m, circumscribed radius with the arm at home: what turning in place sweeps


class HandController(Protocol):
    """A hand set-point law the robot runs inside its own control loop (100 Hz or more).

    ``update`` gets the robot's measurements (hand pose from kinematics, the wrench) and
    returns the hand pose target (4x4, world) and whether the base may move with the arm
    (whole-body IK). A controller with ``avoid_collisions = True`` also has the arm-only
    IK keep the arm's links off the door leaves (whole-body IK always does) and off the
    doorways' walls and casings, or off the leaves alone with ``avoid_frames = False``."""

    def update(self, t: float, T_world_hand: np.ndarray, wrench: Wrench, dt: float) -> tuple[np.ndarray, bool]: ...


@runtime_checkable
class Robot(Protocol):
    """What a behaviour may ask of the robot. A real-robot backend implements this.

    Motion commands are *set-points that persist*: the backend keeps tracking the last
    one at its own control rate (100 Hz or more) while :meth:`step` advances time.
    """

    @property
    def time(self) -> float: ...

    @property
    def dims(self) -> RobotDimensions: ...

    def step(self, dt: float) -> None: ...

    # sensors
    def rgbd(self) -> RGBDFrame: ...

    def wrench(self) -> Wrench: ...

    def joint_state(self) -> JointState: ...

    def odometry(self) -> BaseOdometry: ...

    def scan(self) -> LaserScan: ...

    def hand_pose(self) -> np.ndarray: ...

    def hand_pose_commanded(self) -> np.ndarray:
        """The hand pose the commanded joints would give (4x4, world): the arm's target
        positions, as a UR controller reports them. Its difference from :meth:`hand_pose`
        is the arm's deflection under a load."""
        ...

    def arm_contact_torque(self) -> np.ndarray:
        """N m per arm joint: the torque of whatever presses on the arm's links, not through
        the wrist's F/T sensor (a UR's collision detection has it from its joint currents and
        its model, with the tool's load taken out). A backend without it leaves it out: the
        opening then cannot tell an arm link pressed on the casing."""
        ...

    def gripper_width(self) -> float: ...

    def body_boxes(self) -> dict[str, np.ndarray]: ...

    def static_map(self) -> OccupancyGrid: ...

    # commands
    def command_base(self, v: float, omega: float) -> None: ...

    def command_hand(self, T_world_hand: np.ndarray, whole_body: bool = False, avoid_collisions: bool = False) -> None:
        """Move the hand to ``T_world_hand`` (rate-limited); ``whole_body``: the base moves too;
        ``avoid_collisions``: the arm-only IK keeps the arm's links off the doors' leaves, walls
        and casings, as for a HandController that asks it."""

    def run_hand_controller(self, controller: HandController | None) -> None: ...

    def command_arm_home(self) -> None: ...

    def command_gripper(self, width: float, force: float | None = None) -> None: ...

    def stop(self) -> None: ...
