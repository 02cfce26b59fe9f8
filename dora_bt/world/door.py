"""Hinged doors with a lever handle, a latch and a closer, built with MjSpec.

A door assembly is a stretch of wall with an opening, a casing (frame trim) on both
faces, a leaf on a vertical hinge and a lever handle on both faces of the leaf.

Door frame ``D`` (the assembly's own frame): origin on the floor at the centre of the
opening, in the wall's mid-plane; ``y_D`` is the wall normal pointing to the side the
door opens towards, ``z_D`` up, ``x_D = y_D x z_D`` along the wall. Seen from the side
the door opens towards (looking along ``-y_D``), ``+x_D`` is on the viewer's *left*, so
``hinge="left"`` puts the hinge axis at ``x_D = +width/2`` and ``hinge="right"`` at
``x_D = -width/2``. The hinge joint's axis is signed so that its angle is >= 0 and
grows as the door opens.

The leaf's face on the opening side is flush with the wall's face on that side; the
hinge axis lies on that face at the leaf's hinge edge (as real butt hinges do). The
handle's spindle sits ``backset`` from the latch edge; the lever points towards the
hinge and turns down (about the leaf normal) when pressed. The latch is an equality
constraint that holds the hinge at 0 while engaged (see :class:`dora_bt.world.World`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

import mujoco

from ..errors import InvalidSpec, UnknownName

WALL_THICKNESS = 0.12  # m, a plastered stud wall
CASING_WIDTH = 0.07  # m, frame trim around the opening
CASING_DEPTH = 0.015  # m, how far the trim stands off the wall face
LEAF_GAP = 0.004  # m, clearance between leaf and jamb
BACKSET = 0.065  # m, latch edge to spindle axis
LEVER_STANDOFF = 0.06  # m, leaf face to lever-bar axis
LEVER_RADIUS = 0.0095  # m, a 19 mm lever bar
ROSE_RADIUS = 0.026  # m
LEVER_BAR_MASS = 0.1  # kg, each of the two bars
LEVER_PRELOAD = 0.15  # rad: the return spring's wind-up with the lever at its upper stop, beyond its weight
# Collision bits: a pair touches when (contype_a & conaffinity_b) | (contype_b & conaffinity_a).
STATIC = 1  # walls, floor, furniture, casing
MOVING = 2  # door leaves and levers
ROBOT = 4  # robot geoms: conaffinity STATIC | MOVING, no self-collision
UNMAPPED = 8  # things not on the robot's map (a fault's obstacle): conaffinity MOVING | ROBOT
OPEN_LIMIT = np.deg2rad(110.0)  # rad, the door stop at full opening

# Ranges users may set through ``--door key=value``; (low, high) inclusive.
_RANGES = {
    "width": (0.7, 1.2),
    "height": (1.9, 2.3),
    "thickness": (0.03, 0.06),
    "mass": (5.0, 60.0),
    "handle_height": (0.85, 1.2),
    "handle_length": (0.09, 0.18),
    "damping": (0.0, 50.0),
    "friction": (0.0, 10.0),
    "closer": (0.0, 30.0),
    "release_angle": (0.1, 0.7),
    "lever_stiffness": (0.2, 5.0),
    "initial_angle": (0.0, 60.0),
}


@dataclass(frozen=True)
class DoorSpec:
    """A hinged door with a lever handle. Lengths in m, mass in kg, angles in rad.

    ``damping`` is the hinge's viscous damping (N m s/rad), ``friction`` its dry
    friction (N m), ``closer`` a return spring (N m/rad, 0 = none).
    ``release_angle`` is how far the lever must be turned down before the latch frees
    the door; ``lever_stiffness`` (N m/rad) is the lever's return spring.
    ``initial_angle`` (degrees, as ``--door initial_angle=DEG`` takes it) leaves the door
    ajar at the start, its latch out of the strike.
    """

    width: float = 0.9
    height: float = 2.05
    thickness: float = 0.04
    mass: float = 20.0
    hinge: str = "left"
    opens: str = "pull"
    handle_height: float = 1.0
    handle_length: float = 0.13
    damping: float = 2.0
    friction: float = 0.5
    closer: float = 0.0
    latch: bool = True
    release_angle: float = 0.35
    lever_stiffness: float = 1.0
    initial_angle: float = 0.0

    def __post_init__(self):
        for name, (lo, hi) in _RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
                raise InvalidSpec("DoorSpec", name, value, f"a number in [{lo}, {hi}]")
        if self.hinge not in ("left", "right"):
            raise InvalidSpec("DoorSpec", "hinge", self.hinge, "'left' or 'right'")
        if self.opens not in ("pull", "push"):
            raise InvalidSpec("DoorSpec", "opens", self.opens, "'pull' or 'push'")
        if not isinstance(self.latch, bool):
            raise InvalidSpec("DoorSpec", "latch", self.latch, "true or false")
        if self.handle_length + BACKSET + 0.05 > self.width:
            raise InvalidSpec("DoorSpec", "handle_length", self.handle_length, "a lever shorter than the leaf")
        if self.handle_height + 0.2 > self.height:
            raise InvalidSpec("DoorSpec", "handle_height", self.handle_height, "a handle below the leaf's top")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    def with_overrides(self, overrides: dict[str, str]) -> "DoorSpec":
        """A copy with fields set from strings (``--door key=value``), parsed by type."""
        kwargs = {}
        types = {f.name: f.type for f in dataclasses.fields(self)}
        for key, text in overrides.items():
            if key not in types:
                raise UnknownName("door field", key, self.field_names())
            kwargs[key] = _parse_field(key, types[key], text)
        return dataclasses.replace(self, **kwargs)

    @property
    def hinge_sign(self) -> float:
        """x_D of the hinge edge divided by width/2: +1 for a left hinge, -1 for right."""
        return 1.0 if self.hinge == "left" else -1.0


def _parse_field(key: str, type_name: object, text: str):
    if type_name in (bool, "bool"):
        if text.lower() in ("1", "true", "yes", "on"):
            return True
        if text.lower() in ("0", "false", "no", "off"):
            return False
        raise InvalidSpec("DoorSpec", key, text, "true or false")
    if type_name in (float, "float"):
        try:
            return float(text)
        except ValueError:
            raise InvalidSpec("DoorSpec", key, text, "a number") from None
    return text


@dataclass(frozen=True)
class DoorLook:
    """Colours (RGBA in [0, 1]) of one door assembly."""

    wall: tuple = (0.86, 0.84, 0.80, 1.0)
    casing: tuple = (0.96, 0.96, 0.94, 1.0)
    leaf: tuple = (0.55, 0.36, 0.20, 1.0)
    handle: tuple = (0.75, 0.75, 0.78, 1.0)

    def __post_init__(self):
        for part in ("wall", "casing", "leaf", "handle"):
            rgba = tuple(float(c) for c in getattr(self, part))
            if len(rgba) == 3:
                rgba += (1.0,)
            if len(rgba) != 4 or not all(0.0 <= c <= 1.0 for c in rgba):
                raise InvalidSpec("DoorLook", part, getattr(self, part), "r,g,b (or r,g,b,a) in [0, 1]")
            object.__setattr__(self, part, rgba)

    def with_overrides(self, overrides: dict[str, str]) -> "DoorLook":
        """A copy with parts set from strings (``--look leaf=0.5,0.3,0.2``)."""
        parts = {f.name for f in dataclasses.fields(self)}
        kwargs = {}
        for key, text in overrides.items():
            if key not in parts:
                raise UnknownName("door look part", key, sorted(parts))
            try:
                kwargs[key] = tuple(float(c) for c in str(text).split(","))
            except ValueError:
                raise InvalidSpec("DoorLook", key, text, "r,g,b (or r,g,b,a) in [0, 1]") from None
        return dataclasses.replace(self, **kwargs)


@dataclass(frozen=True)
class DoorNames:
    """MuJoCo element names of one built door (prefix included)."""

    prefix: str
    spec: DoorSpec
    frame_body: str
    leaf_body: str
    hinge_joint: str
    lever_body: str
    lever_joint: str
    latch_equality: str
    grasp_site_front: str  # lever bar grasp point on the opening-side (+y_D) face
    grasp_site_back: str
    static_boxes: tuple = field(default=())  # (name, half-size) of wall/casing geoms for the map


def lever_springref(stiffness: float, length: float, gravity: float = 9.81) -> float:
    """The lever spring's rest angle (rad, below 0: wound up at the upper stop).

    A real lever's return spring holds it level: its wind-up at the stop carries the
    bars' weight (``2 * LEVER_BAR_MASS`` at half the bar's ``length``) and then some.
    With a bare ``LEVER_PRELOAD`` a spring softer than about 0.75 N m/rad let the
    lever hang under its own weight, 25 deg at 0.2 N m/rad: past the release angle of
    many doors, which were then unlatched from the start and their levers at their
    stops before the robot touched them.
    """
    weight = 2 * LEVER_BAR_MASS * gravity * length / 2
    return -(LEVER_PRELOAD + weight / stiffness)


def add_door_assembly(
    mj: "mujoco.MjSpec",
    spec: DoorSpec,
    look: DoorLook,
    prefix: str,
    pos: tuple[float, float, float],
    yaw: float,
    wall_length: float,
) -> DoorNames:
    """Add a wall of ``wall_length`` m holding ``spec``'s door, frame ``D`` at ``pos``/``yaw``.

    ``yaw`` (rad) turns ``y_D`` (the opening side) from world +y about world z.
    """
    w, h, t = spec.width, spec.height, spec.thickness
    half_open = w / 2 + LEAF_GAP
    wt = WALL_THICKNESS
    frame = mj.worldbody.add_body(name=f"{prefix}frame", pos=list(pos), quat=_yaw_quat(yaw))
    static = []

    def box(name, center, half, rgba, collide=True):
        frame.add_geom(
            name=f"{prefix}{name}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(center),
            size=list(half),
            rgba=list(rgba),
            contype=STATIC if collide else 0,
            conaffinity=0,
        )
        static.append(f"{prefix}{name}")

    side = (wall_length / 2 - half_open) / 2
    wall_h = max(2.6, h + 0.4)
    box("wall_l", (half_open + side, 0, wall_h / 2), (side, wt / 2, wall_h / 2), look.wall)
    box("wall_r", (-half_open - side, 0, wall_h / 2), (side, wt / 2, wall_h / 2), look.wall)
    header = (wall_h - h - LEAF_GAP) / 2
    box("header", (0, 0, h + LEAF_GAP + header), (half_open, wt / 2, header), look.wall)
    # Casing: jambs and head on both faces, standing CASING_DEPTH off the wall.
    for face, s in (("f", 1.0), ("b", -1.0)):
        y = s * (wt / 2 + CASING_DEPTH / 2)
        for jamb, sx in (("l", 1.0), ("r", -1.0)):
            box(
                f"casing_{face}{jamb}",
                (sx * (half_open + CASING_WIDTH / 2), y, (h + CASING_WIDTH) / 2),
                (CASING_WIDTH / 2, CASING_DEPTH / 2, (h + CASING_WIDTH) / 2),
                look.casing,
            )
        box(
            f"casing_{face}head",
            (0, y, h + LEAF_GAP + CASING_WIDTH / 2),
            (half_open, CASING_DEPTH / 2, CASING_WIDTH / 2),
            look.casing,
        )

    # Leaf: its body frame sits on the hinge axis; the leaf extends along -hinge_sign*x.
    hs = spec.hinge_sign
    y_face = wt / 2  # the opening-side face of the leaf
    leaf = frame.add_body(name=f"{prefix}leaf", pos=[hs * w / 2, y_face, 0.0])
    hinge = leaf.add_joint(
        name=f"{prefix}hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, 0.0, -hs],  # left hinge turns -z to swing the free end to +y_D
        range=[0.0, OPEN_LIMIT],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        frictionloss=spec.friction,
        armature=0.05,
    )
    hinge.damping[0] = spec.damping
    hinge.stiffness[0] = spec.closer
    leaf_half = (w / 2, t / 2, (h - 0.01) / 2)
    leaf.add_geom(
        name=f"{prefix}leaf",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[-hs * w / 2, -t / 2, 0.005 + leaf_half[2]],
        size=list(leaf_half),
        rgba=list(look.leaf),
        mass=spec.mass,
        contype=MOVING,  # touches the robot, not the frame it swings in
        conaffinity=0,
    )

    # Lever handle: spindle through the leaf, a bar on each face pointing to the hinge.
    x_spindle = -hs * (w - BACKSET)
    lever = leaf.add_body(name=f"{prefix}lever", pos=[x_spindle, -t / 2, spec.handle_height])
    # A positive lever angle turns the bar's free end (at +hs*x) down.
    L = spec.handle_length
    lever_joint = lever.add_joint(
        name=f"{prefix}lever",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, hs, 0.0],
        range=[0.0, spec.release_angle + 0.3],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        springref=lever_springref(spec.lever_stiffness, L, -float(mj.option.gravity[2])),
        armature=0.002,
    )
    lever_joint.stiffness[0] = spec.lever_stiffness
    lever_joint.damping[0] = 0.02
    grasp_sites = []
    for face, s in (("f", 1.0), ("b", -1.0)):
        y_bar = s * (t / 2 + LEVER_STANDOFF)
        lever.add_geom(
            name=f"{prefix}rose_{face}",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=[0, s * (t / 2 + 0.005), 0],
            quat=_axis_quat("y"),
            size=[ROSE_RADIUS, 0.005, 0],
            rgba=list(look.handle),
            mass=0.05,
            contype=0,
            conaffinity=0,
        )
        lever.add_geom(
            name=f"{prefix}neck_{face}",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=[0, s * (t / 2 + LEVER_STANDOFF / 2 + 0.005), 0],
            quat=_axis_quat("y"),
            size=[0.011, LEVER_STANDOFF / 2 + 0.004, 0],
            rgba=list(look.handle),
            mass=0.05,
            contype=MOVING,
            conaffinity=0,
        )
        lever.add_geom(
            name=f"{prefix}bar_{face}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            pos=[hs * L / 2, y_bar, 0],
            quat=_axis_quat("x"),
            size=[LEVER_RADIUS, L / 2, 0],
            rgba=list(look.handle),
            mass=LEVER_BAR_MASS,
            contype=MOVING,
            conaffinity=0,
            friction=[1.0, 0.02, 0.002],
            condim=4,
            solref=[-30000.0, -300.0],  # as the gripper pads: a stiff steel bar
        )
        lever.add_site(name=f"{prefix}grasp_{face}", pos=[hs * L / 2, y_bar, 0])
        grasp_sites.append(f"{prefix}grasp_{face}")

    latch = mj.add_equality(
        name=f"{prefix}latch",
        type=mujoco.mjtEq.mjEQ_JOINT,
        name1=f"{prefix}hinge",
        data=np.zeros(12),
        active=spec.latch,
    )
    latch.solref = [0.005, 1.0]
    return DoorNames(
        prefix=prefix,
        spec=spec,
        frame_body=f"{prefix}frame",
        leaf_body=f"{prefix}leaf",
        hinge_joint=f"{prefix}hinge",
        lever_body=f"{prefix}lever",
        lever_joint=f"{prefix}lever",
        latch_equality=f"{prefix}latch",
        grasp_site_front=grasp_sites[0],
        grasp_site_back=grasp_sites[1],
        static_boxes=tuple(static),
    )


def _yaw_quat(yaw: float) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, np.array([0.0, 0.0, 1.0]), yaw)
    return q.tolist()


def _axis_quat(axis: str) -> list[float]:
    """Quaternion (wxyz) turning a geom's local z onto the given axis."""
    q = np.zeros(4)
    if axis == "x":
        mujoco.mju_axisAngle2Quat(q, np.array([0.0, 1.0, 0.0]), np.pi / 2)
    elif axis == "y":
        mujoco.mju_axisAngle2Quat(q, np.array([1.0, 0.0, 0.0]), np.pi / 2)
    else:
        q[:] = (1, 0, 0, 0)
    return q.tolist()


# MuJoCo names of the thesis's box lid (:func:`add_box_lid`); one per scene.
LID_BOX, LID_BODY, LID_HINGE, LID_GRASP = "lidbox", "lid", "lid_hinge", "lid_grasp"
LID_HANDLE_INSET = 0.03  # m, the lid's free edge to the handle bar's centre
LID_HANDLE_LENGTH = 0.05  # m
LID_HANDLE_STANDOFF = 0.035  # m, lid face to the bar's axis


def add_box_lid(mj: "mujoco.MjSpec", pos, yaw: float, size: float = 0.15) -> str:
    """The thesis's door-opening rig (§3.1, 4.2, Figs. 19 and 27): a ``size`` m box on a
    table, turned on its side so that its lid swings about a vertical hinge, with a
    small bar handle: a horizontal bar (19 mm, ``LID_HANDLE_LENGTH`` long) on two posts,
    ``LID_HANDLE_STANDOFF`` off the lid and centred ``LID_HANDLE_INSET`` from its free
    edge, so the grasp is ``size - LID_HANDLE_INSET`` (0.12 m) from the hinge. No latch;
    the hinge has a little friction and damping.

    Frame as for doors: ``y`` points to the side the lid opens towards (the box's open
    side faces it), the hinge is on the left seen from there. Returns the hinge joint's
    name.
    """
    s = size
    body = mj.worldbody.add_body(name=LID_BOX, pos=list(pos), quat=_yaw_quat(yaw))
    grey = [0.7, 0.72, 0.75, 1]
    wall = 0.006
    for name, center, half in (
        ("back", (0, -s + wall / 2, s / 2), (s / 2, wall / 2, s / 2)),
        ("bottom", (0, -s / 2, wall / 2), (s / 2, s / 2, wall / 2)),
        ("top", (0, -s / 2, s - wall / 2), (s / 2, s / 2, wall / 2)),
        ("side_l", (s / 2 - wall / 2, -s / 2, s / 2), (wall / 2, s / 2, s / 2)),
        ("side_r", (-s / 2 + wall / 2, -s / 2, s / 2), (wall / 2, s / 2, s / 2)),
    ):
        body.add_geom(
            name=f"{LID_BOX}_{name}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(center), size=list(half),
            rgba=grey, contype=STATIC, conaffinity=0,
        )
    lid = body.add_body(name=LID_BODY, pos=[s / 2, 0, 0])
    hinge = lid.add_joint(
        name=LID_HINGE, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, -1], range=[0, OPEN_LIMIT],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE, armature=0.001,
    )
    hinge.damping[0] = 0.2
    hinge.frictionloss = 0.05
    red = [0.85, 0.3, 0.2, 1]
    lid.add_geom(
        name=LID_BODY, type=mujoco.mjtGeom.mjGEOM_BOX, pos=[-s / 2, -wall / 2, s / 2],
        size=[s / 2, wall / 2, s / 2 - 0.002], rgba=red, mass=0.2, contype=MOVING, conaffinity=0,
    )
    x_bar, y_bar, z_bar = -s + LID_HANDLE_INSET, LID_HANDLE_STANDOFF, s / 2
    dark = [0.2, 0.2, 0.2, 1]
    for k, dx in enumerate((-1.0, 1.0)):
        lid.add_geom(
            name=f"lid_post_{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, quat=_axis_quat("y"),
            pos=[x_bar + dx * (LID_HANDLE_LENGTH / 2 - 0.005), y_bar / 2, z_bar], size=[0.005, y_bar / 2, 0],
            rgba=dark, mass=0.01, contype=MOVING, conaffinity=0,
        )
    lid.add_geom(
        name="lid_handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, quat=_axis_quat("x"), pos=[x_bar, y_bar, z_bar],
        size=[LEVER_RADIUS, LID_HANDLE_LENGTH / 2 - LEVER_RADIUS, 0], rgba=dark, mass=0.03, contype=MOVING,
        conaffinity=0, friction=[1.0, 0.02, 0.002], condim=4, solref=[-30000.0, -300.0],
    )
    lid.add_site(name=LID_GRASP, pos=[x_bar, y_bar, z_bar])
    return LID_HINGE
