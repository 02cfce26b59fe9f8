"""``dora-bt run``: one mission in the simulated world, scored against ground truth.

Everything that can be wrong with the input is checked before the first file is
written; the recording is written to ``<path>.part`` and renamed only when the run ends
normally, so a failed start or a crash never leaves a half-written .rrd behind.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import py_trees

from .bt import SKIPPED
from .errors import DoraError, InvalidSpec, StartRefused
from .navigation import clearance_map, enclosed
from .tree import TICK_DT, TREES_DIR, blackboard_value, load_tree, scene_tree, tick_until_done

RECORDINGS_DIR = TREES_DIR.parent / "recordings"
DEFAULT_TIME_LIMIT = 240.0  # s of simulated time (--time-limit); the tree's own Timeout may end it sooner
OPENED_DEG = 90.0  # a door counts as opened once its true angle reached this
KITCHEN_START_M = 2.0  # m: the kitchen's default start, from the target front's face
HINT_SIGMA_M = 0.03  # m per axis: how roughly the kitchen mission points at its target front
LID_START_M = 2.0  # m: the lid mission's default start, from the lid's face
FRONT_NODES = ("NavigateToFront", "DetectFront")  # a tree with one of these opens a front, on the door-opening scene the lid
FALLBACKS = ("Fallback", "ReactiveFallback", "AsyncFallback")


@dataclass(frozen=True)
class Start:
    """Robot start relative to the door: ``distance`` (m) from the door plane on the
    robot's side, ``lateral`` (m) along the wall from the door's centre (to the robot's
    left when facing the door), ``heading`` (rad) relative to facing the door."""

    distance: float = 3.0
    lateral: float = 0.0
    heading: float = 0.0

    def __post_init__(self):
        if not 1.0 <= self.distance <= 6.0:
            raise InvalidSpec("--start", "distance", self.distance, "1.0 to 6.0 m")
        if abs(self.lateral) > 3.0:
            raise InvalidSpec("--start", "lateral", self.lateral, "-3.0 to 3.0 m")
        if abs(self.heading) > math.pi:
            raise InvalidSpec("--start", "heading", self.heading, "-pi to pi rad")

    @classmethod
    def parse(cls, text: str | None) -> "Start":
        if text is None:
            return cls()
        parts = text.split(",")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            values = []
        if len(values) != 3:
            raise InvalidSpec("--start", "value", text, "three numbers d,lateral,heading (m, m, rad)")
        return cls(*values)


def opens_lid(scene: str, root) -> bool:
    """Whether the tree ``root`` on ``scene`` is a mission on the thesis's box lid: the
    door-opening scene with a tree of the fronts' nodes (trees/open_lid.xml, its default);
    the door's trees there open the wall's door as before."""
    return scene == "door-opening" and any(getattr(n, "bt_id", "") in FRONT_NODES for n in root.iterate())


def start_pose(world, start: Start, target: str = "door") -> tuple[float, float, float]:
    """World base pose for ``start`` (scenario set-up: the door's true pose places the robot;
    in the kitchen, the target front's: ``distance`` from its face, 2 m by default; with
    ``target="lid"`` the box lid's, 2 m by default)."""
    if world.scene.kitchen is not None or target == "lid":
        front = world.truth.cabinet() if target != "lid" else world.truth.lid()
        n = front.normal[:2] / np.linalg.norm(front.normal[:2])
        left = np.array([n[1], -n[0]])
        d = (KITCHEN_START_M if target != "lid" else LID_START_M) if start == Start() else start.distance
        xy = front.handle_point_closed[:2] + d * n + start.lateral * left
        yaw = math.atan2(-n[1], -n[0]) + start.heading
        return float(xy[0]), float(xy[1]), float(yaw)
    truth = world.truth.door()
    n = truth.normal[:2] / np.linalg.norm(truth.normal[:2])
    if truth.opens == "push":
        n = -n  # the robot stands on the side the door opens away from
    left = np.array([n[1], -n[0]])
    xy = truth.center[:2] + start.distance * n + start.lateral * left
    yaw = math.atan2(-n[1], -n[0]) + start.heading
    return float(xy[0]), float(xy[1]), float(yaw)


def run_mission(
    tree_path=None,
    scene: str = "workshop",
    door=None,
    start: Start = Start(),
    seed: int | None = None,
    record: str | Path | None = None,
    time_limit: float | None = None,
    progress: bool = False,
    snapshot: str | Path | None = None,
    nodes: dict | None = None,
    warn=None,
    live=None,
    pace: float | None = None,
    groot: int | None = None,
    look=None,
    noise=None,
    faults=(),
    cabinet=(),
) -> dict:
    """Run a tree to SUCCESS, FAILURE or its time limit; return the outcome as a dict.

    The tree is loaded and checked first (``nodes``: users' behaviours by XML ID), before
    any world is built or file written; ``warn`` gets each warning line.
    ``snapshot``: a PNG to write with overview pictures of the start, the grasp and the end.
    ``live``: a :class:`dora_bt.recording.Sinks` to stream to as well; ``pace``: run at that many
    times real time (1: real time; None: as fast as possible); ``groot``: serve the Groot2
    monitor protocol on that port (:mod:`dora_bt.groot`). ``look`` (a DoorLook), ``noise`` (a
    SensorNoise) and ``faults`` (:mod:`dora_bt.world.faults`) shape the world; ``cabinet`` ((field,
    value) pairs) the kitchen's target front."""
    from .world.scenes import resolve_scene

    scene, cabinet = resolve_scene(scene, seed, cabinet)  # the mixed scene: the one with its seed's kind of target
    tree_path = Path(tree_path) if tree_path is not None else scene_tree(scene)
    py_trees.blackboard.Blackboard.storage.clear()
    root = load_tree(tree_path, nodes=nodes)
    lid = opens_lid(scene, root)
    for problem in root.warnings if warn is not None else ():
        warn(str(problem))
    publisher = None
    if groot is not None:
        from .groot import Groot2Publisher

        publisher = Groot2Publisher(root, port=groot)
    try:
        world = make_world(scene, door=door, start=start, seed=seed, look=look, noise=noise, faults=faults,
                           cabinet=cabinet, target="lid" if lid else "door")
        try:
            return execute(root, world, time_limit=time_limit, record=record, progress=progress, snapshot=snapshot,
                           live=live, pace=pace, handlers=[publisher] if publisher is not None else None)
        finally:
            world.close()
    finally:
        if publisher is not None:
            publisher()  # the final state, after the tree's last halt
            publisher.close()


def make_world(scene: str = "workshop", door=None, start: Start = Start(), seed: int | None = None, scene_obj=None,
               noise=None, look=None, faults=(), cabinet=(), target: str = "door"):
    """A world of ``scene`` (or of the already built ``scene_obj``) with the robot at ``start``
    (``noise``: the sensors' :class:`~dora_bt.world.SensorNoise`, default on; ``look``: the
    door's colours; ``faults``: what goes wrong; ``target="lid"``: ``start`` from the box lid)."""
    from .world import SensorNoise, World, build_scene

    if scene_obj is None:
        scene_obj = build_scene(scene, door=door, seed=seed, look=look, faults=faults, cabinet=cabinet)
    world = World(scene_obj, seed=seed or 0, noise=noise if noise is not None else SensorNoise(), faults=faults)
    pose = start_pose(world, start, target)
    grid = world.robot.static_map()
    i, j = grid.cell_of(pose[:2])
    clearance = clearance_map(grid)
    inside = 0 <= i < clearance.shape[0] and 0 <= j < clearance.shape[1]
    if not inside or clearance[i, j] < world.robot.dims.base_width / 2:
        world.close()
        raise StartRefused(pose, "puts the base inside an obstacle")
    if not enclosed(grid, (i, j)):
        world.close()
        raise StartRefused(pose, "is outside the room's walls")
    # Turning in place (the door search's first move) sweeps the arm at home too: a gripper 0.77 m
    # ahead of the base's centre met a wall 0.8 m away, held the base 2-3 deg short of every
    # search heading and ran the mission out of time (clean campaign seed 29, episode 72).
    dims = world.robot.dims
    turn = max(dims.base_radius, dims.turn_radius)
    if clearance[i, j] < turn:
        world.close()
        raise StartRefused(pose, f"is {clearance[i, j]:.2f} m from an obstacle: the robot needs {turn:.2f} m to "
                                 "turn in place and leave")
    world.reset(base_pose=pose)
    return world


def execute(root, world, *, time_limit: float | None = None, record: str | Path | None = None,
            progress: bool = False, snapshot: str | Path | None = None, handlers: list | None = None,
            events: "TickEvents | None" = None, live=None, pace: float | None = None,
            recording_id: str | None = None, pre_tick=None) -> dict:
    """Tick a loaded tree in ``world`` until it ends or ``time_limit`` (s of simulated time)
    passes; return the outcome (``dora-bt run --json``'s object). ``handlers`` run after
    every tick, after the recorder (``events``: the TickEvents they read, if any), and
    ``pre_tick`` before every tick; ``recording_id`` names the recording in a viewer. The
    recording is written to ``<record>.part`` and renamed only when the run ends normally.
    The world stays open."""
    from .memory import keep_large_buffers
    from .recording import Recorder, Sinks

    keep_large_buffers()  # a frame's arrays from reused heap, not fresh pages (dora_bt.memory)
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(robot=world.robot)
    front = None
    if world.scene.kitchen is not None:
        # The mission's instruction: which front to open, pointed at roughly (the scenario's
        # set-up, from the truth, as the start is); the robot measures the rest.
        hint_rng = np.random.default_rng([11, world.scene.seed or 0])
        hint = world.truth.cabinet().handle_point_closed + hint_rng.normal(0.0, HINT_SIGMA_M, 3)
        py_trees.blackboard.Blackboard.storage["/target_hint"] = hint
        front = PeakFront(world)
    elif opens_lid(world.scene.name, root):
        # The lid mission's instruction, as the kitchen's: the lid's handle, pointed at roughly.
        hint_rng = np.random.default_rng([11, world.scene.seed or 0])
        hint = world.truth.lid().handle_point_closed + hint_rng.normal(0.0, HINT_SIGMA_M, 3)
        py_trees.blackboard.Blackboard.storage["/target_hint"] = hint
        front = PeakLid(world)
    if pre_tick is not None:
        tree.add_pre_tick_handler(pre_tick)
    limit = time_limit or DEFAULT_TIME_LIMIT
    events = events if events is not None else TickEvents()
    peak_angle = PeakDoorAngle(world)
    post_tick = [events, peak_angle] + ([front] if front is not None else [])
    if any(getattr(n, "bt_id", type(n).__name__) == "PassThrough" for n in root.iterate()):
        passage = Passage(world)
    elif front is None and world.scene.doors:
        passage = Passage(world, through=False)  # base_contact_ticks: did the base touch the door?
    else:
        passage = None
    if passage is not None:
        post_tick.append(passage)
    recorder = None
    part = None
    if record is not None:
        record = Path(record)
        if record.suffix != ".rrd":
            raise DoraError(f"--record must name a .rrd file, got {record}")
        if not record.parent.is_dir():
            raise DoraError(f"folder {record.parent} does not exist")
        part = record.with_name(record.name + ".part")
    if record is not None or live is not None:
        sinks = dataclasses.replace(live, path=part) if live is not None else Sinks(path=part)
        recorder = Recorder(sinks, world, events=events, tree_path=getattr(root, "source", None), recording_id=recording_id)
        post_tick.append(recorder)
    if progress:
        post_tick.append(Progress(world))
    snapshots = None
    if snapshot is not None:
        snapshot = Path(snapshot)
        if snapshot.suffix.lower() != ".png" or not snapshot.parent.is_dir():
            raise DoraError(f"--snapshot must name a .png file in an existing folder, got {snapshot}")
        snapshots = Snapshots(world)
        post_tick.append(snapshots)
    post_tick.extend(handlers or [])
    pacer = Pacer(world, pace) if pace is not None else None
    if pacer is not None:
        post_tick.append(pacer)
    world.renderer()  # open the camera (GL context) before the clock starts, as a robot's driver would
    wall0 = time.perf_counter()
    if pacer is not None:
        pacer.start()
    try:
        status = tick_until_done(tree, world.robot, limit, post_tick=post_tick, tick_dt=TICK_DT,
                                 timing=getattr(world, "timing", None))
        wall = time.perf_counter() - wall0
        outcome = _outcome(tree, world, status, wall, record, limit, float(np.rad2deg(peak_angle.value)))
        if passage is not None:
            outcome.update(passage.figures())
        if front is not None:
            outcome.update(front.figures(tree, outcome))
        if snapshots is not None:
            snapshots.write(snapshot, outcome)
        if recorder is not None:
            recorder.event(f"mission {outcome['status']}: {outcome['reason']}")
            outcome["recording_cost_s"] = round(recorder.cost_s, 3)  # wall time the recorder took
            outcome["live_frames"] = recorder.live_frames
            recorder.close(outcome)
            if part is not None:
                part.replace(record)
            if getattr(recorder, "web_url", None):
                outcome["web_viewer"] = recorder.web_url
    except BaseException:
        if recorder is not None:
            recorder.close()
            if part is not None:
                part.unlink(missing_ok=True)
        raise
    return outcome


class Pacer:
    """A post-tick handler that holds the run to ``pace`` times real time (1: real time),
    for people watching it live; without it a run goes as fast as it can."""

    def __init__(self, world, pace: float):
        self.world, self.pace = world, float(pace)
        self.start()

    def start(self) -> None:
        """Count from now: call it just before the first tick."""
        self._wall0, self._sim0 = time.perf_counter(), self.world.time

    def __call__(self, tree) -> None:
        ahead = (self.world.time + TICK_DT - self._sim0) / self.pace - (time.perf_counter() - self._wall0)
        if ahead > 0:
            time.sleep(ahead)


class TickEvents:
    """The events the nodes reported during the last tick, ``[(node path, text)]``; drains
    the nodes' ``events`` lists so that the recorder and a test's trace see each once."""

    def __init__(self):
        self.latest: list[tuple[str, str]] = []
        self._nodes = None

    def __call__(self, tree) -> None:
        if self._nodes is None:
            self._nodes = [n for n in tree.root.iterate() if hasattr(n, "events")]
        self.latest = []
        for node in self._nodes:
            if node.events:
                path = getattr(node, "bt_path", node.name)
                self.latest.extend((path, text) for text in node.events)
                node.events.clear()


def _outcome(tree, world, status, wall: float, record, limit: float, max_angle_deg: float) -> dict:
    """The tree's status and why, beside the door's truth (scoring only)."""
    truth = world.truth.door()
    nodes = list(tree.root.iterate())
    result = getattr(tree.root, "bt_result", status)
    if status == py_trees.common.Status.RUNNING:
        status_name, failed, reason = "TIME_LIMIT", None, f"time limit of {limit:g} s reached (--time-limit)"
    elif result is SKIPPED:
        status_name, failed, reason = "SKIPPED", None, "the tree was skipped (a pre-condition of its top node)"
    else:
        status_name = result.name
        failed, reason = failure_reason(tree.root)
    opened = max_angle_deg >= OPENED_DEG
    if status_name == "SUCCESS":
        reason = (f"tree succeeded; the door opened to {max_angle_deg:.0f} deg" if opened
                  else f"tree succeeded, but the door was not opened (it reached {max_angle_deg:.1f} deg)")
        final = float(np.rad2deg(truth.angle))
        if final < max_angle_deg - 10.0:
            # A closer swings it back once the robot lets go: holding it open is not this tree's job.
            reason += f", and swung back to {final:.0f} deg once let go"
    door, handle, hinge = (blackboard_value(k) for k in ("door", "handle", "hinge"))
    hinge_point = None
    for n in nodes:
        out = getattr(n, "control_output", None)
        if out is not None:
            hinge_point = out.p_hinge_est
    if hinge_point is None:
        hinge_point = hinge

    def err(a, b, planar=False):
        if a is None:
            return None
        d = np.asarray(a, dtype=float) - b
        return float(np.linalg.norm(d[:2] if planar else d))

    peak = [getattr(n, "peak_force_n", None) for n in nodes]
    peak = [p for p in peak if p is not None]
    return {
        "status": status_name,
        "reason": reason,
        "failed_node": failed,
        "door_opened": opened,
        "target_kind": "door",  # a kitchen front's or the lid's scoring (PeakFront, PeakLid) replaces these two
        "opened": opened,
        "door_angle_deg": float(np.rad2deg(truth.angle)),
        "max_door_angle_deg": max_angle_deg,
        "sim_time_s": round(world.time, 3),
        "wall_time_s": round(wall, 3),
        "ticks": int(tree.count),
        "peak_force_n": max(peak) if peak else None,
        "door_center_error_m": err(getattr(door, "center", None), truth.center),
        "handle_error_m": err(getattr(handle, "grasp_point", None), truth.handle_point_closed),
        "hinge_error_m": err(hinge_point, truth.hinge_point, planar=True),
        "recording": str(record) if record is not None else None,
    }


def failure_reason(root) -> tuple[str | None, str]:
    """``(node path, reason)`` of a failed tree: follow the failure down from the root to
    the node that caused it (in a Fallback the first child's failure, which the recovery
    answered; elsewhere the child that failed last), and give its last feedback."""
    chain = []
    node = root
    while True:
        failed = [c for c in node.children if getattr(c, "bt_last", (None, 0))[0] is py_trees.common.Status.FAILURE]
        if not failed:
            break
        if getattr(node, "bt_id", "") in FALLBACKS:
            node = failed[0]
        else:
            node = max(failed, key=lambda c: c.bt_last[1])
        chain.append(node)
    if not chain:
        return None, "tree failed"
    culprit = chain[-1]
    path = getattr(culprit, "bt_path", culprit.name)
    for node in reversed(chain):
        if node.feedback_message:
            return path, f"{path}: {node.feedback_message}"
    return path, f"{path} failed"


class PeakDoorAngle:
    """The largest true door angle (rad) seen after any tick: a door with a closer swings
    back once the robot lets go, so the final angle alone undersells an opening."""

    def __init__(self, world):
        self.world = world
        self.value = 0.0

    def __call__(self, tree) -> None:
        self.value = max(self.value, self.world.truth.door_angle())


class PeakFront:
    """Scoring the kitchen's target front from the simulator's truth after every tick: how far
    it came open at most (a fraction of a drawer's travel or of 90 deg), and at the end the
    outcome's ``target_kind``, ``opened`` and the figures beside them."""

    def __init__(self, world):
        self.world = world
        self.fraction = 0.0

    def __call__(self, tree) -> None:
        self.fraction = max(self.fraction, self.world.truth.cabinet().fraction)

    def figures(self, tree, outcome: dict) -> dict:
        from .world.kitchen import OPENED_DRAWER_FRACTION

        truth = self.world.truth.cabinet()
        kind = truth.kind
        opened = self.fraction >= (OPENED_DRAWER_FRACTION if kind == "drawer" else 1.0) - 1e-9
        joint = next((n.joint_kind for n in tree.root.iterate() if getattr(n, "bt_id", "") == "OpenFront"), None)
        front = blackboard_value("front_measured")
        if outcome["status"] == "SUCCESS":
            what = (f"the drawer came out {self.fraction * truth.spec.travel:.2f} m of its {truth.spec.travel:.2f} m"
                    if kind == "drawer" else f"the cabinet door opened to {self.fraction * 90:.0f} deg")
            outcome["reason"] = f"tree succeeded; {what}" + ("" if opened else " (not counted as opened)")
        figures = {
            "target_kind": kind,
            "opened": bool(opened),
            "target_open_fraction": round(self.fraction, 4),
            "target_position": round(truth.position, 4),  # m for a drawer, rad for a door, now
            "target_hinge": truth.spec.hinge if kind == "cabinet_door" else None,
            "target_mount": truth.spec.mount,  # "base" (under the worktop) or "wall"
            "target_handle_height_m": round(truth.spec.handle_height, 3),
            "kind_measured": getattr(front, "kind", None),
            "joint_estimated": joint,
        }
        if front is not None:
            figures["handle_error_m"] = float(np.linalg.norm(front.p_handle - truth.handle_point_closed))
            figures["hinge_error_m"] = (float(np.linalg.norm((front.p_hinge - truth.hinge_point)[:2]))
                                        if front.p_hinge is not None and truth.hinge_point is not None else None)
        return figures


class PeakLid:
    """Scoring the thesis's box lid from the simulator's truth after every tick, as
    :class:`PeakFront` scores a kitchen front: its largest angle, and at the end the
    outcome's ``target_kind`` ("lid"), ``opened`` (>= 90 deg at some tick) and the figures
    beside them (``lid_angle_deg`` now, ``max_lid_angle_deg``)."""

    def __init__(self, world):
        self.world = world
        self.peak = 0.0  # rad

    def __call__(self, tree) -> None:
        self.peak = max(self.peak, self.world.truth.lid().angle)

    def figures(self, tree, outcome: dict) -> dict:
        truth = self.world.truth.lid()
        peak_deg = math.degrees(self.peak)
        opened = peak_deg >= OPENED_DEG
        joint = next((n.joint_kind for n in tree.root.iterate() if getattr(n, "bt_id", "") == "OpenFront"), None)
        front = blackboard_value("front_measured")
        if outcome["status"] == "SUCCESS":
            outcome["reason"] = (f"tree succeeded; the lid opened to {peak_deg:.0f} deg"
                                 + ("" if opened else " (not counted as opened)"))
        figures = {
            "target_kind": "lid",
            "opened": bool(opened),
            "target_open_fraction": round(self.peak / math.radians(OPENED_DEG), 4),
            "target_position": round(truth.angle, 4),  # rad, now
            "target_hinge": truth.hinge_side,
            "kind_measured": getattr(front, "kind", None),
            "joint_estimated": joint,
            "lid_angle_deg": round(math.degrees(truth.angle), 2),
            "max_lid_angle_deg": round(peak_deg, 2),
        }
        if front is not None:
            figures["handle_error_m"] = float(np.linalg.norm(front.p_handle - truth.handle_point_closed))
            figures["hinge_error_m"] = (float(np.linalg.norm((front.p_hinge - truth.hinge_point)[:2]))
                                        if front.p_hinge is not None else None)
        return figures


class Passage:
    """Scoring a pass through the doorway (a tree with a ``PassThrough`` node), from the
    simulator's truth after every tick: the smallest distance between the base's hull and
    the door's leaf, casing and wall (``clearance_min_m``), the ticks on which the base
    touched one of them (``base_contact_ticks``), and at the end whether the whole footprint
    stands past the wall's far face on the side the robot did not start on
    (``passed_through``). With ``through=False`` (every other door mission), the contact
    ticks alone: a base that drove into the leaf it was opening."""

    def __init__(self, world, through: bool = True):
        self.world, self.through = world, through
        self.clearance = float("inf")
        self.contact_ticks = 0
        corners = world.truth.base_in_door_frame()
        self.start_side = 1.0 if float(np.mean(corners[:, 1])) > 0 else -1.0

    def __call__(self, tree) -> None:
        if self.through:
            clearance, touching = self.world.truth.base_door_clearance()
            self.clearance = min(self.clearance, clearance)
        else:
            touching = self.world.truth.base_touches_door()
        self.contact_ticks += int(touching)

    def figures(self) -> dict:
        from .world.door import WALL_THICKNESS

        if not self.through:
            return {"base_contact_ticks": self.contact_ticks}
        y = self.world.truth.base_in_door_frame()[:, 1] * -self.start_side  # > 0: on the far side
        return {
            "passed_through": bool(np.min(y) > WALL_THICKNESS / 2),
            "clearance_min_m": round(self.clearance, 4),
            "base_contact_ticks": self.contact_ticks,
        }


class Snapshots:
    """Overview pictures at the first tick, when the grasp closes and at the end."""

    def __init__(self, world):
        self.world = world
        self.images: list[tuple[str, np.ndarray]] = []

    def __call__(self, tree) -> None:
        from .world.render import overview_image

        grasped = any(n.name.endswith("Unlatch") and n.status == py_trees.common.Status.RUNNING for n in tree.root.iterate())
        if tree.count == 1 or (grasped and len(self.images) == 1):
            label = "start" if tree.count == 1 else "grasp"
            self.images.append((f"{label}, t = {self.world.time:.1f} s", overview_image(self.world)))

    def write(self, path: Path, outcome: dict) -> None:
        import cv2

        from .world.render import overview_image

        self.images.append((f"end ({outcome['status']}), door {outcome['door_angle_deg']:.0f} deg", overview_image(self.world)))
        panels = []
        for label, image in self.images:
            image = image.copy()
            cv2.putText(image, label, (12, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 255), 2)
            panels.append(image)
        cv2.imwrite(str(path), cv2.cvtColor(np.hstack(panels), cv2.COLOR_RGB2BGR))


class Progress:
    """One status line on a terminal: phase, simulated time, door angle."""

    def __init__(self, world, stream=sys.stderr):
        self.world = world
        self.stream = stream

    def __call__(self, tree) -> None:
        if tree.count % 10:
            return
        tip = tree.tip()
        world = self.world
        phase = tip.name.rsplit(".", 1)[-1] if tip else "-"
        line = f"\r{phase:20.20s} t={world.time:6.1f} s  door {np.rad2deg(world.truth.door().angle):5.1f} deg"
        self.stream.write(line)
        self.stream.flush()


def run_cli(args, door, nodes=None, look=None, noise=None, faults=(), cabinet=()) -> int:
    from .recording import Sinks

    start = Start.parse(args.start)
    if args.tree is not None and not Path(args.tree).is_file():
        raise DoraError(f"tree file {args.tree} not found")
    live = Sinks(connect=getattr(args, "connect", None), spawn=getattr(args, "spawn", False),
                 serve_web=getattr(args, "serve_web", None) is not None, web_port=getattr(args, "serve_web", None))
    pace = 1.0 if getattr(args, "realtime", False) else getattr(args, "pace", None)
    if pace is not None and not pace > 0:
        raise InvalidSpec("--pace", "value", pace, "a number > 0 (times real time)")
    if getattr(args, "from_node", None) and not getattr(args, "watch", False):
        raise DoraError("--from NODE starts reruns from a checkpoint: it needs --watch")
    if getattr(args, "watch", False):
        from .watch import watch

        for flag, given in (("--serve-web", live.serve_web), ("--groot", getattr(args, "groot", None) is not None),
                            ("--snapshot", args.snapshot is not None)):
            if given:
                raise DoraError(f"--watch does not combine with {flag} yet (each rerun would need its own server or file)")

        return watch(args, door, start, live if live.live else None, pace,
                     world_options=dict(look=look, noise=noise, faults=faults, cabinet=cabinet))
    record = None
    if args.record:
        record = Path(args.record)
    elif not args.no_record and not live.live:  # watching live records to a file only with --record
        from .world.scenes import resolve_scene

        stem = Path(args.tree).stem if args.tree else scene_tree(resolve_scene(args.scene, args.seed, cabinet)[0]).stem
        RECORDINGS_DIR.mkdir(exist_ok=True)
        record = RECORDINGS_DIR / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}.rrd"
    outcome = run_mission(
        args.tree,
        scene=args.scene,
        door=door,
        start=start,
        seed=args.seed,
        record=record,
        time_limit=args.time_limit,
        progress=sys.stderr.isatty() and not args.json,
        snapshot=args.snapshot,
        nodes=nodes,
        warn=lambda line: print(f"dora-bt: {line}", file=sys.stderr),
        live=live if live.live else None,
        pace=pace,
        groot=getattr(args, "groot", None),
        look=look,
        noise=noise,
        faults=faults,
        **({"cabinet": cabinet} if cabinet else {}),
    )
    if sys.stderr.isatty() and not args.json:
        sys.stderr.write("\n")
    if args.json:
        print(json.dumps(outcome))
    else:
        print(f"{outcome['status']}: {outcome['reason']}")
        print(
            f"door at {outcome['door_angle_deg']:.1f} deg (peak {outcome['max_door_angle_deg']:.1f}) after "
            f"{outcome['sim_time_s']:.1f} s simulated ({outcome['wall_time_s']:.1f} s wall, {outcome['ticks']} ticks)"
        )
        if outcome["recording"]:
            print(f"recording: {outcome['recording']}  (open with: rerun {outcome['recording']})")
    if live.serve_web:
        _hold_web_viewer(outcome)
    return 0 if outcome["status"] == "SUCCESS" else 1


def _hold_web_viewer(outcome: dict) -> None:
    """The web viewer's server lives in this process: keep it up until Ctrl-C."""
    print(f"the web viewer stays up at {outcome.get('web_viewer')} until Ctrl-C", file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
