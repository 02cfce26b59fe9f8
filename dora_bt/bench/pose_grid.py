"""``dora-bt bench pose-grid``: the thesis's door-pose test (§4.1, Fig. 17), on this stack.

Workshop scene, sensor noise on. The base stands 2.5, 3, 3.5 and 4 m from the door
plane, and for each distance:

* ``straight`` cases: heading square to the wall, lateral offsets 0, +-L/2, +-L and
  +-(L + 0.15 m), where L is the offset at which the whole leaf just stays in view
  (the last pair cuts the leaf at the image border: the thesis's edge cases);
* ``yaw`` cases: the base off to the side, facing the door's centre, so that the door
  is seen 15, 30 or 45 degrees off its normal.

Each case takes ``frames`` frames (5; 2 with ``--quick``), estimates the door in each
and fuses them. Errors are in the thesis's door-facing frame: dx along the door, dy up,
dz along its normal (m). A case the view check does not trust is measured again from the
viewpoint it proposes (the base is placed there: this is a perception bench). A handle
grid measures the grasp point from 0.8-1.5 m. Both hinge sides are run.

Prints a table per case, writes ``pose_grid.csv`` and ``pose_grid.png`` (median dx/dz
per position, as Fig. 17), and with ``--json`` one JSON object.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import cv2
import numpy as np

from .. import perception
from ..world import DoorSpec, World, build_scene

DISTANCES = (2.5, 3.0, 3.5, 4.0)
YAWS_DEG = (15.0, 30.0, 45.0)
HANDLE_DISTANCES = (0.8, 1.0, 1.2, 1.5)
HALF_HFOV = math.atan(320 / 615)  # rad, the D435i colour camera at 640x480
OUTLIER_M = 0.10  # a frame whose centre is this far off (or that sees no door) is an outlier


def _door_axes(truth):
    n = truth.normal / np.linalg.norm(truth.normal)
    up = np.array([0.0, 0.0, 1.0])
    along = np.cross(up, n)
    return along, up, n


def _measure(world, n_frames: int, detector, timings: list):
    """Per-frame estimates (or None) and the fused one, from where the robot stands."""
    world.step(0.05)
    estimates = []
    frame = det_kept = None
    for _ in range(n_frames):
        frame = world.robot.rgbd()
        t0 = time.perf_counter()
        est = det_kept = None
        for det in detector.detect(frame):
            if det.label == "door":
                est = perception.estimate_door_from_detection(frame, det)
                if est is not None:
                    det_kept = det
                    break
        timings.append(time.perf_counter() - t0)
        estimates.append(est)
        world.step(0.05)
    fused = perception.fuse_door_estimates(estimates)
    return estimates, (fused.estimate if fused else None), frame, det_kept


def _errors(est, truth) -> dict:
    along, up, n = _door_axes(truth)
    d = est.center - truth.center
    normal_err = math.degrees(math.acos(np.clip(abs(np.dot(est.normal_to_viewer, n)), -1, 1)))
    hinge_err = None if est.hinge_point is None else float(np.linalg.norm((est.hinge_point - truth.hinge_point)[:2]))
    return {
        "dx_m": float(d @ along),
        "dy_m": float(d @ up),
        "dz_m": float(d @ n),
        "center_error_m": float(np.linalg.norm(d)),
        "normal_error_deg": normal_err,
        "width_error_m": float(est.width - truth.width),
        "hinge_error_m": hinge_err,
        "hinge_side_ok": est.hinge_side == truth.hinge_side,
    }


def _cases(quick: bool, width: float):
    cases = []
    distances = DISTANCES if not quick else (2.5, 4.0)
    for D in distances:
        cam = D - 0.72  # the wrist camera sits ~0.72 m ahead of the base centre
        L = max(0.0, cam * math.tan(HALF_HFOV) - width / 2 - 0.05)
        laterals = (0.0, L / 2, -L / 2, L, -L, L + 0.15, -(L + 0.15)) if not quick else (0.0, L + 0.15)
        for lat in laterals:
            cases.append(("straight", D, lat, 0.0))
        for yaw in YAWS_DEG if not quick else (45.0,):
            for sign in (1, -1):
                lat = sign * D * math.tan(math.radians(yaw))
                cases.append(("yaw", D, lat, sign * yaw))
    return cases


def _pose(truth, D, lateral, facing_center: bool):
    along, _, n = _door_axes(truth)
    p = truth.center[:2] + n[:2] * D + along[:2] * lateral
    if facing_center:
        v = truth.center[:2] - p
        yaw = math.atan2(v[1], v[0])
    else:
        yaw = math.atan2(-n[1], -n[0])
    return float(p[0]), float(p[1]), yaw


def _handle_rows(world, truth, door_far, n_frames, detector, timings) -> list[dict]:
    along, _, n = _door_axes(truth)
    rows = []
    for cam in HANDLE_DISTANCES:
        for lat in (0.0, 0.15, -0.15):
            p = truth.handle_point_closed[:2] + n[:2] * (cam + 0.72) + along[:2] * lat
            world.reset(base_pose=(float(p[0]), float(p[1]), math.atan2(-n[1], -n[0])))
            world.step(0.05)
            handles = []
            for _ in range(n_frames):
                frame = world.robot.rgbd()
                t0 = time.perf_counter()
                near = perception.estimate_door(frame, detector)
                h = perception.estimate_handle(frame, near or door_far)
                timings.append(time.perf_counter() - t0)
                if h is not None:
                    handles.append(h)
                world.step(0.05)
            fused = perception.fuse_handle_estimates(handles) if handles else None
            err = None if fused is None else float(np.linalg.norm(fused.estimate.grasp_point - truth.handle_point_closed))
            rows.append({"camera_distance_m": cam, "lateral_m": lat, "handle_error_m": err, "found": len(handles)})
    return rows


def run(args) -> int:
    n_frames = 2 if args.quick else 5
    detector = perception.GeometricDoorDetector()
    rows, handle_rows, timings = [], [], []
    for hinge in ("left", "right"):
        world = World(build_scene("workshop", door=DoorSpec(hinge=hinge)), seed=0)
        truth = world.truth.door()
        for family, D, lat, yaw in _cases(args.quick, truth.width):
            world.reset(base_pose=_pose(truth, D, lat, facing_center=family == "yaw"))
            ests, fused, frame, det = _measure(world, n_frames, detector, timings)
            row = {"hinge": hinge, "family": family, "distance_m": D, "lateral_m": round(lat, 3), "yaw_deg": yaw}
            per_frame = [e for e in ests if e is not None]
            errs = [np.linalg.norm(e.center - truth.center) for e in per_frame]
            row["outlier_rate"] = float((sum(e > OUTLIER_M for e in errs) + len(ests) - len(per_frame)) / len(ests))
            row["detected"] = fused is not None
            if fused is None:
                rows.append(row)
                continue
            row.update(_errors(fused, truth))
            x, y, th = world.truth.base_pose()
            check = perception.check_view(frame, fused, det, base_pose=(x, y, th))
            row["trusted"] = check.trusted
            row["reasons"] = "+".join(check.reasons)
            final = row
            if not check.trusted:
                world.reset(base_pose=check.proposed_pose)
                _, refined, _, _ = _measure(world, n_frames, detector, timings)
                if refined is not None:
                    final = {f"remeasured_{k}": v for k, v in _errors(refined, truth).items()}
                    row.update(final)
            rows.append(row)
        handle_rows += [{"hinge": hinge, **r} for r in _handle_rows(world, truth, _far_door(world, truth, detector, timings), n_frames, detector, timings)]
        world.close()
    summary = _summarise(rows, handle_rows, timings)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(out / "pose_grid.csv", rows)
    _write_csv(out / "pose_grid_handle.csv", handle_rows)
    _plot(out / "pose_grid.png", rows)
    if args.json:
        print(json.dumps({**summary, "cases": rows, "handle_cases": handle_rows}))
        return 0
    _print(rows, handle_rows, summary)
    print(f"wrote {out / 'pose_grid.csv'}, {out / 'pose_grid_handle.csv'}, {out / 'pose_grid.png'}")
    return 0


def _far_door(world, truth, detector, timings):
    world.reset(base_pose=_pose(truth, 3.0, 0.0, facing_center=False))
    _, fused, _, _ = _measure(world, 3, detector, timings)
    return fused


def _final(row, key):
    return row.get(f"remeasured_{key}", row.get(key))


def _summarise(rows, handle_rows, timings) -> dict:
    seen = [r for r in rows if r["detected"]]
    raw = np.array([r["center_error_m"] for r in seen])
    final = np.array([_final(r, "center_error_m") for r in seen])
    centred = np.array([r["center_error_m"] for r in seen if r.get("trusted")])
    normals = np.array([r["normal_error_deg"] for r in seen])
    widths = np.abs([r["width_error_m"] for r in seen])
    hinges = np.array([_final(r, "hinge_error_m") for r in seen if _final(r, "hinge_error_m") is not None])
    handles = np.array([r["handle_error_m"] for r in handle_rows if r["handle_error_m"] is not None])
    p = lambda a, q: float(np.percentile(a, q)) if len(a) else None
    return {
        "cases_total": len(rows),
        "cases_detected": len(seen),
        "median_center_error_m": p(raw, 50),
        "p95_center_error_m": p(raw, 95),
        "median_center_error_after_remeasure_m": p(final, 50),
        "p95_center_error_after_remeasure_m": p(final, 95),
        "median_center_error_trusted_views_m": p(centred, 50),
        "median_normal_error_deg": p(normals, 50),
        "median_abs_width_error_m": p(widths, 50),
        "max_abs_width_error_m": float(widths.max()) if len(widths) else None,
        "median_hinge_error_m": p(hinges, 50),
        "p95_hinge_error_m": p(hinges, 95),
        "hinge_side_correct": f"{sum(bool(_final(r, 'hinge_side_ok')) for r in seen)}/{len(seen)}",
        "median_handle_error_m": p(handles, 50),
        "handle_cases_found": f"{len(handles)}/{len(handle_rows)}",
        "ms_per_frame_median": 1e3 * p(np.array(timings), 50),
        "ms_per_frame_p95": 1e3 * p(np.array(timings), 95),
    }


def _write_csv(path, rows) -> None:
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def _fmt(v, spec=".3f"):
    return "   -  " if v is None else format(v, spec)


def _print(rows, handle_rows, s) -> None:
    print(f"{'hinge':5} {'case':8} {'D m':>4} {'lat m':>6} {'yaw':>5} {'dx m':>7} {'dy m':>7} {'dz m':>7} "
          f"{'n deg':>6} {'w m':>7} {'out':>5} {'trust':>5} {'after m':>8}  reasons")
    for r in rows:
        if not r["detected"]:
            print(f"{r['hinge']:5} {r['family']:8} {r['distance_m']:4.1f} {r['lateral_m']:6.2f} {r['yaw_deg']:5.0f}  no door detected")
            continue
        print(
            f"{r['hinge']:5} {r['family']:8} {r['distance_m']:4.1f} {r['lateral_m']:6.2f} {r['yaw_deg']:5.0f} "
            f"{r['dx_m']:7.3f} {r['dy_m']:7.3f} {r['dz_m']:7.3f} {r['normal_error_deg']:6.2f} {r['width_error_m']:7.3f} "
            f"{r['outlier_rate']:5.2f} {str(r['trusted']):>5} {_fmt(r.get('remeasured_center_error_m'), '8.3f')}  {r['reasons']}"
        )
    print("handle grasp point (m) by camera distance:")
    for r in handle_rows:
        print(f"  {r['hinge']:5} {r['camera_distance_m']:.1f} m, lateral {r['lateral_m']:+.2f} m: {_fmt(r['handle_error_m'])}")
    for k, v in s.items():
        print(f"{k:40s} {v if not isinstance(v, float) else round(v, 4)}")


def _plot(path, rows) -> None:
    """Median dx (blue) and dz (orange) per position and distance, as thesis Fig. 17."""
    distances = sorted({r["distance_m"] for r in rows})
    panel_w, panel_h = 640, 220
    img = np.full((panel_h * len(distances), panel_w, 3), 255, np.uint8)
    scale = panel_h * 0.4 / 0.1  # px per m: +-0.1 m spans most of a panel
    for k, D in enumerate(distances):
        sub = [r for r in rows if r["distance_m"] == D and r["detected"] and r["hinge"] == "left"]
        sub.sort(key=lambda r: (r["family"] != "straight", r["lateral_m"]))
        y0 = k * panel_h + panel_h // 2
        cv2.line(img, (40, y0), (panel_w - 10, y0), (0, 0, 0), 1)
        cv2.putText(img, f"{D:.1f} m", (5, k * panel_h + 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1)
        step = (panel_w - 60) / max(1, len(sub))
        for i, r in enumerate(sub):
            x = int(50 + i * step)
            for j, (key, colour) in enumerate((("dx_m", (200, 120, 30)), ("dz_m", (30, 140, 240)))):
                h = int(np.clip(r[key] * scale, -panel_h * 0.45, panel_h * 0.45))
                cv2.rectangle(img, (x + j * 8, y0), (x + j * 8 + 7, y0 - h), colour, -1)
            label = f"{r['lateral_m']:+.1f}" if r["family"] == "straight" else f"{r['yaw_deg']:+.0f}d"
            cv2.putText(img, label, (x - 4, k * panel_h + panel_h - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1)
    cv2.putText(img, "median dx (blue), dz (orange); +-10 cm full scale", (120, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    cv2.imwrite(str(path), img)
