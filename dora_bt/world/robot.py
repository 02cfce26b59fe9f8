"""DORA assembled with MjSpec: MiR200 base, UR10 arm, wrist F/T sensor, RG2 gripper, D435i.

Dimensions follow the real parts: MiR200 0.89 x 0.58 x 0.35 m and 65 kg; UR10 from
example-robot-data (its URDF limits and STL meshes); a 75 mm x 37.5 mm, 0.3 kg F/T
sensor (Robotiq FT 300 class) on the tool flange; an RG2-like gripper (0.78 kg,
0-110 mm stroke, 40 N grip); a D435i (90 x 25 x 25 mm, 72 g) on the gripper housing.

The base rides on three planar joints (x, y, yaw) driven by velocity actuators; the
base controller (``motion.BaseController``) only ever asks for velocities along the
base's heading, which makes it a differential drive. Its box floats 10 mm above the
floor so that it meets walls and doors but not the floor.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

import mujoco

from .assets import UR10_JOINTS, ur10_spec, ur10_urdf_path
from .door import MOVING, ROBOT, STATIC

BASE_LENGTH, BASE_WIDTH, BASE_HEIGHT = 0.89, 0.58, 0.35  # m
BASE_MASS = 65.0  # kg
BASE_CLEARANCE = 0.01  # m
ARM_MOUNT = (0.18, 0.0, BASE_HEIGHT)  # m, UR10 base on the MiR's top plate, base frame
MAX_BASE_SPEED = 1.1  # m/s (MiR200)
MAX_BASE_YAW_RATE = 1.0  # rad/s
MAX_BASE_ACCEL = 0.5  # m/s^2
MAX_BASE_YAW_ACCEL = 1.0  # rad/s^2
# A protective stop (a stop under load: an impact, the force limit) brakes harder than the ramp:
# about half of what the wheels' grip allows (0.5 g at a friction of 0.5). At the ramp's 0.5 m/s^2
# a base backing at 0.14 m/s when a pulled leaf stopped dead still backed at 0.06 m/s 0.16 s later,
# and dragged the held hand from 64 to 121 N in a sample (blocked_door episode 223 of fault campaign seed 191). An
# assumption: the MiR200's own braking figures are not in our references.
MAX_BASE_BRAKE = 2.5  # m/s^2
MAX_BASE_YAW_BRAKE = 5.0  # rad/s^2, as many times the yaw ramp's

# Gripper (RG2-like). Hand frame: z approach, y closing axis (see dora_bt.interface).
GRIPPER_MASS = 0.78  # kg, housing + fingers
GRIPPER_STROKE = 0.110  # m, fully open width
GRIPPER_FORCE = 40.0  # N, the RG2's maximum grip force
FT_MASS = 0.3  # kg
FT_RADIUS, FT_LENGTH = 0.0375, 0.0375  # m
HOUSING_LENGTH = 0.13  # m, flange side of the sensor to the finger roots
FINGER_LENGTH = 0.06  # m
PAD_LENGTH = 0.035  # m
# Pad contacts with explicit stiffness/damping (N/m, N s/m): MuJoCo's default time-constant
# solref scales with the light fingers' effective mass, and 80 N of actuator then pushes a
# pad ~15 mm into a bar. 30 kN/m keeps a 40 N grip within ~1.5 mm.
PAD_SOLREF = (-30000.0, -300.0)
CAMERA_OFFSET = (0.0, -0.075, HOUSING_LENGTH)  # m, camera origin in the gripper frame: above the housing, behind the fingertips

# Camera (D435i colour at 640x480). Depth is rendered from the same camera: aligned.
CAMERA_WIDTH, CAMERA_HEIGHT = 640, 480
CAMERA_FY = 615.0  # px; square pixels so fx = fy
CAMERA_FOVY = float(np.rad2deg(2 * np.arctan(CAMERA_HEIGHT / 2 / CAMERA_FY)))  # deg, MuJoCo's unit

# Arm servo: the prototype's gains, stiff enough to hold a 28 N lever within a mm.
ARM_KP = (20000.0, 20000.0, 10000.0, 3000.0, 3000.0, 3000.0)
ARM_ARMATURE = (1.0, 1.0, 0.5, 0.1, 0.1, 0.1)
ARM_DAMPING = 2.0
BASE_KV = (20000.0, 20000.0, 6000.0)  # N s/m, N s/m, N m s/rad

# Joint names in the compiled model.
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ARM_JOINTS = tuple(f"ur_{name}" for name in UR10_JOINTS)
FINGER_JOINTS = ("finger_l", "finger_r")
HAND_SITE = "hand"
FT_SITE = "ft"
CAMERA = "wrist_camera"
BASE_BODY = "base"
GRIPPER_BODY = "gripper"


@dataclass(frozen=True)
class ArmLimits:
    lower: np.ndarray  # rad
    upper: np.ndarray  # rad
    velocity: np.ndarray  # rad/s
    effort: np.ndarray  # N m


def ur10_limits() -> ArmLimits:
    """Joint position, velocity and effort limits from the URDF (MuJoCo keeps only range)."""
    root = ET.parse(ur10_urdf_path()).getroot()
    rows = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if joint.get("name") in UR10_JOINTS and limit is not None:
            rows[joint.get("name")] = [float(limit.get(k)) for k in ("lower", "upper", "velocity", "effort")]
    table = np.array([rows[name] for name in UR10_JOINTS])
    return ArmLimits(*table.T)


def _quat(axis, angle) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, np.asarray(axis, dtype=float), angle)
    return q.tolist()


def add_robot(mj: mujoco.MjSpec) -> None:
    """Add DORA to ``mj`` with its base frame at the world origin (move it with qpos)."""
    limits = ur10_limits()
    base = mj.worldbody.add_body(name=BASE_BODY)
    for name, jtype, axis in zip(
        BASE_JOINTS,
        (mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE),
        ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    ):
        base.add_joint(name=name, type=jtype, axis=list(axis))
    robot_geom = dict(contype=ROBOT, conaffinity=STATIC | MOVING)
    base.add_geom(
        name="base_body",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[BASE_LENGTH / 2, BASE_WIDTH / 2, (BASE_HEIGHT - BASE_CLEARANCE) / 2],
        pos=[0, 0, (BASE_HEIGHT + BASE_CLEARANCE) / 2],
        rgba=[0.82, 0.83, 0.85, 1],
        mass=BASE_MASS,
        **robot_geom,
    )
    # Bumper stripe and wheels: looks only.
    visual = dict(contype=0, conaffinity=0, mass=0)
    base.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[BASE_LENGTH / 2 + 0.003, BASE_WIDTH / 2 + 0.003, 0.03],
        pos=[0, 0, 0.12],
        rgba=[0.15, 0.15, 0.17, 1],
        **visual,
    )
    for sy in (-1, 1):
        base.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.0625, 0.02, 0],
            pos=[0, sy * (BASE_WIDTH / 2 - 0.03), 0.0625],
            quat=_quat((1, 0, 0), np.pi / 2),
            rgba=[0.1, 0.1, 0.1, 1],
            **visual,
        )
    # Base velocity servos (the motion layer turns (v, omega) into these set-points).
    for name, kv in zip(BASE_JOINTS, BASE_KV):
        act = mj.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_velocity(kv=kv)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-3000, 3000] if name != "base_yaw" else [-1500, 1500]

    # UR10 on the top plate.
    ur = ur10_spec()
    mount = base.add_frame(pos=list(ARM_MOUNT))
    mount.attach_body(ur.body("base_link"), "ur_", "")
    for name, kp, armature, lo, hi, effort in zip(
        ARM_JOINTS, ARM_KP, ARM_ARMATURE, limits.lower, limits.upper, limits.effort
    ):
        joint = mj.joint(name)
        joint.armature = armature
        joint.damping[0] = ARM_DAMPING
        joint.range = [lo, hi]
        joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        act = mj.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, dampratio=1.0)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-effort, effort]
    for body in mj.bodies:
        if body.name.startswith("ur_"):
            body.gravcomp = 1.0
    for geom in mj.geoms:
        if geom.name.startswith("ur_") or geom.parent.name.startswith("ur_"):
            geom.contype, geom.conaffinity = ROBOT, STATIC | MOVING
            geom.rgba = [0.6, 0.65, 0.7, 1]

    # Wrist F/T sensor on the flange (tool0: z out of the flange), gripper below it.
    tool0 = mj.body("ur_tool0")
    ft = tool0.add_body(name="ft_sensor", gravcomp=1.0)
    ft.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[FT_RADIUS, FT_LENGTH / 2, 0],
        pos=[0, 0, FT_LENGTH / 2],
        rgba=[0.2, 0.2, 0.22, 1],
        mass=FT_MASS,
        contype=0,
        conaffinity=0,
    )
    # Gripper frame = hand orientation: z approach, y closing axis (flange roll chosen so
    # that the fingers close vertically in the home pose).
    gripper = ft.add_body(name=GRIPPER_BODY, pos=[0, 0, FT_LENGTH], gravcomp=1.0)
    gripper.add_site(name=FT_SITE)  # the sensor's tool-side face: where the wrench is read
    housing_mass = GRIPPER_MASS - 2 * 0.08
    gripper.add_geom(
        name="gripper_housing",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.03, 0.045, HOUSING_LENGTH / 2],
        pos=[0, 0, HOUSING_LENGTH / 2],
        rgba=[0.92, 0.92, 0.92, 1],
        mass=housing_mass,
        **robot_geom,
    )
    for name, sy in zip(FINGER_JOINTS, (1.0, -1.0)):
        finger = gripper.add_body(name=name, pos=[0, 0, HOUSING_LENGTH], gravcomp=1.0)
        finger.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0, sy, 0],
            range=[0.0, GRIPPER_STROKE / 2],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=0.05,
        ).damping[0] = 5.0
        finger.add_geom(
            name=f"{name}_link",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.011, 0.006, FINGER_LENGTH / 2],
            pos=[0, sy * 0.012, FINGER_LENGTH / 2],
            rgba=[0.85, 0.85, 0.85, 1],
            mass=0.06,
            contype=0,
            conaffinity=0,
        )
        finger.add_geom(
            name=f"{name}_pad",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.011, 0.004, PAD_LENGTH / 2],
            pos=[0, sy * 0.004, FINGER_LENGTH - PAD_LENGTH / 2],
            rgba=[0.1, 0.1, 0.1, 1],
            mass=0.02,
            friction=[1.5, 0.02, 0.002],
            condim=4,
            solref=list(PAD_SOLREF),
            **robot_geom,
        )
    coupling = mj.add_equality(
        name="finger_coupling",
        type=mujoco.mjtEq.mjEQ_JOINT,
        name1="finger_r",
        name2="finger_l",
        data=[0, 1, 0, 0, 0] + [0] * 7,
    )
    coupling.solref = [0.002, 1.0]  # a linkage, not a spring: the fingers stay symmetric
    act = mj.add_actuator(name="gripper", target="finger_l", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=40000.0, dampratio=1.0)  # stiff: on an object the force limit sets the grip
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = [0.0, GRIPPER_STROKE / 2]
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    # Through the coupling each pad squeezes with half the actuator's force (the other
    # half reacts on the coupled finger), so the actuator may give twice the grip force.
    act.forcerange = [-2 * GRIPPER_FORCE, 2 * GRIPPER_FORCE]
    gripper.add_site(name=HAND_SITE, pos=[0, 0, HOUSING_LENGTH + FINGER_LENGTH - PAD_LENGTH / 2])

    # D435i on the housing, looking along the approach axis. MuJoCo cameras look along
    # their -z with y up; the optical frame (x right, y down, z forward) is the hand's own.
    cam_body = gripper.add_body(name="d435i", pos=list(CAMERA_OFFSET), gravcomp=1.0)
    cam_body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.045, 0.0125, 0.0125],
        rgba=[0.25, 0.25, 0.28, 1],
        mass=0.072,
        contype=0,
        conaffinity=0,
    )
    cam_body.add_camera(name=CAMERA, pos=[0, 0, 0.014], quat=[0, 1, 0, 0], fovy=CAMERA_FOVY)
    mj.add_sensor(name="ft_force", type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=FT_SITE)
    mj.add_sensor(name="ft_torque", type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=FT_SITE)
