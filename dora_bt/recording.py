"""Rerun recording of a mission: one post-tick handler logs everything, on the timelines
``tick`` and ``sim_time``.

Entities:

* ``tree/graph`` the tree as a graph, nodes coloured by status; ``tree/state/<node>`` a
  state lane per node; ``tree/blackboard/<key>`` the entries that changed; ``events``.
* ``world/<body>`` body transforms every tick, their geoms (meshes, boxes, ...) once.
* ``world/camera`` pinhole + JPEG colour whenever the robot takes a frame, with the
  2-D detections; ``world/camera_depth`` the depth frame (half resolution, mm).
* ``world/estimate/*`` against ``world/truth/*``: door centre/normal, handle, hinge.
* ``world/hand/wrench`` the measured force, ``world/hand/v_ref`` and
  ``world/hand/v_ref_no_feedback`` (thesis Fig. 21).
* ``plots/*`` door angle (deg), radial force (N), hinge error (m), base speed (m/s).

Quaternions are handed to Rerun as xyzw (MuJoCo's are wxyz).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import py_trees
import rerun as rr
import rerun.blueprint as rrb

from .tree import TICK_DT, blackboard_value

TRUTH, ESTIMATE = (60, 180, 75), (50, 120, 230)
ARROW_COLOURS = {  # thesis Fig. 21: green with force feedback, red without
    "world/hand/v_ref": (60, 200, 60),
    "world/hand/v_ref_no_feedback": (220, 50, 50),
    "world/hand/wrench": (230, 130, 30),
    "world/estimate/hinge": ESTIMATE,
}
FLUSH_TICKS = 200  # ticks of series buffered before they are written
STATUS_COLOURS = {
    "INVALID": (150, 150, 150),
    "RUNNING": (230, 180, 30),
    "SUCCESS": (60, 180, 75),
    "FAILURE": (220, 50, 50),
    "SKIPPED": (110, 130, 200),
}


def xyzw(q_wxyz) -> list[float]:
    w, x, y, z = q_wxyz
    return [float(x), float(y), float(z), float(w)]


def default_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="world"),
                rrb.StateTimelineView(origin="tree/state", name="node states"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.Spatial2DView(origin="world/camera", name="wrist camera"),
                rrb.GraphView(origin="tree/graph", name="tree"),
                rrb.TimeSeriesView(origin="plots", name="plots"),
                rrb.TextLogView(origin="events", name="events"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class Recorder:
    """Writes one .rrd file; call it after every tick (``recorder(tree)``), then ``close()``.

    ``world`` is the simulated world (the recorder shows truth next to estimates; it is a
    tool for people, not an input to any behaviour).
    """

    def __init__(self, path: str | Path, world: Any, application_id: str = "dora-bt", events=None):
        from .world.sim import body_names, body_poses, geom_visuals

        self.path = Path(path)
        self.world = world
        self.events = events  # a runner.TickEvents run before this recorder: the tick's node events
        self._body_poses = body_poses
        self._body_entities = [f"world/{name}" for name in body_names(world.model)]
        self._body_rows: list[np.ndarray] = []  # one (nbody, 7) array per tick, wxyz
        self._body_ticks: list[tuple[int, float]] = []
        self.rec = rr.RecordingStream(application_id)
        self.rec.save(str(self.path), default_blueprint=default_blueprint())
        self.tick = 0
        self._last_frame_stamp = -1.0
        self._last_blackboard: dict[str, object] = {}
        self._last_logged: dict[str, object] = {}
        # Per-tick series (body transforms, scalars) go out in columns every FLUSH_TICKS
        # ticks: one send per entity instead of one log call per entity and tick.
        self._series: dict[str, tuple[str, list, list, list]] = {}
        self._nodes: list | None = None
        self._log_static(geom_visuals(world.model))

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
        rec.log(
            "world/camera",
            rr.Pinhole(image_from_camera=intr.K, resolution=[intr.width, intr.height], camera_xyz=rr.ViewCoordinates.RDF),
            static=True,
        )
        K_half = intr.K.copy()
        K_half[:2] *= 0.5
        rec.log(
            "world/camera_depth",
            rr.Pinhole(image_from_camera=K_half, resolution=[intr.width // 2, intr.height // 2], camera_xyz=rr.ViewCoordinates.RDF),
            static=True,
        )

    # -- every tick ---------------------------------------------------------------
    def __call__(self, tree: py_trees.trees.BehaviourTree) -> None:
        rec, world = self.rec, self.world
        if self._nodes is None:
            self._nodes = list(tree.root.iterate())  # the tree's shape does not change
        rec.set_time("tick", sequence=self.tick)
        rec.set_time("sim_time", duration=world.time)
        self._log_tree(tree)
        self._log_blackboard()
        self._body_rows.append(self._body_poses(world))
        self._body_ticks.append((self.tick, world.time))
        self._log_camera(tree)
        self._log_door(tree)
        self._append("scalar", "plots/base_speed_m_s", world.robot.odometry().v)
        self.tick += 1
        if self.tick % FLUSH_TICKS == 0:
            self._flush()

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
            self._body_rows.clear(), self._body_ticks.clear()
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
            edges = [(str(n.parent.id), str(n.id)) for n in nodes if n.parent is not None]
            rec.log("tree/graph", rr.GraphEdges(edges, graph_type="directed"), static=True)
            lanes = rr.StateConfiguration(
                values=list(STATUS_COLOURS), labels=list(STATUS_COLOURS), colors=list(STATUS_COLOURS.values())
            )
            for entity in self._node_entities:
                rec.log(entity, lanes, static=True)
        # A node's lane shows what it last returned (BehaviorTree.CPP resets a completed
        # child to idle within the same tick, often before anyone could see it), idle
        # once halted, or its status if it never ran.
        status = [getattr(n, "bt_last", (n.status,))[0].name for n in nodes]
        status = [s if s in STATUS_COLOURS else "INVALID" for s in status]
        if status != self._node_status:
            rec.log(
                "tree/graph",
                rr.GraphNodes(self._node_ids, labels=self._node_labels, colors=[STATUS_COLOURS[s] for s in status]),
            )
            for k, s in enumerate(status):
                if s != self._node_status[k]:
                    rec.log(self._node_entities[k], rr.StateChange(state=s))
            self._node_status = status
        for path, text in self.events.latest if self.events is not None else ():
            rec.log("events", rr.TextLog(f"[{path}] {text}", level="INFO"))

    def _log_blackboard(self) -> None:
        # Entries are immutable values: a new object (or a new plain value) is a change.
        storage = py_trees.blackboard.Blackboard.storage
        for key, value in storage.items():
            if key.startswith("/__literals__/"):
                continue  # the tree's literal port values, not data
            last = self._last_blackboard.get(key, _MISSING)
            if last is value or (isinstance(value, (str, int, float, bool)) and last == value):
                continue
            self._last_blackboard[key] = value
            self.rec.log(f"tree/blackboard/{_entity(key)}", rr.TextLog(_summary(value)))

    def _log_camera(self, tree) -> None:
        frame = getattr(self.world.robot, "last_frame", None)
        if frame is None or frame.stamp == self._last_frame_stamp:
            return
        self._last_frame_stamp = frame.stamp
        rec = self.rec
        T = frame.T_world_camera
        for path in ("world/camera", "world/camera_depth"):
            rec.log(path, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 80])
        if ok:
            rec.log("world/camera/image", rr.EncodedImage(contents=jpeg.tobytes(), media_type="image/jpeg"))
        depth_mm = (frame.depth[::2, ::2] * 1000).astype(np.uint16)
        rec.log("world/camera_depth/depth", rr.DepthImage(depth_mm, meter=1000.0))
        detections = [d for n in self._nodes for d in getattr(n, "last_detections", ())]
        if detections:
            rec.log(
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
        self._append("scalar", "plots/door_angle_deg", np.rad2deg(truth.angle))
        if self.tick == 0:  # the closed door's pose and hinge axis do not move
            rec.log("world/truth/door", rr.Arrows3D(origins=[truth.center], vectors=[0.3 * truth.normal], colors=[TRUTH]))
            rec.log("world/truth/hinge", rr.Arrows3D(origins=[truth.hinge_point - [0, 0, 1.0]], vectors=[[0, 0, 2.0]], colors=[TRUTH]))
            rec.log("world/truth/handle", rr.Points3D.from_fields(radii=[0.015], colors=[TRUTH]), static=True)
        self._append("point", "world/truth/handle", truth.handle_point)
        door = blackboard_value("door")
        if door is not None and hasattr(door, "center") and self._changed("door", door):
            rec.log(
                "world/estimate/door",
                rr.Arrows3D(origins=[door.center], vectors=[0.3 * np.asarray(door.normal)], colors=[ESTIMATE]),
            )
        handle = blackboard_value("handle")
        if handle is not None and hasattr(handle, "grasp_point") and self._changed("handle", handle):
            rec.log("world/estimate/handle", rr.Points3D([handle.grasp_point], radii=[0.015], colors=[ESTIMATE]))
        hinge_point = blackboard_value("hinge")
        for node in self._nodes:
            out = getattr(node, "control_output", None)
            if out is None or not self._changed(f"control/{node.name}", out):
                continue
            hinge_point = out.p_hinge_est
            hand = self.world.robot.hand_pose()[:3, 3]
            # Arrows scaled for the eye: 5 s of v_ref (m/s), 1 cm per N of force.
            self._append("arrow", "world/hand/v_ref", np.concatenate([hand, 5 * out.v_ref]))
            self._append("arrow", "world/hand/v_ref_no_feedback", np.concatenate([hand, 5 * out.v_ref_no_feedback]))
            self._append("scalar", "plots/radial_force_n", out.f_radial)
            wrench = getattr(node, "last_wrench_world", None)
            if wrench is not None:
                self._append("arrow", "world/hand/wrench", np.concatenate([hand, 0.01 * wrench]))
        if hinge_point is not None and self._changed("hinge", hinge_point):
            p = np.asarray(hinge_point, dtype=float)
            self._append("arrow", "world/estimate/hinge", np.concatenate([p - [0, 0, 1.0], [0.0, 0.0, 2.0]]))
            self._append("scalar", "plots/hinge_error_m", np.linalg.norm((p - truth.hinge_point)[:2]))

    def _changed(self, key: str, value) -> bool:
        """True (and remembered) when ``value`` differs from what was logged under ``key``."""
        last = self._last_logged.get(key, _MISSING)
        same = last is value or (isinstance(value, tuple) and last == value)
        if not same:
            self._last_logged[key] = value
        return not same

    def event(self, text: str, level: str = "INFO") -> None:
        self.rec.log("events", rr.TextLog(text, level=level))

    def close(self) -> None:
        """Write what is buffered, with one closing row after the last tick: the lanes'
        final states get a tick's width instead of none."""
        self._flush()
        if self._nodes is not None and self.tick > 0:
            self.rec.set_time("tick", sequence=self.tick)
            self.rec.set_time("sim_time", duration=self.world.time + TICK_DT)
            for entity, state in zip(self._node_entities, self._node_status):
                self.rec.log(entity, rr.StateChange(state=state))
        self.rec.flush()
        self.rec.disconnect()


_MISSING = object()


def _entity(name: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in name.strip("/")) or "root"


def _summary(value) -> str:
    text = repr(value)
    return text if len(text) < 400 else text[:397] + "..."
