"""The door as the skills see it: :class:`DoorTarget`, filled from perception (never
the simulator's ground truth), with the grasp's yaw (:func:`resolve_grasp_yaw`) and
where to park the base before opening it (:func:`standoff_base_pose`).

Grasp frame (interface conventions): hand z = approach = into the door face on the
robot's side, hand y = the fingers' closing axis = world down (the wrist camera then
sits above the housing), hand x = y x z, along the bar; for push doors the hand is
yawed 15-40 deg about the vertical (:func:`resolve_grasp_yaw`) so that the arm clears
the latch-side jamb as it follows the handle through the doorway.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidSpec

Z_WORLD = np.array([0.0, 0.0, 1.0])
# rad, see DoorTarget.grasp_pose and resolve_grasp_yaw; push doors by the side the latch
# edge is on, seen by the robot facing the door
DEFAULT_GRASP_YAW = {"pull": 0.0, "push_latch_right": math.radians(40.0), "push_latch_left": math.radians(20.0)}


def _unit(v, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.all(np.isfinite(v)) or n < 1e-9:
        raise InvalidSpec("DoorTarget", name, v, "a finite non-zero 3-vector")
    return v / n


@dataclass(frozen=True, eq=False)
class DoorTarget:
    """The door as the robot believes it to be (world frame, m; from perception).

    ``p_handle_world``: the grasp point on the bar on the robot's side (bar axis).
    ``lever_dir_world``: unit, along the bar from the spindle to its free end.
    ``n_open_world``: unit leaf normal pointing to the side the door opens towards
    (towards the robot for a pull door, away from it for a push door).
    ``p_hinge_world``: any point on the (vertical) hinge axis.
    ``opens``: ``"pull"`` or ``"push"``. ``handle_length`` (m): the bar's length; the
    spindle is taken at ``p_handle - lever_dir * handle_length / 2`` unless
    ``p_spindle_world`` is given. ``initial_angle`` (rad): how far the leaf already stands
    open (a door left ajar; its poses above are where the leaf is now). ``by``: how the
    door is opened, ``"handle"`` (grasped at ``p_handle_world``) or ``"leaf"`` (a push door
    standing too far open to grasp: pushed on its face, ``p_handle_world`` is then the
    contact point on the robot's face of the leaf, see :mod:`dora_bt.skills.pushing`).
    """

    p_handle_world: np.ndarray
    lever_dir_world: np.ndarray
    n_open_world: np.ndarray
    p_hinge_world: np.ndarray
    opens: str
    handle_length: float = 0.13
    p_spindle_world: np.ndarray | None = None
    initial_angle: float = 0.0
    by: str = "handle"

    def __post_init__(self):
        if self.opens not in ("pull", "push"):
            raise InvalidSpec("DoorTarget", "opens", self.opens, "'pull' or 'push'")
        if self.by not in ("handle", "leaf") or (self.by == "leaf" and self.opens != "push"):
            raise InvalidSpec("DoorTarget", "by", self.by, "'handle', or 'leaf' for a push door")
        if not 0.0 <= self.initial_angle < math.pi / 2:
            raise InvalidSpec("DoorTarget", "initial_angle", self.initial_angle, "in [0, pi/2) rad")
        if not 0.02 <= self.handle_length <= 0.4:
            raise InvalidSpec("DoorTarget", "handle_length", self.handle_length, "in [0.02, 0.4] m")
        for name in ("p_handle_world", "p_hinge_world"):
            v = np.asarray(getattr(self, name), dtype=float).reshape(3)
            if not np.all(np.isfinite(v)):
                raise InvalidSpec("DoorTarget", name, v, "a finite 3-vector")
            object.__setattr__(self, name, v)
        n = _unit(self.n_open_world, "n_open_world")
        n = n - (n @ Z_WORLD) * Z_WORLD  # hinges are vertical: the normal is horizontal
        object.__setattr__(self, "n_open_world", _unit(n, "n_open_world"))
        object.__setattr__(self, "lever_dir_world", _unit(self.lever_dir_world, "lever_dir_world"))
        if self.p_spindle_world is not None:
            object.__setattr__(self, "p_spindle_world", np.asarray(self.p_spindle_world, dtype=float).reshape(3))

    @property
    def n_robot_world(self) -> np.ndarray:
        """Unit normal of the leaf face the robot stands in front of (points at the robot)."""
        return self.n_open_world if self.opens == "pull" else -self.n_open_world

    @property
    def approach_world(self) -> np.ndarray:
        """Hand z at the grasp: into the door face."""
        return -self.n_robot_world

    @property
    def latch_on_robot_left(self) -> bool:
        """True when the latch edge is to the robot's left as it faces the door face it
        stands in front of (seen from above)."""
        return bool(np.cross(Z_WORLD, self.approach_world) @ self.latch_dir_world > 0)

    @property
    def spindle_world(self) -> np.ndarray:
        if self.p_spindle_world is not None:
            return self.p_spindle_world.copy()
        return self.p_handle_world - self.lever_dir_world * self.handle_length / 2

    @property
    def latch_dir_world(self) -> np.ndarray:
        """Unit horizontal vector in the door plane from the hinge towards the handle."""
        d = self.p_handle_world - self.p_hinge_world
        d = d - (d @ Z_WORLD) * Z_WORLD
        d = d - (d @ self.n_open_world) * self.n_open_world
        return _unit(d, "p_hinge_world (on the handle's vertical)")

    def moved(self, T: np.ndarray) -> "DoorTarget":
        """The target with every point and direction moved by the rigid transform ``T`` (4x4)."""
        R, t = T[:3, :3], T[:3, 3]
        return DoorTarget(
            p_handle_world=R @ self.p_handle_world + t,
            lever_dir_world=R @ self.lever_dir_world,
            n_open_world=R @ self.n_open_world,
            p_hinge_world=R @ self.p_hinge_world + t,
            opens=self.opens,
            handle_length=self.handle_length,
            p_spindle_world=None if self.p_spindle_world is None else R @ self.p_spindle_world + t,
            initial_angle=self.initial_angle,
            by=self.by,
        )

    def closed(self) -> "DoorTarget":
        """The target as the leaf would stand closed: turned back about the hinge axis by
        ``initial_angle``, the way that takes the handle against ``n_open_world`` (itself
        when the leaf is closed)."""
        if self.initial_angle == 0.0:
            return self
        return dataclasses.replace(self._opened_by(-self.initial_angle), initial_angle=0.0)

    def turned_open(self, angle: float) -> "DoorTarget":
        """The target with its leaf standing ``angle`` rad open (in [0, pi/2)): the closed
        target turned about the hinge axis the way that takes the handle along
        ``n_open_world``."""
        return dataclasses.replace(self.closed()._opened_by(angle), initial_angle=float(angle))

    def _opened_by(self, angle: float) -> "DoorTarget":
        """Every point and direction turned about the hinge axis by ``angle`` rad the way the leaf
        opens (opening turns the latch edge towards ``n_open_world``; < 0 closes it)."""
        sign = 1.0 if float(np.cross(self.latch_dir_world, self.n_open_world) @ Z_WORLD) > 0 else -1.0
        R = _rotation(Z_WORLD, sign * angle)
        h = self.p_hinge_world
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, h - R @ h
        return self.moved(T)

    def grasp_pose(self, yaw: float = 0.0) -> np.ndarray:
        """T_world_hand with the hand frame's origin on the grasp point (module docstring).

        ``yaw`` (rad) turns the hand about the vertical through the grasp point, the
        approach towards the latch edge for ``yaw > 0`` (the wrist then stays clear of
        the latch-side jamb); the pads still close vertically on the bar.
        """
        z = self.approach_world
        y = -Z_WORLD
        x = np.cross(y, z)
        R = np.column_stack([x / np.linalg.norm(x), y, z])
        sense = 1.0 if np.cross(z, self.latch_dir_world) @ Z_WORLD > 0 else -1.0
        T = np.eye(4)
        T[:3, :3] = _rotation(Z_WORLD, sense * yaw) @ R
        T[:3, 3] = self.p_handle_world
        return T

    def pregrasp_pose(self, distance: float = 0.15, yaw: float = 0.0) -> np.ndarray:
        """The grasp pose backed off ``distance`` m along its own approach axis."""
        T = self.grasp_pose(yaw)
        T[:3, 3] = self.p_handle_world - T[:3, 2] * distance
        return T


def resolve_grasp_yaw(target: DoorTarget, yaw: float | None = None) -> float:
    """``yaw`` (rad), or when ``None`` the default for the door (:data:`DEFAULT_GRASP_YAW`).

    The grasp skills resolve their yaw here, so that a caller that names none (the
    tree's behaviours) grasps as :func:`door_opening_skills` does. Pull doors: 0.
    Push doors, by the side the latch edge is on as the robot faces the door
    (:attr:`DoorTarget.latch_on_robot_left`), since the arm is not symmetric:

    * latch on the right: 40 deg. Below about 25 deg the forearm meets the latch-side
      casing at 20-40 deg of opening (square-on, the force limit trips or the hinge
      estimate runs away while the hand is stuck).
    * latch on the left: 20 deg. The wrist clears the casing with 0-40 deg on a good
      hinge estimate (with one 30 % short, 15 deg brushed it: 57 N), and yaw costs
      grip: the palm meets the bar obliquely and wedges it along its axis (35 kg
      leaf: 9 mm slip at 40 deg, 3.3 mm at 25, 1.7 mm at 20).
    """
    if yaw is not None:
        return float(yaw)
    if target.opens == "pull":
        return DEFAULT_GRASP_YAW["pull"]
    return DEFAULT_GRASP_YAW["push_latch_left" if target.latch_on_robot_left else "push_latch_right"]


def standoff_base_pose(target: DoorTarget, distance: float | None = None, lateral: float | None = None,
                       turn: float | None = None) -> tuple[float, float, float]:
    """Where to park the base (x, y, yaw) before opening ``target`` (for navigation;
    the skills do not drive there themselves).

    ``distance`` m from the handle along the door normal, ``lateral`` m beside it
    towards the latch edge (negative: towards the hinge), heading at the door and
    turned ``turn`` rad towards the latch edge. Defaults, found on the 0.9 m door:

    * pull: 0.94 m, -0.12 m, 45 deg. At 90 deg the pulled face looks away from the
      latch side, so the arm must end up round the leaf's free edge: facing the door
      diagonally, the base backs away along its heading as the leaf comes
      (:class:`AdaptiveOpen`'s base servo) and the arm reaches the handle from the
      hinge side of the free edge.
    * push: 0.85 m, base centred in the doorway (leaving the opened leaf and its
      lever room), facing straight through, so that it can follow into the doorway.
    """
    if target.by == "leaf":
        # The planner keeps the base out of the doorway: park in front of it, facing
        # through, and PushLeaf drives in straight to leaf_push_base_pose.
        x, y, yaw = leaf_push_base_pose(target)
        closed = target.closed()
        through = closed.n_open_world[:2]
        ahead = float((closed.p_handle_world[:2] - np.array([x, y])) @ through)  # to the leaf's face
        back = max(0.0, (0.72 if distance is None else distance) - ahead)
        return float(x - through[0] * back), float(y - through[1] * back), yaw
    radius = float(np.linalg.norm((target.p_handle_world - target.p_hinge_world)[:2]))
    ajar = target.initial_angle
    if ajar > 0.0 and target.opens == "push":
        # A push door left ajar stands beyond its wall: the base parks as for the closed
        # door (centred in the doorway, facing through), nearer by as much as the handle
        # went beyond the wall, but no nearer to the wall's face than 0.62 m.
        target = target.closed()
        distance = distance if distance is not None else max(0.85 - radius * math.sin(ajar), 0.62)
    n = target.n_robot_world
    latch = target.latch_dir_world
    if target.opens == "pull":
        d, lat, tu = 0.94, -0.12, math.radians(45.0)
    else:
        d, lat, tu = 0.85, -((radius - 0.13) / 2 - 0.05), 0.0
    d = d if distance is None else distance
    lat = lat if lateral is None else lateral
    tu = tu if turn is None else turn
    p = target.p_handle_world + n * d + latch * lat
    heading = -n * math.cos(tu) + latch * math.sin(tu)
    return float(p[0]), float(p[1]), float(math.atan2(heading[1], heading[0]))


# The MiR200's footprint (m); the skills know the robot only through its interface, and
# this pure function is called from navigation without a robot.
BASE_HALF_LENGTH, BASE_HALF_WIDTH = 0.445, 0.29


def leaf_push_base_pose(target: DoorTarget, clearance: float = 0.08, reach: float = 0.88,
                        edge_margin: float = 0.07) -> tuple[float, float, float]:
    """Where to park the base (x, y, yaw) to push a push door's leaf that stands open
    (``target.by == "leaf"``; :class:`dora_bt.skills.pushing.PushLeaf`).

    Centred in the doorway (the leaf's free edge ``edge_margin`` m beyond the contact's
    radius gives the doorway's width), heading straight through it, as near to the contact
    as ``reach`` m (the hand ahead of the base centre) asks, but no nearer than leaves
    ``clearance`` m between the front corner on the hinge side and the open leaf's line.
    The leaf swings away from that corner as it opens, so the corner's clearance grows;
    the base then follows the hand (:func:`dora_bt.skills.opening.follow_base`)."""
    closed = target.closed()
    latch, through = closed.latch_dir_world[:2], closed.n_open_world[:2]
    h = target.p_hinge_world[:2]
    radius = float(np.linalg.norm((target.p_handle_world - target.p_hinge_world)[:2]))
    half_gap = (radius + edge_margin) / 2
    a = target.initial_angle
    # In the doorway's frame (x along the closed leaf from the hinge, y through the doorway):
    # the leaf's line is x sin(a) - y cos(a) = 0; the corner (half_gap - BASE_HALF_WIDTH,
    # y + BASE_HALF_LENGTH) must stay clearance m on the doorway's side of it.
    x_corner = half_gap - BASE_HALF_WIDTH
    y_front_max = (x_corner * math.sin(a) - clearance) / max(math.cos(a), 1e-3)
    rel = target.p_handle_world[:2] - h
    y_reach = float(rel @ through) - reach
    y = min(y_reach, y_front_max - BASE_HALF_LENGTH)
    p = h + latch * half_gap + through * y
    return float(p[0]), float(p[1]), float(math.atan2(through[1], through[0]))


_EYE3 = np.eye(3)
_EYE4 = np.eye(4)  # copied where a pose starts: np.eye costs more, at 100 Hz
_AXIS_K: dict[bytes, np.ndarray] = {}  # axis (its bytes) -> the cross-product matrix of it normalised


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` rad about unit ``axis``."""
    axis = np.asarray(axis, dtype=float)
    key = axis.tobytes()
    K = _AXIS_K.get(key)
    if K is None:  # the skills turn about a few fixed axes (world z, a lever's spindle), at 100 Hz
        a = axis / np.linalg.norm(axis)
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        K.flags.writeable = False
        if len(_AXIS_K) > 256:
            _AXIS_K.clear()
        _AXIS_K[key] = K
    return _EYE3 + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
