"""Kitchen cabinets: a counter of base units with drawers and hinged cabinet doors, built
with MjSpec (the ``kitchen`` scene, :func:`dora_bt.world.scenes.build_scene`).

Counter frame ``K`` (as a door's frame ``D``, :mod:`dora_bt.world.door`): origin on the
floor at the middle of the counter, in the plane of the carcass's front edges; ``y_K``
points out of the counter into the room, ``z_K`` up, ``x_K = y_K x z_K`` along the
counter: seen from the room (looking along ``-y_K``), ``+x_K`` is on the viewer's left.

Every front overlays the carcass (``FRONT_GAP`` off its edges, ``FRONT_T`` thick) with
``SEAM`` m between neighbouring fronts; the carcass behind the seams is dark, the fronts
are coloured, so that the seams frame each front in the wrist camera's image. Each front
has a bar handle on two posts (a 19 mm bar, ``HANDLE_STANDOFF`` off the front's face).

* A drawer (:class:`CabinetSpec` ``kind="drawer"``) slides out along ``+y_K`` on a slide
  joint (its travel is the joint's range; friction and damping on the joint), its tray
  behind the front for the eye only. Its handle is centred on the front.
* A cabinet door (``kind="cabinet_door"``) turns about a vertical hinge at one vertical
  edge of its front (``hinge="left"``: the edge on the viewer's left, seen from the room,
  as for doors), its axis on the front's outer face, angle >= 0 opening towards the room,
  up to ``DOOR_OPEN_LIMIT``. No latch (a cabinet's magnetic catch is not modelled). The
  handle is horizontal, near the free edge at the front's top.
* Wall cabinets (``mount="wall"``): a row of cabinet doors hung on the wall above the
  worktop, ``WALL_DEPTH`` deep (their faces ``WALL_SETBACK`` behind the base units'), the
  handle near the free edge at the door's bottom, where a standing person reaches it.

The moving parts touch the robot only (``MOVING``, as door leaves), not the carcass they
move in; the joints' limits stand for the runners' and the hinges' stops.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

import mujoco

from ..errors import InvalidSpec, UnknownName
from .door import LEVER_RADIUS, MOVING, STATIC, _axis_quat, _yaw_quat

KINDS = ("drawer", "cabinet_door")
COUNTER_DEPTH = 0.6  # m, carcass front edge to the wall
COUNTER_HEIGHT = 0.9  # m, the worktop's top
WORKTOP_T = 0.03  # m
WORKTOP_OVERHANG = 0.02  # m beyond the fronts
PLINTH = 0.1  # m, the kick board's height
PANEL_T = 0.018  # m, carcass panels
FRONT_T = 0.019  # m, fronts
FRONT_GAP = 0.002  # m, carcass edge to a front's back face
SEAM = 0.008  # m between fronts
HANDLE_STANDOFF = 0.04  # m, front face to the bar's axis
HANDLE_FROM_EDGE = 0.035  # m, a cabinet door's free edge to the end of its handle
HANDLE_FROM_TOP = 0.06  # m, a cabinet door's top edge to its handle's axis
DOOR_OPEN_LIMIT = math.radians(110.0)  # rad, a cabinet hinge's stop
FRONT_TOP = COUNTER_HEIGHT - WORKTOP_T - SEAM / 2  # m, the fronts' top edge under the worktop
MOUNTS = ("base", "wall")
WALL_DEPTH = 0.35  # m, a wall cabinet's carcass, wall to front edge
WALL_SETBACK = COUNTER_DEPTH - WALL_DEPTH  # m, the wall cabinets' fronts behind the base units'
WALL_MIN_BOTTOM = COUNTER_HEIGHT + 0.45  # m: a wall cabinet's lowest bottom edge, over the worktop
WALL_MAX_TOP = 2.3  # m, a wall cabinet's highest top edge
HANDLE_FROM_BOTTOM = 0.06  # m, a wall cabinet door's bottom edge to its handle's axis

# Ranges of the fields (low, high), inclusive; some depend on the kind (_KIND_RANGES).
_RANGES = {
    "width": (0.3, 0.9),
    "height": (0.12, 1.6),
    "bottom": (0.05, 1.5),
    "travel": (0.3, 0.45),
    "handle_length": (0.08, 0.3),
    "mass": (0.5, 10.0),
    "damping": (0.0, 30.0),
    "friction": (0.0, 10.0),
}
_KIND_RANGES = {
    "drawer": {"width": (0.3, 0.9), "height": (0.12, 0.4)},
    "cabinet_door": {"width": (0.3, 0.6), "height": (0.4, 1.6)},
}


@dataclass(frozen=True)
class CabinetSpec:
    """One front of the counter: a drawer or a cabinet door. Lengths in m, mass in kg.

    ``width`` x ``height`` is the front's size, ``bottom`` its lower edge above the floor.
    ``travel`` (drawers): how far it slides out. ``hinge`` (cabinet doors): ``"left"`` or
    ``"right"`` seen from the room. ``damping`` is the joint's viscous damping (N s/m for a
    drawer, N m s/rad for a door), ``friction`` its dry friction (N, N m). ``mount``:
    ``"base"`` (under the worktop) or ``"wall"`` (a wall cabinet's door, above it).
    """

    kind: str = "drawer"
    width: float = 0.5
    height: float = 0.2
    bottom: float = 0.65
    hinge: str = "left"
    travel: float = 0.4
    handle_length: float = 0.16
    mass: float = 3.0
    damping: float = 5.0
    friction: float = 2.0
    mount: str = "base"

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InvalidSpec("CabinetSpec", "kind", self.kind, "'drawer' or 'cabinet_door'")
        if self.mount not in MOUNTS:
            raise InvalidSpec("CabinetSpec", "mount", self.mount, "'base' or 'wall'")
        for name, (lo, hi) in {**_RANGES, **_KIND_RANGES[self.kind]}.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
                raise InvalidSpec("CabinetSpec", name, value, f"a number in [{lo}, {hi}] for a {self.kind}")
        if self.hinge not in ("left", "right"):
            raise InvalidSpec("CabinetSpec", "hinge", self.hinge, "'left' or 'right'")
        if self.handle_length > self.width - 2 * HANDLE_FROM_EDGE:
            raise InvalidSpec("CabinetSpec", "handle_length", self.handle_length,
                              f"a handle that fits the {self.width:.2f} m front (<= width - {2 * HANDLE_FROM_EDGE} m)")
        if self.mount == "wall":
            if self.kind != "cabinet_door":
                raise InvalidSpec("CabinetSpec", "kind", self.kind, "'cabinet_door' on the wall (mount=wall)")
            if self.bottom < WALL_MIN_BOTTOM - 1e-9:
                raise InvalidSpec("CabinetSpec", "bottom", self.bottom,
                                  f"a wall cabinet over the worktop (bottom >= {WALL_MIN_BOTTOM:.2f} m)")
            if self.bottom + self.height > WALL_MAX_TOP + 1e-9:
                raise InvalidSpec("CabinetSpec", "height", self.height,
                                  f"a wall cabinet under {WALL_MAX_TOP} m (bottom + height <= {WALL_MAX_TOP} m)")
        elif self.bottom + self.height > FRONT_TOP + 1e-9:
            raise InvalidSpec("CabinetSpec", "height", self.height,
                              f"a front under the worktop (bottom + height <= {FRONT_TOP:.3f} m; mount=wall above it)")
        if self.bottom < PLINTH - 1e-9:
            raise InvalidSpec("CabinetSpec", "bottom", self.bottom, f"above the plinth (>= {PLINTH} m)")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    def with_overrides(self, overrides: dict[str, str]) -> "CabinetSpec":
        """A copy with fields set from strings (``--cabinet key=value``), parsed by type."""
        kwargs = {}
        types = {f.name: f.type for f in dataclasses.fields(self)}
        for key, text in overrides.items():
            if key not in types:
                raise UnknownName("cabinet field", key, self.field_names())
            if types[key] in (float, "float"):
                try:
                    kwargs[key] = float(text)
                except ValueError:
                    raise InvalidSpec("CabinetSpec", key, text, "a number") from None
            else:
                kwargs[key] = text
        return dataclasses.replace(self, **kwargs)

    @property
    def hinge_sign(self) -> float:
        """+1 for a left hinge (at ``+x_K`` of the front), -1 for right."""
        return 1.0 if self.hinge == "left" else -1.0

    @property
    def handle_height(self) -> float:
        """m above the floor of the handle's axis."""
        if self.kind == "drawer":
            return self.bottom + self.height / 2
        if self.mount == "wall":
            return self.bottom + HANDLE_FROM_BOTTOM
        return self.bottom + self.height - HANDLE_FROM_TOP

    @property
    def radius(self) -> float:
        """A cabinet door's hinge axis to its handle's middle (m); inf for a drawer."""
        if self.kind == "drawer":
            return math.inf
        return self.width - HANDLE_FROM_EDGE - self.handle_length / 2


@dataclass(frozen=True)
class KitchenLook:
    """Colours (RGBA) of the counter: fronts, carcass (seen in the seams), worktop, handles."""

    front: tuple = (0.85, 0.83, 0.78, 1.0)
    carcass: tuple = (0.12, 0.12, 0.13, 1.0)
    worktop: tuple = (0.35, 0.3, 0.27, 1.0)
    handle: tuple = (0.7, 0.7, 0.73, 1.0)


@dataclass(frozen=True)
class KitchenSpec:
    """The counter: its fronts, the ``x_K`` of each front's centre (m), and which front is
    the mission's target (index into ``fronts``)."""

    fronts: tuple[CabinetSpec, ...]
    xs: tuple[float, ...]
    target: int
    look: KitchenLook = KitchenLook()

    def __post_init__(self):
        if not self.fronts or len(self.fronts) != len(self.xs):
            raise InvalidSpec("KitchenSpec", "fronts", len(self.fronts), "one x per front, at least one front")
        if not 0 <= self.target < len(self.fronts):
            raise InvalidSpec("KitchenSpec", "target", self.target, f"an index in [0, {len(self.fronts) - 1}]")

    @property
    def target_spec(self) -> CabinetSpec:
        return self.fronts[self.target]

    @property
    def length(self) -> float:
        """The counter's length (m): every front, with a seam on each side."""
        lo = min(x - f.width / 2 for x, f in zip(self.xs, self.fronts))
        hi = max(x + f.width / 2 for x, f in zip(self.xs, self.fronts))
        return hi - lo + 2 * SEAM


@dataclass(frozen=True)
class CabinetNames:
    """MuJoCo names of one built front."""

    spec: CabinetSpec
    index: int
    body: str
    joint: str
    handle_geom: str
    grasp_site: str  # the middle of the handle's bar (its axis)
    front_geom: str


@dataclass(frozen=True)
class KitchenNames:
    spec: KitchenSpec
    frame_body: str
    fronts: tuple[CabinetNames, ...] = field(default=())

    @property
    def target(self) -> CabinetNames:
        return self.fronts[self.spec.target]


def add_kitchen_counter(mj: "mujoco.MjSpec", kitchen: KitchenSpec, pos, yaw: float, prefix: str = "kitchen_") -> KitchenNames:
    """Add the counter (carcass, worktop, fronts) with frame ``K`` at ``pos``/``yaw`` (``yaw``
    turns ``y_K`` from world +y about world z)."""
    look = kitchen.look
    frame = mj.worldbody.add_body(name=f"{prefix}frame", pos=list(pos), quat=_yaw_quat(yaw))
    length = kitchen.length
    lo = min(x - f.width / 2 for x, f in zip(kitchen.xs, kitchen.fronts)) - SEAM
    x_mid = lo + length / 2

    def box(name, center, half, rgba, collide=True):
        frame.add_geom(name=f"{prefix}{name}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(center), size=list(half),
                       rgba=list(rgba), contype=STATIC if collide else 0, conaffinity=0)

    d = COUNTER_DEPTH
    body_h = COUNTER_HEIGHT - WORKTOP_T
    # The carcass: a dark box recessed 2 mm behind the fronts' backs, hollow where fronts
    # move (collisions: only the robot meets it, and only from the front).
    box("carcass_back", (x_mid, -d + PANEL_T / 2, body_h / 2), (length / 2, PANEL_T / 2, body_h / 2), look.carcass)
    box("carcass_face", (x_mid, -0.01, body_h / 2), (length / 2, 0.01, body_h / 2), look.carcass, collide=False)
    box("plinth", (x_mid, -0.05, PLINTH / 2), (length / 2, 0.05, PLINTH / 2), look.carcass)
    box("carcass_l", (lo + length - PANEL_T / 2, -d / 2, body_h / 2), (PANEL_T / 2, d / 2, body_h / 2), look.carcass)
    box("carcass_r", (lo + PANEL_T / 2, -d / 2, body_h / 2), (PANEL_T / 2, d / 2, body_h / 2), look.carcass)
    over = WORKTOP_OVERHANG + FRONT_GAP + FRONT_T
    box("worktop", (x_mid, (over - d) / 2, COUNTER_HEIGHT - WORKTOP_T / 2),
        (length / 2 + 0.01, (d + over) / 2, WORKTOP_T / 2), look.worktop)
    # A static block standing for the carcass behind the fronts on the robot's map (the
    # fronts themselves are moving parts): from the carcass edge 0.05 m in.
    box("carcass_map", (x_mid, -0.3, body_h / 2), (length / 2 - PANEL_T, 0.25, body_h / 2 - 0.01),
        look.carcass, collide=True)
    wall = [(f, x) for f, x in zip(kitchen.fronts, kitchen.xs) if f.mount == "wall"]
    if wall:
        # The wall cabinets' carcass: dark, hollow behind the doors, hung on the wall.
        w_lo = min(x - f.width / 2 for f, x in wall) - SEAM
        w_hi = max(x + f.width / 2 for f, x in wall) + SEAM
        z_lo = min(f.bottom for f, _ in wall) - SEAM / 2
        z_hi = max(f.bottom + f.height for f, _ in wall) + SEAM / 2
        wx, wz = (w_lo + w_hi) / 2, (z_lo + z_hi) / 2
        half_x, half_z = (w_hi - w_lo) / 2, (z_hi - z_lo) / 2
        y0 = -WALL_SETBACK
        box("wall_back", (wx, -d + PANEL_T / 2, wz), (half_x, PANEL_T / 2, half_z), look.carcass)
        box("wall_face", (wx, y0 - 0.01, wz), (half_x, 0.01, half_z), look.carcass, collide=False)
        box("wall_top", (wx, (y0 - d) / 2, z_hi - PANEL_T / 2), (half_x, (d + y0) / 2, PANEL_T / 2), look.carcass)
        box("wall_bottom", (wx, (y0 - d) / 2, z_lo + PANEL_T / 2), (half_x, (d + y0) / 2, PANEL_T / 2), look.carcass)
        for side, xs_ in (("l", w_hi - PANEL_T / 2), ("r", w_lo + PANEL_T / 2)):
            box(f"wall_side_{side}", (xs_, (y0 - d) / 2, wz), (PANEL_T / 2, (d + y0) / 2, half_z), look.carcass)
    fronts = []
    for i, (spec, x) in enumerate(zip(kitchen.fronts, kitchen.xs)):
        fronts.append(_add_front(frame, spec, x, f"{prefix}{i}_", i, look))
    return KitchenNames(spec=kitchen, frame_body=f"{prefix}frame", fronts=tuple(fronts))


def _add_front(frame, spec: CabinetSpec, x: float, prefix: str, index: int, look: KitchenLook) -> CabinetNames:
    w, h, t = spec.width, spec.height, FRONT_T
    y_back = -WALL_SETBACK if spec.mount == "wall" else 0.0  # the carcass's front edge, K frame
    y_face = y_back + FRONT_GAP + t  # the front's outer face, K frame
    hard = dict(friction=[1.0, 0.02, 0.002], condim=4, solref=[-30000.0, -300.0])
    if spec.kind == "drawer":
        body = frame.add_body(name=f"{prefix}drawer", pos=[x, y_back, spec.bottom])
        joint = body.add_joint(name=f"{prefix}slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 1.0, 0.0],
                               range=[0.0, spec.travel], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                               frictionloss=spec.friction, armature=0.5)
        joint.damping[0] = spec.damping
        joint.solref_limit = [0.04, 1.0]  # the runners' rubber end stops: softer than MuJoCo's default 0.02 s
        x_front = 0.0  # the front's centre in the body frame
        # The tray, for the eye: sides and bottom behind the front.
        tray_d, tray_h = min(spec.travel + 0.08, COUNTER_DEPTH - 0.06), max(h - 0.06, 0.06)
        for side, sx in (("l", 1.0), ("r", -1.0)):
            body.add_geom(name=f"{prefix}tray_{side}", type=mujoco.mjtGeom.mjGEOM_BOX,
                          pos=[sx * (w / 2 - 0.04), FRONT_GAP - tray_d / 2, 0.02 + tray_h / 2],
                          size=[0.006, tray_d / 2, tray_h / 2], rgba=list(look.front), mass=0.2, contype=0, conaffinity=0)
        body.add_geom(name=f"{prefix}tray_bottom", type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=[0.0, FRONT_GAP - tray_d / 2, 0.02], size=[w / 2 - 0.04, tray_d / 2, 0.006],
                      rgba=list(look.front), mass=0.3, contype=0, conaffinity=0)
        z_handle = h / 2
        x_handle = 0.0
    else:
        hs = spec.hinge_sign
        body = frame.add_body(name=f"{prefix}door", pos=[x + hs * w / 2, y_face, spec.bottom])
        joint = body.add_joint(name=f"{prefix}hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, -hs],
                               range=[0.0, DOOR_OPEN_LIMIT], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                               frictionloss=spec.friction, armature=0.01)
        joint.damping[0] = spec.damping
        x_front = -hs * w / 2
        z_handle = spec.handle_height - spec.bottom  # near the top, on a wall cabinet near the bottom
        x_handle = -hs * (w - HANDLE_FROM_EDGE - spec.handle_length / 2)
    y0 = FRONT_GAP + t / 2 if spec.kind == "drawer" else -t / 2  # the front's centre, body frame
    body.add_geom(name=f"{prefix}front", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[x_front, y0, h / 2],
                  size=[w / 2, t / 2, h / 2], rgba=list(look.front), mass=spec.mass, contype=MOVING, conaffinity=0)
    y_bar = y0 + t / 2 + HANDLE_STANDOFF
    L = spec.handle_length
    for k, dx in enumerate((-1.0, 1.0)):
        body.add_geom(name=f"{prefix}post_{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, quat=_axis_quat("y"),
                      pos=[x_handle + dx * (L / 2 - 0.008), y0 + t / 2 + HANDLE_STANDOFF / 2, z_handle],
                      size=[0.006, HANDLE_STANDOFF / 2, 0], rgba=list(look.handle), mass=0.02,
                      contype=MOVING, conaffinity=0)
    body.add_geom(name=f"{prefix}handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, quat=_axis_quat("x"),
                  pos=[x_handle, y_bar, z_handle], size=[LEVER_RADIUS, L / 2 - LEVER_RADIUS, 0],
                  rgba=list(look.handle), mass=0.1, contype=MOVING, conaffinity=0, **hard)
    body.add_site(name=f"{prefix}grasp", pos=[x_handle, y_bar, z_handle])
    return CabinetNames(spec=spec, index=index, body=body.name, joint=joint.name, handle_geom=f"{prefix}handle",
                        grasp_site=f"{prefix}grasp", front_geom=f"{prefix}front")


# -- random kitchens ------------------------------------------------------------------

REACHABLE_HANDLE = (0.4, 0.86)  # m: the handle heights a base unit's target may have (the arm's comfortable band)
WALL_TARGET_SHARE = 0.5  # of the cabinet-door targets, the share on the wall


def _unit(rng: np.random.Generator, kind: str, width: float, hinge: str | None = None) -> list[CabinetSpec]:
    """The fronts of one base unit of ``width`` (m), top to bottom: a drawer stack, or a
    drawer over a cabinet door."""
    w = width - SEAM
    top = FRONT_TOP
    bottom = PLINTH + SEAM / 2
    span = top - bottom
    physics = lambda: dict(mass=float(rng.uniform(1.5, 4.0)), damping=float(rng.uniform(3.0, 12.0)),
                           friction=float(rng.uniform(1.0, 4.0)), travel=float(rng.uniform(0.3, 0.45)))
    handle = lambda ww: float(min(rng.uniform(0.12, 0.3), ww - 2 * HANDLE_FROM_EDGE))
    drawer_h = float(rng.uniform(0.15, 0.2))
    if kind == "drawers":
        n = 3
        h_rest = (span - drawer_h - (n - 1) * SEAM) / (n - 1)
        heights = [drawer_h] + [h_rest] * (n - 1)
        fronts, z = [], top
        for hh in heights:
            fronts.append(CabinetSpec(kind="drawer", width=w, height=hh, bottom=z - hh, handle_length=handle(w),
                                      **physics()))
            z -= hh + SEAM
        return fronts
    door_h = span - drawer_h - SEAM
    drawer = CabinetSpec(kind="drawer", width=w, height=drawer_h, bottom=top - drawer_h, handle_length=handle(w),
                         **physics())
    hw = min(rng.uniform(0.1, 0.16), w - 2 * HANDLE_FROM_EDGE - 0.05)
    door = CabinetSpec(kind="cabinet_door", width=w, height=door_h, bottom=bottom, hinge=hinge or "left",
                       handle_length=float(hw), mass=float(rng.uniform(1.5, 4.0)),
                       damping=float(rng.uniform(0.1, 0.6)), friction=float(rng.uniform(0.05, 0.3)))
    return [drawer, door]


def random_kitchen(rng: np.random.Generator, kind: str | None = None, overrides: dict | None = None,
                   look: KitchenLook | None = None) -> KitchenSpec:
    """A counter of 4-5 units (drawer stacks and drawer-over-door units, 0.4-0.6 m wide, doors
    hinged left or right), colours drawn from ``rng``, and a target among the fronts whose
    handles are at ``REACHABLE_HANDLE`` heights: a drawer or a cabinet door, half and half, or
    of ``kind``. Over the units hang wall cabinets, one door each; ``WALL_TARGET_SHARE`` of
    the cabinet-door targets are one of them (handles at 1.41-1.56 m). ``overrides``
    (``--cabinet key=value``, strings or values) set fields of the target front (``kind``
    picks the target's kind, ``mount`` base or wall; a ``width`` sets its unit's)."""
    overrides = dict(overrides or {})
    kind = overrides.pop("kind", kind)
    mount = overrides.pop("mount", None)
    if mount is not None and mount not in MOUNTS:
        raise InvalidSpec("CabinetSpec", "mount", mount, "'base' or 'wall'")
    if mount == "wall":
        if kind not in (None, "cabinet_door"):
            raise InvalidSpec("CabinetSpec", "kind", kind, "'cabinet_door' on the wall (mount=wall)")
        kind = "cabinet_door"
    if kind is not None and kind not in KINDS:
        raise InvalidSpec("CabinetSpec", "kind", kind, "'drawer' or 'cabinet_door'")
    # The wall cabinets come from a stream of their own, so the base units stay as they were.
    wall_rng = rng.spawn(1)[0]
    n_units = int(rng.integers(4, 6))
    kinds = [str(rng.choice(["drawers", "door"])) for _ in range(n_units)]
    widths = [float(rng.uniform(0.4, 0.6)) for _ in range(n_units)]
    hinges = [str(rng.choice(["left", "right"])) for _ in range(n_units)]
    want = str(rng.choice(KINDS)) if kind is None else kind
    # The target's unit is an inner one (the counter's ends may stand close to a side wall).
    unit_of_target = int(rng.integers(1, n_units - 1))
    kinds[unit_of_target] = "door" if want == "cabinet_door" else str(rng.choice(["drawers", "door"]))
    if "width" in overrides:
        width = CabinetSpec().with_overrides({"width": str(overrides["width"])}).width
        widths[unit_of_target] = width + SEAM
    units = [_unit(rng, k, wd, hg) for k, wd, hg in zip(kinds, widths, hinges)]
    fronts, xs, owner = [], [], []
    x = sum(widths) / 2  # units from +x_K (the viewer's left) to -x_K
    for u, (wd, unit) in enumerate(zip(widths, units)):
        for f in unit:
            fronts.append(f)
            xs.append(x - wd / 2)
            owner.append(u)
        x -= wd
    choices = [i for i, f in enumerate(fronts) if owner[i] == unit_of_target and f.kind == want
               and REACHABLE_HANDLE[0] <= f.handle_height <= REACHABLE_HANDLE[1]]
    index = choices[int(rng.integers(0, len(choices)))]
    # Wall cabinets over the units, one door each, hinged left or right, their bottoms level.
    wall_bottom = float(wall_rng.uniform(WALL_MIN_BOTTOM, 1.5))
    wall_height = float(wall_rng.uniform(0.55, min(0.7, WALL_MAX_TOP - wall_bottom)))
    x = sum(widths) / 2
    for u, wd in enumerate(widths):
        w = wd - SEAM
        hw = min(wall_rng.uniform(0.1, 0.16), w - 2 * HANDLE_FROM_EDGE - 0.05)
        fronts.append(CabinetSpec(kind="cabinet_door", mount="wall", width=w, height=wall_height, bottom=wall_bottom,
                                  hinge=str(wall_rng.choice(["left", "right"])), handle_length=float(hw),
                                  mass=float(wall_rng.uniform(1.5, 4.0)), damping=float(wall_rng.uniform(0.1, 0.6)),
                                  friction=float(wall_rng.uniform(0.05, 0.3))))
        xs.append(x - wd / 2)
        owner.append(u)
        x -= wd
    on_wall = mount == "wall" or (mount is None and want == "cabinet_door" and wall_rng.uniform() < WALL_TARGET_SHARE)
    if on_wall:
        index = next(i for i, f in enumerate(fronts) if owner[i] == unit_of_target and f.mount == "wall")
    if overrides:
        fronts[index] = fronts[index].with_overrides({k: str(v) for k, v in overrides.items()})
    if look is None:
        colour = lambda lo, hi: tuple(float(c) for c in rng.uniform(lo, hi, 3)) + (1.0,)
        look = KitchenLook(front=colour(0.45, 0.95), carcass=colour(0.05, 0.18), worktop=colour(0.2, 0.6),
                           handle=colour(0.15, 0.8))
    return KitchenSpec(fronts=tuple(fronts), xs=tuple(xs), target=index, look=look)


# -- scoring truth ----------------------------------------------------------------------

OPENED_DOOR_DEG = 90.0  # a cabinet door counts as opened once its angle reached this
OPENED_DRAWER_FRACTION = 0.9  # a drawer, once it came out this fraction of its travel


@dataclass(frozen=True)
class CabinetTruth:
    """True state of one front (world frame; scoring only, never for behaviours).

    ``position``: the joint's (m for a drawer, rad for a door); ``fraction``: how far open,
    of the drawer's travel or of 90 deg; ``handle_point``: the bar's middle now;
    ``handle_point_closed``: where it is with the front shut; ``normal``: out of the
    counter (``y_K``); ``hinge_point``: a door's hinge axis at the handle's height (None
    for a drawer); ``front_center``: the middle of the shut front's outer face."""

    kind: str
    index: int
    position: float
    fraction: float
    handle_point: np.ndarray
    handle_point_closed: np.ndarray
    normal: np.ndarray
    hinge_point: np.ndarray | None
    front_center: np.ndarray
    spec: CabinetSpec

    @property
    def opened(self) -> bool:
        return self.fraction >= (OPENED_DRAWER_FRACTION if self.kind == "drawer" else 1.0) - 1e-9


def cabinet_truth(model: "mujoco.MjModel", data: "mujoco.MjData", names: KitchenNames, index: int | None = None
                  ) -> CabinetTruth:
    """The truth of front ``index`` (default the target) of the counter ``names``."""
    front = names.target if index is None else names.fronts[index]
    spec = front.spec
    frame = model.body(names.frame_body).id
    R = data.xmat[frame].reshape(3, 3)
    o = data.xpos[frame]
    q = float(data.qpos[model.jnt_qposadr[model.joint(front.joint).id]])
    site = model.site(front.grasp_site)
    body = model.body(front.body)
    closed = o + R @ (body.pos + site.pos)  # the front's body carries no rotation when shut
    x = spec.width / 2 * (0.0 if spec.kind == "drawer" else -spec.hinge_sign)
    center = o + R @ (body.pos + np.array([x, FRONT_GAP + FRONT_T if spec.kind == "drawer" else 0.0, spec.height / 2]))
    hinge = None
    if spec.kind == "cabinet_door":
        hinge = o + R @ np.array([body.pos[0], body.pos[1], spec.handle_height])
        fraction = q / math.radians(OPENED_DOOR_DEG)
    else:
        fraction = q / spec.travel
    return CabinetTruth(kind=spec.kind, index=front.index, position=q, fraction=float(fraction),
                        handle_point=data.site_xpos[site.id].copy(), handle_point_closed=closed, normal=R[:, 1].copy(),
                        hinge_point=hinge, front_center=center, spec=spec)
