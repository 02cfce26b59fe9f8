"""Rerun recording of a mission: one post-tick handler logs everything, on the timelines
``tick`` and ``sim_time``, to a file, a viewer, or both (:class:`Sinks`).

Entities:

* ``tree/text`` the tree as an indented list, each node with its state, on every change;
  ``tree/graph`` the same as a graph laid out as a tree; ``tree/state/<node path>`` a state
  lane per node (what it last returned), with one closing row after the last tick;
  ``tree/blackboard/<key>`` the entries that changed; ``events/<node>`` what nodes
  report (``events/mission`` the outcome); ``summary`` the outcome and the tree's file.
* ``world/<body>`` body transforms every tick, their geoms (meshes, boxes, ...) once.
* ``world/camera_live`` the wrist camera as a person would watch it: a small JPEG stream
  (320x240, 2 Hz) with its pose every tick. ``world/camera`` the frames perception took,
  full size, with its 2-D detections; ``world/camera_depth`` their depth (half size, mm),
  kept out of the 3-D view by default.
* ``world/estimate/*`` against ``world/truth/*``: door centre/normal, handle, hinge.
* ``world/hand/wrench`` the measured force, ``world/hand/v_ref`` and
  ``world/hand/v_ref_no_feedback`` (thesis Fig. 21).
* ``plots/<unit>/*``, one panel each: ``angle`` (deg), ``force`` (N: radial, |F|, the
  limit), ``hinge`` (error, m), ``speed`` (m/s).

Quaternions are handed to Rerun as xyzw (MuJoCo's are wxyz). Ground truth (``world``) is
drawn next to the estimates; it is a tool for people, not an input to any behaviour.
"""

from __future__ import annotations

import json
import re
import time
import urllib.parse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import py_trees
import rerun as rr
import rerun.blueprint as rrb

from .tree import TICK_DT

TRUTH, ESTIMATE = (60, 180, 75), (50, 120, 230)
ARROW_COLOURS = {  # thesis Fig. 21: green with force feedback, red without
    "world/hand/v_ref": (60, 200, 60),
    "world/hand/v_ref_no_feedback": (220, 50, 50),
    "world/hand/wrench": (230, 130, 30),
    "world/estimate/hinge": ESTIMATE,
}
FLUSH_TICKS = 1000  # ticks of series buffered before they are written to a file
FLUSH_TICKS_LIVE = 10  # ... and to a viewer that is watching (0.5 s of simulated time)
STATUS_COLOURS = {
    "INVALID": (150, 150, 150),
    "RUNNING": (230, 180, 30),
    "SUCCESS": (60, 180, 75),
    "FAILURE": (220, 50, 50),
    "SKIPPED": (110, 130, 200),
}
STATUS_MARKS = {"INVALID": "·", "RUNNING": "▶", "SUCCESS": "✔", "FAILURE": "✘", "SKIPPED": "↷"}
LIVE_SIZE = (320, 240)  # px, the live wrist-camera stream
LIVE_PERIOD = 0.5  # s of simulated time between two live frames, at most (2 Hz)
BUDGET = 0.16  # the recorder's share of the run's wall time that a live frame may not push it past
_UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


def xyzw(q_wxyz) -> list[float]:
    w, x, y, z = q_wxyz
    return [float(x), float(y), float(z), float(w)]


def default_blueprint(eye: tuple | None = None) -> rrb.Blueprint:
    """The layout a recording opens with. ``eye``: ``(position, look_target)`` of the 3-D
    view (behind the robot at the start, looking at the door)."""
    eye_controls = None
    if eye is not None:
        eye_controls = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=eye[0], look_target=eye[1], eye_up=[0, 0, 1])
    events = rrb.TextLogView(
        origin="events",
        name="events",
        columns=rrb.TextLogColumns(text_log_columns=[
            rrb.encodings.TextLogColumn(rrb.encodings.TextLogColumnKind.Body),
            rrb.encodings.TextLogColumn(rrb.encodings.TextLogColumnKind.EntityPath),
            rrb.encodings.TextLogColumn(rrb.encodings.TextLogColumnKind.LogLevel, visible=False),
        ]),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="world", contents=["+ world/**", "- world/camera_depth/**", "- world/camera/**"],
                                  eye_controls=eye_controls),
                rrb.StateTimelineView(origin="tree/state", name="node states"),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.Tabs(
                    rrb.Spatial2DView(origin="world/camera_live", name="wrist camera"),
                    rrb.Spatial2DView(origin="world/camera", name="perception frames"),
                    rrb.Spatial2DView(origin="world/camera_depth", name="depth"),
                ),
                rrb.Tabs(
                    rrb.TextDocumentView(origin="tree/text", name="tree"),
                    rrb.GraphView(origin="tree/graph", name="tree graph"),
                    rrb.TextDocumentView(origin="summary", name="mission summary"),
                ),
                rrb.Grid(
                    rrb.TimeSeriesView(origin="plots/angle", name="door angle (deg)"),
                    rrb.TimeSeriesView(origin="plots/force", name="force (N)"),
                    rrb.TimeSeriesView(origin="plots/hinge", name="hinge error (m)"),
                    rrb.TimeSeriesView(origin="plots/speed", name="speed (m/s)"),
                    grid_columns=2,
                ),
                events,
                row_shares=[3, 3, 3, 2],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


@dataclass(frozen=True)
class Sinks:
    """Where a recording goes: a file (``path``, written as ``<path>.part`` until the run
    ends), a running viewer (``connect``: its gRPC URL, ``rerun+http://...``), a viewer
    started for it (``spawn``), Rerun's web viewer hosted here (``serve_web``)."""

    path: Path | None = None
    connect: str | None = None
    spawn: bool = False
    serve_web: bool = False
    web_port: int | None = None  # the web viewer's HTTP port (default 9090)

    @property
    def live(self) -> bool:
        return bool(self.connect or self.spawn or self.serve_web)


def _tree_layout(nodes: list, parent_of) -> dict[int, tuple[float, float]]:
    """A tree's drawing: leaves side by side in tree order, a parent above its children's middle."""
    positions: dict[int, tuple[float, float]] = {}
    next_x = [0.0]

    def place(node, depth: int) -> float:
        if not node.children:
            x = next_x[0]
            next_x[0] += 140.0
        else:
            xs = [place(child, depth + 1) for child in node.children]
            x = (xs[0] + xs[-1]) / 2
        positions[id(node)] = (x, 90.0 * depth)
        return x

    roots = [n for n in nodes if parent_of(n) is None]
    for root in roots:
        place(root, 0)
    return positions


class Recorder:
    """Writes one recording; call it after every tick (``recorder(tree)``), then ``close()``.

    ``world`` is the simulated world; ``sinks`` where the recording goes (a plain path
    means a file); ``tree_path`` is named in the summary."""

    timing_part = "recording"  # what a timed tick loop charges this handler's calls to

    def __init__(self, sinks: Sinks | str | Path, world: Any, application_id: str = "dora-bt", events=None,
                 tree_path: str | Path | None = None, recording_id: str | None = None):
        from .world.sim import body_names, body_poses, geom_visuals

        sinks = sinks if isinstance(sinks, Sinks) else Sinks(path=Path(sinks))
        self.sinks = sinks
        self.path = sinks.path
        self.world = world
        self.events = events  # a runner.TickEvents run before this recorder: the tick's node events
        self.tree_path = tree_path
        self._body_poses = body_poses
        self._body_entities = [f"world/{name}" for name in body_names(world.model)]
        self._body_rows: list[np.ndarray] = []  # one (nbody, 7) array per tick, wxyz
        self._camera_rows: list[np.ndarray] = []  # the wrist camera's pose (4x4) per tick
        self._body_ticks: list[tuple[int, float]] = []
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        self._open(sinks, default_blueprint(self._eye()))
        self.tick = 0
        self._now: tuple[int, float] | None = None  # (tick, sim time) of the tick being recorded
        self._stamped = False
        self._last_frame_stamp = -1.0
        self._next_live = 0.0
        self._last_blackboard: dict[str, object] = {}
        self._last_logged: dict[str, object] = {}
        self._skip_keys: dict[str, bool] = {}  # blackboard keys the recorder leaves out, by key
        # Per-tick series (body transforms, scalars) go out in columns every FLUSH_TICKS
        # ticks: one send per entity instead of one log call per entity and tick.
        self._series: dict[str, tuple[str, list, list, list]] = {}
        self._nodes: list | None = None
        self.cost_s = 0.0  # wall time spent recording (s)
        self.live_frames = 0
        self._wall0: float | None = None
        self._live_cost = 0.005  # s per live frame, a running estimate
        self._log_static(geom_visuals(world.model))
        world.preview(*LIVE_SIZE)  # open the stream's renderer (its GL context) before the run's clock starts

    def _open(self, sinks: Sinks, blueprint: rrb.Blueprint) -> None:
        self.web_url = None
        outputs = []
        if sinks.path is not None:
            outputs.append(rr.FileSink(str(sinks.path)))
        if sinks.spawn:
            rr.spawn(connect=False)
        if sinks.connect or sinks.spawn:
            outputs.append(rr.GrpcSink(sinks.connect) if sinks.connect else rr.GrpcSink())
        if sinks.serve_web:
            grpc_url = rr.serve_grpc(grpc_port=_free_port(), recording=self.rec, default_blueprint=blueprint)
            port = sinks.web_port or 9090
            rr.serve_web_viewer(web_port=port, open_browser=False, connect_to=grpc_url)
            self.web_url = f"http://localhost:{port}/?url={urllib.parse.quote(grpc_url, safe='')}"
        if outputs:
            self.rec.set_sinks(*outputs, default_blueprint=blueprint)

    def _eye(self):
        """Behind the robot at the start, 2.2 m up, looking past it at the door."""
        truth = self.world.truth
        x, y, yaw = truth.base_pose()
        door = truth.door().center
        forward = np.array([np.cos(yaw), np.sin(yaw)])
        eye = np.array([x, y]) - 2.2 * forward
        target = (np.array([x, y]) + np.asarray(door[:2])) / 2
        return [float(eye[0]), float(eye[1]), 2.4], [float(target[0]), float(target[1]), 0.9]

    # -- once ------------------------------------------------------------------
    def _log_static(self, geoms) -> None:
        rec = self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for k, g in enumerate(geoms):
            base = "world" if g.body == "world" else f"world/{g.body}"
            path = f"{base}/geom_{k}"
            colour = (np.asarray(g.rgba) * 255).astype(np.uint8)
            rec.log(path, rr.Transform3D(translation=g.pos, quaternion=xyzw(g.quat)), static=True)
            if g.kind == "box":
                rec.log(path, rr.Boxes3D(half_sizes=[g.size], colors=[colour], fill_mode="solid"), static=True)
            elif g.kind == "plane":
                half = [g.size[0] or 10, g.size[1] or 10, 0.001]
                rec.log(path, rr.Boxes3D(half_sizes=[half], colors=[colour], fill_mode="solid"), static=True)
            elif g.kind == "cylinder":
                rec.log(path, rr.Cylinders3D(lengths=[2 * g.size[1]], radii=[g.size[0]], colors=[colour], fill_mode="solid"), static=True)
            elif g.kind == "capsule":
                rec.log(
                    path,
                    rr.Capsules3D(lengths=[2 * g.size[1]], radii=[g.size[0]], translations=[[0, 0, -g.size[1]]], colors=[colour]),
                    static=True,
                )
            elif g.kind == "sphere":
                rec.log(path, rr.Ellipsoids3D(half_sizes=[[g.size[0]] * 3], colors=[colour], fill_mode="solid"), static=True)
            elif g.kind == "mesh":
                rec.log(
                    path,
                    rr.Mesh3D(vertex_positions=g.vertices, triangle_indices=g.faces, albedo_factor=colour),
                    static=True,
                )
        for entity, colour in ARROW_COLOURS.items():
            rec.log(entity, rr.Arrows3D.from_fields(colors=[colour]), static=True)
        intr = self.world.intrinsics
        for entity, scale in (("world/camera", 1.0), ("world/camera_depth", 0.5), ("world/camera_live", LIVE_SIZE[0] / intr.width)):
            K = intr.K.copy()
            K[:2] *= scale
            rec.log(
                entity,
                rr.Pinhole(image_from_camera=K, resolution=[round(intr.width * scale), round(intr.height * scale)],
                           camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.15),
                static=True,
            )
        rec.log("plots/force/limit_n", rr.SeriesLines(colors=[(220, 50, 50)], names=["force limit"], widths=[1.0]), static=True)

    # -- every tick ---------------------------------------------------------------
    def __call__(self, tree: py_trees.trees.BehaviourTree) -> None:
        t0 = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = t0
        self._record(tree)
        self.cost_s += time.perf_counter() - t0

    def _record(self, tree: py_trees.trees.BehaviourTree) -> None:
        world = self.world
        if self._nodes is None:
            self._nodes = list(tree.root.iterate())  # the tree's shape does not change
        # The timelines are set when this tick first logs something: most ticks log
        # only into the column buffers, which carry their own times.
        self._now, self._stamped = (self.tick, world.time), False
        self._log_tree(tree)
        self._log_blackboard()
        self._body_rows.append(self._body_poses(world))
        self._camera_rows.append(world.T_world_camera())
        self._body_ticks.append((self.tick, world.time))
        self._log_camera(tree)
        self._log_live(world)
        self._log_door(tree)
        odom = world.robot.odometry()
        self._append("scalar", "plots/speed/base_m_s", odom.v)
        self.tick += 1
        if self.tick % (FLUSH_TICKS_LIVE if self.sinks.live else FLUSH_TICKS) == 0:
            self._flush()

    def _log(self, entity: str, archetype) -> None:
        """``rec.log`` at this tick's times."""
        if not self._stamped and self._now is not None:
            self.rec.set_time("tick", sequence=self._now[0])
            self.rec.set_time("sim_time", duration=self._now[1])
            self._stamped = True
        self.rec.log(entity, archetype)

    def _append(self, kind: str, entity: str, value) -> None:
        series = self._series.setdefault(entity, (kind, [], [], []))
        series[1].append(self.tick)
        series[2].append(self.world.time)
        series[3].append(value)

    def _flush(self) -> None:
        if self._body_rows:
            poses = np.stack(self._body_rows)  # (ticks, bodies, 7)
            ticks, times = zip(*self._body_ticks)
            indexes = [rr.TimeColumn("tick", sequence=ticks), rr.TimeColumn("sim_time", duration=times)]
            for b, entity in enumerate(self._body_entities):
                quat_xyzw = poses[:, b, [4, 5, 6, 3]]
                columns = rr.Transform3D.columns(translation=poses[:, b, :3], quaternion=quat_xyzw)
                self.rec.send_columns(entity, indexes=indexes, columns=columns)
            cameras = np.stack(self._camera_rows)
            columns = rr.Transform3D.columns(translation=cameras[:, :3, 3], mat3x3=cameras[:, :3, :3])
            self.rec.send_columns("world/camera_live", indexes=indexes, columns=columns)
            self._body_rows.clear(), self._camera_rows.clear(), self._body_ticks.clear()
        for entity, (kind, ticks, times, values) in self._series.items():
            if not ticks:
                continue
            indexes = [rr.TimeColumn("tick", sequence=ticks), rr.TimeColumn("sim_time", duration=times)]
            v = np.asarray(values, dtype=float)
            if kind == "arrow":
                columns = rr.Arrows3D.columns(origins=v[:, :3], vectors=v[:, 3:])
            elif kind == "point":
                columns = rr.Points3D.columns(positions=v)
            else:
                columns = rr.Scalars.columns(scalars=v)
            self.rec.send_columns(entity, indexes=indexes, columns=columns)
            ticks.clear(), times.clear(), values.clear()

    def _log_tree(self, tree) -> None:
        rec = self.rec
        nodes = self._nodes
        if self.tick == 0:
            self._node_ids = [str(n.id) for n in nodes]
            self._node_labels = [n.name for n in nodes]
            self._node_entities = [f"tree/state/{_entity(getattr(n, 'bt_path', n.name))}" for n in nodes]
            self._node_status = [None] * len(nodes)
            self._node_raw = None
            self._depth = {id(n): _depth(n) for n in nodes}
            self._preorder = _preorder(tree.root)
            edges = [(str(n.parent.id), str(n.id)) for n in nodes if n.parent is not None]
            rec.log("tree/graph", rr.GraphEdges(edges, graph_type="directed"), static=True)
            layout = _tree_layout(nodes, lambda n: n.parent if n.parent in nodes else None)
            self._positions = [layout[id(n)] for n in nodes]
            lanes = rr.StateConfiguration(
                values=list(STATUS_COLOURS), labels=list(STATUS_COLOURS), colors=list(STATUS_COLOURS.values())
            )
            for entity in self._node_entities:
                rec.log(entity, lanes, static=True)
        # A node's lane shows what it last returned (BehaviorTree.CPP resets a completed
        # child to idle within the same tick, often before anyone could see it), idle
        # once halted, or its status if it never ran.
        raw = [getattr(n, "bt_last", (n.status,))[0] for n in nodes]
        if raw != self._node_raw:  # enum members compare fast; their names are built on a change only
            self._node_raw = raw
            status = [s.name for s in raw]
            status = [s if s in STATUS_COLOURS else "INVALID" for s in status]
        else:
            status = self._node_status
        if status != self._node_status:
            self._log(
                "tree/graph",
                rr.GraphNodes(self._node_ids, labels=self._node_labels, colors=[STATUS_COLOURS[s] for s in status],
                              positions=self._positions, show_labels=True),
            )
            for k, s in enumerate(status):
                if s != self._node_status[k]:
                    self._log(self._node_entities[k], rr.StateChange(state=s))
            self._node_status = status
            by_node = {id(n): s for n, s in zip(nodes, status)}
            self._log("tree/text", rr.TextDocument(self._tree_text(by_node), media_type="text/markdown"))
        for path, text in self.events.latest if self.events is not None else ():
            name = path.rsplit("/", 1)[-1].split("::")[0]
            self._log(f"events/{_entity(name)}", rr.TextLog(text, level="INFO"))

    def _tree_text(self, status: dict[int, str]) -> str:
        lines = [f"t = {self.world.time:.2f} s, tick {self.tick}", ""]
        for node in self._preorder:
            if id(node) not in status:
                continue
            state = status[id(node)]
            kind = getattr(node, "bt_id", type(node).__name__)
            label = f"**{node.name}**" if state == "RUNNING" else node.name
            extra = f" `{kind}`" if kind != node.name else ""
            lines.append("  " * (self._depth[id(node)]) + f"- {STATUS_MARKS[state]} {label}{extra} · {state.lower()}")
        return "\n".join(lines)

    def _log_blackboard(self) -> None:
        # Entries are immutable values: a new object (or a new plain value) is a change.
        storage = py_trees.blackboard.Blackboard.storage
        skip = self._skip_keys
        for key, value in storage.items():
            skipped = skip.get(key)
            if skipped is None:
                skipped = skip[key] = key.startswith("/__literals__/") or bool(_UUID.search(key))
            if skipped:
                continue  # the tree's literal port values, and py_trees' private port keys
            last = self._last_blackboard.get(key, _MISSING)
            if last is value or (isinstance(value, (str, int, float, bool)) and last == value):
                continue
            self._last_blackboard[key] = value
            self._log(f"tree/blackboard/{_entity(key)}", rr.TextLog(_summary(value)))

    def _log_live(self, world) -> None:
        """The wrist camera as a stream a person can watch (not what perception saw): a frame
        every LIVE_PERIOD s of simulated time at most, and only while the recorder's cost
        stays within BUDGET of the run's wall time (the rate adapts to the machine)."""
        if world.time + 1e-9 < self._next_live:
            return
        elapsed = time.perf_counter() - self._wall0
        if self.live_frames and self.cost_s + self._live_cost > BUDGET * elapsed:
            return
        t0 = time.perf_counter()
        self._next_live = world.time + LIVE_PERIOD
        rgb = world.preview(*LIVE_SIZE)
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 75])
        if ok:
            self._log("world/camera_live/image", rr.EncodedImage(contents=jpeg.tobytes(), media_type="image/jpeg"))
            self.live_frames += 1
        self._live_cost = 0.8 * self._live_cost + 0.2 * (time.perf_counter() - t0)

    def _log_camera(self, tree) -> None:
        """The frames perception took (full size, with its detections)."""
        frame = getattr(self.world.robot, "last_frame", None)
        if frame is None or frame.stamp == self._last_frame_stamp:
            return
        self._last_frame_stamp = frame.stamp
        T = frame.T_world_camera
        for path in ("world/camera", "world/camera_depth"):
            self._log(path, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 80])
        if ok:
            self._log("world/camera/image", rr.EncodedImage(contents=jpeg.tobytes(), media_type="image/jpeg"))
        depth_mm = (frame.depth[::2, ::2] * 1000).astype(np.uint16)
        self._log("world/camera_depth/depth", rr.DepthImage(depth_mm, meter=1000.0, colormap="turbo"))
        detections = [d for n in self._nodes for d in getattr(n, "last_detections", ())]
        if detections:
            self._log(
                "world/camera/image/detections",
                rr.Boxes2D(
                    mins=[[d.x0, d.y0] for d in detections],
                    sizes=[[d.x1 - d.x0, d.y1 - d.y0] for d in detections],
                    labels=[f"{d.label} {d.score:.2f}" for d in detections],
                ),
            )

    def _log_door(self, tree) -> None:
        rec = self.rec
        truth = self.world.truth.door()
        self._append("scalar", "plots/angle/door_deg", np.rad2deg(truth.angle))
        if self.tick == 0:  # the closed door's pose and hinge axis do not move
            self._log("world/truth/door", rr.Arrows3D(origins=[truth.center], vectors=[0.3 * truth.normal], colors=[TRUTH]))
            self._log("world/truth/hinge", rr.Arrows3D(origins=[truth.hinge_point - [0, 0, 1.0]], vectors=[[0, 0, 2.0]], colors=[TRUTH]))
            rec.log("world/truth/handle", rr.Points3D.from_fields(radii=[0.015], colors=[TRUTH]), static=True)
        self._append("point", "world/truth/handle", truth.handle_point)
        door, handle, hinge_point = _blackboard_values(("door", "handle", "hinge"))
        if door is not None and hasattr(door, "center") and self._changed("door", door):
            self._log(
                "world/estimate/door",
                rr.Arrows3D(origins=[door.center], vectors=[0.3 * np.asarray(door.normal)], colors=[ESTIMATE]),
            )
        if handle is not None and hasattr(handle, "grasp_point") and self._changed("handle", handle):
            self._log("world/estimate/handle", rr.Points3D([handle.grasp_point], radii=[0.015], colors=[ESTIMATE]))
        for node in self._nodes:
            out = getattr(node, "control_output", None)
            if out is None or not self._changed(f"control/{getattr(node, 'bt_path', node.name)}", out):
                continue
            hinge_point = out.p_hinge_est
            hand = self.world.robot.hand_pose()[:3, 3]
            # Arrows scaled for the eye: 5 s of v_ref (m/s), 1 cm per N of force.
            self._append("arrow", "world/hand/v_ref", np.concatenate([hand, 5 * out.v_ref]))
            self._append("arrow", "world/hand/v_ref_no_feedback", np.concatenate([hand, 5 * out.v_ref_no_feedback]))
            self._append("scalar", "plots/force/radial_n", out.f_radial)
            limit = getattr(node, "force_limit", None)
            if limit is not None:
                self._append("scalar", "plots/force/limit_n", limit)
            wrench = getattr(node, "last_wrench_world", None)
            if wrench is not None:
                self._append("arrow", "world/hand/wrench", np.concatenate([hand, 0.01 * wrench]))
                self._append("scalar", "plots/force/hand_n", float(np.linalg.norm(wrench)))
        if hinge_point is not None and self._changed("hinge", hinge_point):
            p = np.asarray(hinge_point, dtype=float)
            self._append("arrow", "world/estimate/hinge", np.concatenate([p - [0, 0, 1.0], [0.0, 0.0, 2.0]]))
            self._append("scalar", "plots/hinge/error_m", np.linalg.norm((p - truth.hinge_point)[:2]))

    def _changed(self, key: str, value) -> bool:
        """True (and remembered) when ``value`` differs from what was logged under ``key``."""
        last = self._last_logged.get(key, _MISSING)
        same = last is value or (isinstance(value, tuple) and last == value)
        if not same:
            self._last_logged[key] = value
        return not same

    def event(self, text: str, level: str = "INFO") -> None:
        self._log("events/mission", rr.TextLog(text, level=level))

    def close(self, outcome: dict | None = None) -> None:
        """Write what is buffered, with one closing row after the last tick (the lanes'
        final states get a tick's width instead of none) and the mission summary."""
        self._flush()
        if self._nodes is not None and self.tick > 0:
            self.rec.set_time("tick", sequence=self.tick)
            self.rec.set_time("sim_time", duration=self.world.time + TICK_DT)
            for entity, state in zip(self._node_entities, self._node_status):
                self.rec.log(entity, rr.StateChange(state=state))
        if outcome is not None:
            text = [f"# {outcome.get('status')}: {outcome.get('reason')}", ""]
            if self.tree_path is not None:
                text.append(f"tree: `{self.tree_path}`")
            text += ["", "```json", json.dumps(outcome, indent=2, default=str), "```"]
            self.rec.log("summary", rr.TextDocument("\n".join(text), media_type="text/markdown"), static=True)
        self.rec.flush()
        if self.sinks.serve_web:  # the web viewer's server is this stream's sink: keep both up
            _SERVING.append(self.rec)
        else:
            self.rec.disconnect()


_MISSING = object()
_SERVING: list = []  # streams whose gRPC server a web viewer still reads, for the process's life


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _blackboard_values(names: tuple[str, ...]) -> list:
    """:func:`dora_bt.tree.blackboard_value` of several names, in one pass over the blackboard."""
    found: dict[str, object] = {}
    for key, value in py_trees.blackboard.Blackboard.storage.items():
        name = key[key.rfind("/") + 1:]
        if name in names and name not in found and not key.startswith("/__literals__/"):
            found[name] = value
    return [found.get(name) for name in names]


def _depth(node) -> int:
    depth = 0
    while node.parent is not None:
        node, depth = node.parent, depth + 1
    return depth


def _preorder(node) -> list:
    out = [node]
    for child in node.children:
        out += _preorder(child)
    return out


def _entity(name: str) -> str:
    """An entity path from a node path: its / separators kept, other odd characters replaced."""
    return "/".join("".join(c if c.isalnum() or c in "_-" else "_" for c in part) for part in name.strip("/").split("/")) or "root"


def _summary(value) -> str:
    text = repr(value)
    return text if len(text) < 400 else text[:397] + "..."
