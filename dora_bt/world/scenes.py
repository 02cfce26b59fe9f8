"""The scenes of thesis §3.1, plus a seeded random room.

* ``workshop``: a square room (8 x 8 m) with a table and one door (thesis Fig. 25);
* ``door-detect``: the workshop without the table and with a second door of another
  look on the opposite wall (Fig. 26);
* ``door-opening``: the thesis's box with a vertical lid on a table (Fig. 27), next to
  the workshop's door;
* ``random``: a room with one door whose spec and look are drawn from a seed;
* ``kitchen``: the workshop's room with a counter of drawers and cabinet doors against the
  south wall (:mod:`dora_bt.world.kitchen`), drawn from a seed, one front the target;
* ``mixed``: the seed chooses the kind of target among ``MIXED_KINDS`` (a door, a cabinet
  door, a drawer, the box lid) and the scene that has it: the ``random`` room for a door,
  the ``kitchen`` with a target of that kind, the ``door-opening`` scene for the lid
  (:func:`resolve_scene`). ``random`` stays a room with a door: the clean campaign and
  ``bench doors`` are measured on it.

Every room has a corridor behind its door wall, so that push doors open into free space.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import numpy as np

import mujoco

from ..errors import UnknownName
from .door import (
    MOVING,
    ROBOT,
    STATIC,
    UNMAPPED,
    WALL_THICKNESS,
    DoorLook,
    DoorNames,
    DoorSpec,
    _RANGES,
    add_box_lid,
    add_door_assembly,
)
from .injection import add_fault_bodies
from .kitchen import COUNTER_DEPTH, KitchenNames, add_kitchen_counter, random_kitchen
from .robot import add_robot

SCENES = ("workshop", "door-detect", "door-opening", "random", "kitchen", "mixed")
MIXED_KINDS = ("door", "cabinet_door", "drawer", "lid")  # the mixed scene's targets, one drawn per seed


def mixed_kind(seed: int | None) -> str:
    """The kind of target the ``mixed`` scene of ``seed`` has, each of ``MIXED_KINDS`` as likely."""
    return MIXED_KINDS[int(np.random.default_rng([13, seed or 0]).integers(len(MIXED_KINDS)))]


def resolve_scene(name: str, seed: int | None, cabinet: tuple = ()) -> tuple[str, tuple]:
    """``(scene, cabinet)`` as built: the ``mixed`` scene of ``seed`` becomes the scene that
    has its kind of target (a kitchen front's kind goes in as a ``cabinet`` field); any
    other scene is itself. Cheap: nothing is built."""
    if name != "mixed":
        return name, tuple(cabinet)
    if cabinet:
        raise UnknownName("scene with cabinets", name, ("kitchen",))
    kind = mixed_kind(seed)
    if kind == "door":
        return "random", ()
    if kind == "lid":
        return "door-opening", ()
    return "kitchen", (("kind", kind),)


@dataclass(frozen=True)
class Scene:
    """A compiled scene: the model, its doors (the first is the mission's) and the
    default base pose (x, y, yaw) 3 m in front of the first door, facing it."""

    name: str
    model: mujoco.MjModel
    doors: tuple[DoorNames, ...]
    start: tuple[float, float, float]
    seed: int | None = None
    kitchen: KitchenNames | None = None  # the kitchen scene's counter (its target front is the mission's)

    @property
    def door(self) -> DoorNames:
        return self.doors[0]


_COMPILED: dict[tuple, Scene] = {}


def cached_scene(name: str, door: DoorSpec | None = None, seed: int | None = None, look: DoorLook | None = None,
                 faults: tuple = (), cabinet: tuple = ()) -> Scene:
    """:func:`build_scene`, compiled once per (scene, door, seed) in this process; each call
    returns the scene with a copy of the compiled model, since the robot writes some model
    fields (the gripper's force range), so that nothing is shared between two worlds."""
    key = (name, door, seed, look, tuple(faults), tuple(cabinet))
    if key not in _COMPILED:
        _COMPILED[key] = build_scene(name, door=door, seed=seed, look=look, faults=faults, cabinet=cabinet)
    scene = _COMPILED[key]
    return dataclasses.replace(scene, model=copy.deepcopy(scene.model))


def build_scene(name: str, door: DoorSpec | None = None, seed: int | None = None, look: DoorLook | None = None,
                faults: tuple = (), cabinet: tuple = ()) -> Scene:
    """Build and compile scene ``name``; ``door`` overrides the scene's (first) door, ``look``
    its colours; ``faults`` that need a body of their own (an obstacle) get it; ``cabinet``
    ((field, value) pairs, ``--cabinet``) sets fields of the kitchen's target front."""
    if name not in SCENES:
        raise UnknownName("scene", name, SCENES)
    if name == "mixed":
        name, cabinet = resolve_scene(name, seed, cabinet)
    if cabinet and name != "kitchen":
        raise UnknownName("scene with cabinets", name, ("kitchen",))
    rng = np.random.default_rng(seed)
    mj = mujoco.MjSpec()
    mj.compiler.degree = False
    mj.modelname = name
    _set_options(mj)
    half = 4.0  # room half-size, m
    looks = [DoorLook()]
    specs = [door or DoorSpec()]
    table = name == "workshop" or name == "door-opening"
    if name == "door-detect":
        looks.append(DoorLook(leaf=(0.80, 0.80, 0.76, 1.0), casing=(0.35, 0.25, 0.18, 1.0), handle=(0.15, 0.15, 0.15, 1.0)))
        specs.append(DoorSpec(width=0.8, hinge="right"))
    if name == "random":
        half = float(rng.uniform(3.6, 4.6))
        if door is None:
            specs[0] = random_door_spec(rng)
        looks[0] = random_look(rng)
    if look is not None:
        looks[0] = look
    _add_floor_and_lights(mj, half)
    doors = []
    # The first door is in the north wall (y = +half), the second in the south wall.
    for i, (spec, look) in enumerate(zip(specs, looks)):
        north = i == 0
        y_wall = half + WALL_THICKNESS / 2 if north else -(half + WALL_THICKNESS / 2)
        into_room = np.pi if north else 0.0  # yaw turning y_D (the opening side) into the room
        yaw = into_room if spec.opens == "pull" else into_room + np.pi
        x = 0.0 if name != "random" else float(rng.uniform(-1.5, 1.5))
        if i == 0:
            placed = ((x, y_wall, 0.0), yaw)
        doors.append(
            add_door_assembly(mj, spec, look, f"door{i}_", (x, y_wall, 0.0), yaw, wall_length=2 * half + 2 * WALL_THICKNESS)
        )
    _add_walls(mj, half, north_has_door=True, south_has_door=len(specs) > 1)
    if table:
        _add_table(mj, (-2.4, -1.2), size=(1.6, 0.8, 0.75))
    counter = None
    if name == "kitchen":
        # The counter against the south wall, its fronts facing north (y_K = world +y).
        spec = random_kitchen(np.random.default_rng([7, seed or 0]), overrides=dict(cabinet))
        x0 = float(rng.uniform(-1.0, 1.0))
        counter = add_kitchen_counter(mj, spec, (x0, -half + COUNTER_DEPTH, 0.0), yaw=0.0)
    if name == "door-opening":
        # The lid 5 cm behind the table's front edge (y = 2.25), opening towards -y.
        add_box_lid(mj, (1.6, 2.30, 0.75), yaw=np.pi)
        _add_table(mj, (1.6, 2.6), size=(1.2, 0.7, 0.75))
    add_robot(mj)
    if faults:
        add_fault_bodies(mj, tuple(faults), specs[0], placed[0], placed[1], UNMAPPED, MOVING | ROBOT)
    model = mj.compile()
    d0 = doors[0]
    x0 = model.body(d0.frame_body).pos
    start = (float(x0[0]), float(x0[1] - WALL_THICKNESS / 2 - 3.0), float(np.pi / 2))
    if counter is not None:  # 2 m in front of the target front, facing it
        p = model.site(counter.target.grasp_site).pos + model.body(counter.target.body).pos
        xy = np.array(model.body(counter.frame_body).pos[:2]) + p[:2]
        start = (float(xy[0]), float(xy[1] + 2.0), float(-np.pi / 2))
    return Scene(name=name, model=model, doors=tuple(doors), start=start, seed=seed, kitchen=counter)


def random_door_spec(rng: np.random.Generator) -> DoorSpec:
    """A door drawn uniformly from the DoorSpec ranges (moderate hinge loads)."""
    pick = lambda key, lo=None, hi=None: float(rng.uniform(lo if lo is not None else _RANGES[key][0], hi if hi is not None else _RANGES[key][1]))
    return DoorSpec(
        width=pick("width"),
        height=pick("height"),
        thickness=pick("thickness", 0.035, 0.05),
        mass=pick("mass", 10.0, 35.0),
        hinge=str(rng.choice(["left", "right"])),
        opens=str(rng.choice(["pull", "push"])),
        handle_height=pick("handle_height"),
        handle_length=pick("handle_length", 0.11, 0.15),
        damping=pick("damping", 0.5, 4.0),
        friction=pick("friction", 0.0, 1.0),
        closer=pick("closer", 0.0, 4.0),
        latch=True,
        release_angle=pick("release_angle", 0.25, 0.45),
    )


def random_look(rng: np.random.Generator) -> DoorLook:
    def colour(lo, hi):
        return tuple(float(c) for c in rng.uniform(lo, hi, 3)) + (1.0,)

    return DoorLook(
        wall=colour(0.70, 0.92),
        casing=colour(0.3, 1.0),
        leaf=colour(0.15, 0.85),
        handle=colour(0.1, 0.8),
    )


def _set_options(mj: mujoco.MjSpec) -> None:
    # 400 Hz: four physics steps per 100 Hz control step. The stiffest element, the
    # 30 kN/m pad contact on a ~0.13 kg finger (period ~13 ms), keeps >5 steps a period.
    mj.option.timestep = 0.0025
    mj.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    mj.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    mj.option.impratio = 10.0
    # One 640x480 buffer without multisampling: software GL pays per pixel and per sample.
    mj.visual.global_.offwidth = 640
    mj.visual.global_.offheight = 480
    mj.visual.quality.offsamples = 0
    mj.visual.quality.shadowsize = 2048
    mj.stat.extent = 6.0


def _add_floor_and_lights(mj: mujoco.MjSpec, half: float) -> None:
    tex = mj.add_texture(
        name="floor_tex",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.45, 0.45, 0.47],
        rgb2=[0.50, 0.50, 0.52],
        width=256,
        height=256,
    )
    mat = mj.add_material(name="floor_mat", texrepeat=[8, 8])
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    mj.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[half + 4, half + 4, 0.1],
        material="floor_mat",
        contype=STATIC,
        conaffinity=0,
    )
    mj.worldbody.add_light(pos=[0, 0, 3.2], dir=[0, 0, -1], diffuse=[0.6, 0.6, 0.6], castshadow=False)
    mj.worldbody.add_light(pos=[0, half + 2, 3.0], dir=[0, -0.3, -1], diffuse=[0.3, 0.3, 0.3], castshadow=False)
    mj.worldbody.add_light(type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, dir=[0.3, 0.5, -1], diffuse=[0.35, 0.35, 0.35], castshadow=True)


def _add_walls(mj: mujoco.MjSpec, half: float, north_has_door: bool, south_has_door: bool) -> None:
    """East/west walls, the south wall (unless a door assembly stands there) and a
    corridor 3 m deep behind the north wall."""
    t, h = WALL_THICKNESS, 2.6
    rgba = [0.86, 0.84, 0.80, 1]

    def wall(name, center, half_size):
        mj.worldbody.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(center),
            size=list(half_size),
            rgba=rgba,
            contype=STATIC,
            conaffinity=0,
        )

    corridor = 3.0
    span_y = (-half - t, half + t + corridor + t)
    cy, hy = (span_y[0] + span_y[1]) / 2, (span_y[1] - span_y[0]) / 2
    wall("wall_east", (half + t / 2, cy, h / 2), (t / 2, hy, h / 2))
    wall("wall_west", (-half - t / 2, cy, h / 2), (t / 2, hy, h / 2))
    wall("corridor_end", (0, half + t + corridor + t / 2, h / 2), (half, t / 2, h / 2))
    if not south_has_door:
        wall("wall_south", (0, -half - t / 2, h / 2), (half, t / 2, h / 2))
    else:
        wall("south_end", (0, -half - t - corridor - t / 2, h / 2), (half, t / 2, h / 2))
        wall("south_east", (half + t / 2, -half - t - corridor / 2, h / 2), (t / 2, corridor / 2 + t, h / 2))
        wall("south_west", (-half - t / 2, -half - t - corridor / 2, h / 2), (t / 2, corridor / 2 + t, h / 2))


def _add_table(mj: mujoco.MjSpec, xy, size) -> None:
    lx, ly, h = size
    body = mj.worldbody.add_body(name=f"table_{len(mj.bodies)}", pos=[xy[0], xy[1], 0])
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0, h - 0.02],
        size=[lx / 2, ly / 2, 0.02],
        rgba=[0.55, 0.42, 0.3, 1],
        contype=STATIC,
        conaffinity=0,
    )
    for sx in (-1, 1):
        for sy in (-1, 1):
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[sx * (lx / 2 - 0.04), sy * (ly / 2 - 0.04), (h - 0.04) / 2],
                size=[0.03, 0.03, (h - 0.04) / 2],
                rgba=[0.3, 0.3, 0.3, 1],
                contype=STATIC,
                conaffinity=0,
            )
