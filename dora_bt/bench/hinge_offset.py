"""``dora-bt bench hinge-offset``: the hinge-offset test of thesis 4.2.1, on a 0.9 m
latched lever door (``--object door``, the default) or on the thesis's own box lid
(``--object lid``: its Table 3 grid, printed beside the thesis's results).

The robot's base is parked at :func:`dora_bt.skills.standoff_base_pose` of the *true*
door (no perception here) and the whole skill sequence runs (approach, grasp,
unlatch, adaptive open, release). Only the hinge estimate handed to the opening law
is wrong: moved along the door plane (towards the handle for ``offset_frac > 0``, a
radius too small) by ``offset_frac`` of the true handle-to-hinge radius (0.77 m):
+-2, 4, ... 50 % (``--quick``: +-10, 30, 50 %), each with and without force feedback in
``v_ref`` (:class:`dora_bt.control.AdaptiveConfig` ``force_feedback``; the hinge
estimate still adapts, as in the thesis), for a pull and a push door. Sensor noise
on (F/T noise and bias).

Per case (figures named with units): ``success`` = the true door angle reached
90 deg, the grasp was kept and the force limit (80 N) never tripped;
``time_to_90_s`` from the start of the pull to the true 90 deg; ``peak_force_n``
(filtered, tared |F| during the pull); ``median_radial_force_n`` (the law's F_r;
desired 2 N); ``initial_/final_hinge_error_m`` (horizontal, estimate vs truth);
``grasp_slip_m``: how far the hand-to-true-grasp-point distance moved from its value
at the start of the pull (max over the pull).

Writes ``hinge_offset.csv`` and ``hinge_offset_paths.png`` (top view: hand paths vs
the true arc, thesis Fig. 21) into ``--out``; ``--json`` prints one JSON object.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ..control import AdaptiveConfig, scaled_to_radius
from ..errors import InvalidSpec
from ..skills import DoorTarget, Unlatch, door_opening_skills, run_sequence, standoff_base_pose
from ..world import DoorSpec, World, build_scene
from ..world.door import LID_HANDLE_LENGTH

DOOR_WIDTH = 0.9  # m
FORCE_LIMIT = 80.0  # N
# What every case *with* force feedback must reach (issue 10: the law to +-50 %): the
# door at 90 deg within 15 s, |F| <= 40 N, the median F_r within 1 N of the desired 2 N.
TARGETS = {"time_to_90_s": 15.0, "peak_force_n": 40.0, "median_radial_band_n": 1.0, "grasp_slip_m": 0.005}


def offsets(quick: bool) -> list[float]:
    mags = [0.10, 0.30, 0.50] if quick else [round(0.02 * k, 2) for k in range(1, 26)]
    return [s * m for m in mags for s in (1.0, -1.0)]


# The thesis's Table 3 (4.2.2) on its box lid: the initial hinge estimate moved by
# +-0.006 .. 0.030 m, with (Table 4) and without (Table 5) force feedback in v_ref.
THESIS_TABLE3 = {
    True: {0.006: True, -0.006: True, 0.012: True, -0.012: True, 0.018: True, -0.018: False, 0.024: True,
           -0.024: True, 0.030: False, -0.030: False},
    False: {0.006: False, -0.006: False, 0.012: True, -0.012: False, 0.018: False, -0.018: False, 0.024: True,
            -0.024: True, 0.030: False, -0.030: True},
}
# The lid's law: the door's gains scaled to the lid's radius (scaled_to_radius), and a
# loop gain a quarter of the door's. The arm alone (the base stays put by the table)
# holding a short, stiff lid closes a stiffer radial loop than arm and base on a door:
# at alpha 0.002 F_r swung +-30 N and the peaks reached 38-78 N on this grid; at 0.0005
# they stay at 22-30 N.
LID_ALPHA = 0.0005


def lid_offsets(quick: bool) -> list[float]:
    """The thesis's grid (m): +-0.006 .. 0.030 (``--quick``: +-0.006, 0.030)."""
    mags = [0.006, 0.030] if quick else [round(0.006 * k, 3) for k in range(1, 6)]
    return [s * m for m in mags for s in (1.0, -1.0)]


def run_case(opens: str, offset_frac: float, force_feedback: bool, seed: int = 0, obj: str = "door",
             offset_m: float | None = None) -> dict:
    """One opening; returns the figures of the module docstring plus the hand path.
    ``offset_m`` (m), where given, sets the offset instead of ``offset_frac``.

    ``obj="lid"``: the ``door-opening`` scene's box lid (a pull "door", no latch):
    no unlatch step, the base parked as for a pull door and left there (``base="fixed"``,
    the arm alone opens it), the law scaled to the lid (``LID_ALPHA``)."""
    if obj == "door":
        scene = build_scene("workshop", door=DoorSpec(opens=opens, hinge="left", width=DOOR_WIDTH))
        world = World(scene, seed=seed)
        truth = world.truth.door
        handle_length = scene.door.spec.handle_length
    elif obj == "lid":
        opens = "pull"
        world = World(build_scene("door-opening"), seed=seed)
        truth = world.truth.lid
        handle_length = LID_HANDLE_LENGTH
    else:
        raise InvalidSpec("bench hinge-offset", "object", obj, "'door' or 'lid'")
    d = truth()
    along = d.handle_point - d.hinge_point
    along[2] = 0.0
    radius = float(np.linalg.norm(along))
    if offset_m is not None:
        offset_frac = offset_m / radius
    true = DoorTarget(d.handle_point, d.lever_direction, d.normal, d.hinge_point, opens, handle_length)
    # Along hinge -> handle (the door's bar stands 6 cm off a 0.77 m radius), on the lid
    # along its face, as the thesis moved its dummy (Fig. 22): its bar stands 3.5 cm
    # off a 0.12 m lid.
    shift = along / radius if obj == "door" else _in_plane(along, d.normal)
    p_hinge0 = d.hinge_point + shift * offset_frac * radius
    est = DoorTarget(d.handle_point, d.lever_direction, d.normal, p_hinge0, opens, handle_length)
    world.reset(base_pose=standoff_base_pose(true))
    robot = world.robot
    cfg = AdaptiveConfig(force_feedback=force_feedback)
    kwargs = {}
    if obj == "lid":
        cfg = dataclasses.replace(scaled_to_radius(cfg, radius), alpha=LID_ALPHA)
        kwargs = {"base": "fixed", "unlatch": False}
    log = {"t": [], "angle": [], "slip": [], "hand": []}

    def on_poll(skill, result):
        if skill.name != "adaptive_open" or skill.t_pull_start is None:
            return
        door = truth()
        p = robot.hand_pose()[:3, 3]
        log["t"].append(robot.time - skill.t_pull_start)
        log["angle"].append(door.angle)
        log["slip"].append(float(np.linalg.norm(p - door.handle_point)))
        log["hand"].append(p[:2].copy())

    t0 = time.perf_counter()
    seq = _sequence(robot, est, cfg, on_poll, **kwargs)
    wall = time.perf_counter() - t0
    opener = seq.skill("adaptive_open")
    tr = opener.trace.arrays()
    angle = np.asarray(log["angle"])
    t = np.asarray(log["t"])
    reached = np.nonzero(angle >= math.pi / 2)[0]
    slip = np.asarray(log["slip"])
    # slip while the hand holds the handle: up to the fault or the end of the pull
    if opener.fault_time is not None:
        t_end = opener.fault_time - opener.t_pull_start
    elif len(tr["t"]):
        t_end = tr["t"][-1] - opener.t_pull_start
    else:
        t_end = math.inf
    holding = t <= t_end + 1e-9
    slip_h = slip[holding] if len(slip) else slip
    grasp_slip = float(np.max(np.abs(slip_h - slip_h[0]))) if len(slip_h) else float("nan")
    p_hinge_final = opener.last_output.p_hinge_est if opener.last_output is not None else p_hinge0
    f_radial = tr["f_radial"] if len(tr["f_radial"]) else np.array([np.nan])
    kept = opener.fault_kind != "lost_grasp" and (not np.isfinite(grasp_slip) or grasp_slip < 0.02)
    success = bool(len(reached) and kept and opener.fault_kind is None)
    steps = [f"{name}:{r.status}" for name, r in seq.steps]
    return {
        "object": obj,
        "opens": opens,
        "offset_frac": float(offset_frac),
        "offset_m": float(offset_frac * radius),
        "force_feedback": bool(force_feedback),
        "success": success,
        "max_door_angle_deg": float(np.degrees(angle.max())) if len(angle) else 0.0,
        "time_to_90_s": float(t[reached[0]]) if len(reached) else None,
        "peak_force_n": float(np.max(tr["force_norm"])) if len(tr["force_norm"]) else None,
        "median_radial_force_n": float(np.median(f_radial)),
        "desired_radial_force_n": cfg.f_radial_desired,
        "initial_hinge_error_m": float(np.linalg.norm((p_hinge0 - d.hinge_point)[:2])),
        "final_hinge_error_m": float(np.linalg.norm((p_hinge_final - d.hinge_point)[:2])),
        "grasp_slip_m": grasp_slip,
        "grasp_kept": bool(kept),
        "fault": opener.fault_kind,
        "steps": steps,
        "message": seq.steps[-1][1].message if seq.steps else "",
        "wall_s": wall,
        "hand_path_xy_m": np.asarray(log["hand"])[holding].round(4).tolist() if len(t) else [],
        "initial_hinge_xy_m": p_hinge0[:2].tolist(),
        "true_hinge_xy_m": d.hinge_point[:2].tolist(),
        "radius_m": radius,
    }


def _in_plane(v: np.ndarray, normal: np.ndarray) -> np.ndarray:
    u = v - (v @ normal) * normal
    return u / np.linalg.norm(u)


def _sequence(robot, est, cfg, on_poll, unlatch: bool = True, **open_kwargs):
    skills = door_opening_skills(est, config=cfg, force_limit=FORCE_LIMIT, **open_kwargs)
    if not unlatch:  # nothing to unlatch: the lid has no latch and its bar no spindle
        skills = [s for s in skills if not isinstance(s, Unlatch)]
    return run_sequence(robot, skills, on_poll=on_poll)


def _case(args):
    return run_case(*args)


def _draw(cases: list[dict], path: Path) -> None:
    """Top view per door (thesis Fig. 21): the true arc of the grasp point (grey, 0 to
    100 deg), the hand's path while it held the handle for the largest offsets, with
    (greens) and without (reds) force feedback, the true hinge (dot) and the initial
    hinge estimates (crosses)."""
    import cv2

    size, pad = 560, 50
    colours = {(True, 1): (40, 150, 40), (True, -1): (120, 200, 60), (False, 1): (40, 40, 210),
               (False, -1): (30, 140, 250)}  # BGR
    panels = []
    for opens in ("pull", "push"):
        sel = [c for c in cases if c["opens"] == opens]
        if not sel:
            continue
        img = np.full((size, size, 3), 255, np.uint8)
        biggest = max(abs(c["offset_frac"]) for c in sel)
        sel = [c for c in sel if abs(c["offset_frac"]) == biggest]
        hinge = np.array(sel[0]["true_hinge_xy_m"])
        radius = sel[0]["radius_m"]
        paths = [np.asarray(c["hand_path_xy_m"]) for c in sel if len(c["hand_path_xy_m"]) > 1]
        inits = [np.asarray(c["initial_hinge_xy_m"]) for c in sel]
        pts = np.vstack(paths + inits + [hinge[None]])
        lo, hi = pts.min(axis=0) - 0.08, pts.max(axis=0) + 0.08
        s = (size - 2 * pad) / max(hi - lo)

        def px(p):
            return int(pad + (p[0] - lo[0]) * s), int(size - pad - (p[1] - lo[1]) * s)

        start = paths[0][0] - hinge if paths else np.array([radius, 0.0])
        a0 = math.atan2(start[1], start[0])
        sense = 1.0
        if paths and len(paths[0]) > 5:
            later = paths[0][5] - hinge
            sense = 1.0 if start[0] * later[1] - start[1] * later[0] > 0 else -1.0
        th = a0 + sense * np.radians(np.linspace(0, 100, 101))
        arc = hinge + radius * np.stack([np.cos(th), np.sin(th)], axis=1)
        cv2.polylines(img, [np.array([px(p) for p in arc], np.int32)], False, (170, 170, 170), 3, cv2.LINE_AA)
        cv2.circle(img, px(hinge), 5, (0, 0, 0), -1)
        for c in sorted(sel, key=lambda c: c["force_feedback"]):  # feedback drawn on top
            colour = colours[(c["force_feedback"], 1 if c["offset_frac"] > 0 else -1)]
            cv2.drawMarker(img, px(c["initial_hinge_xy_m"]), colour, cv2.MARKER_CROSS, 12, 2)
            hand = np.asarray(c["hand_path_xy_m"])
            if len(hand) > 1:
                cv2.polylines(img, [np.array([px(p) for p in hand], np.int32)], False, colour, 2, cv2.LINE_AA)
        lid = sel[0]["object"] == "lid"
        moved = f"{abs(sel[0]['offset_m']) * 1e3:.0f} mm" if lid else f"{biggest * 100:.0f} % of the radius"
        text = [f"{'lid' if lid else opens + ' door'}, top view (x, y in m); grey: true arc 0-100 deg",
                f"hand paths, hinge estimate moved {moved}:"]
        for i, line in enumerate(text):
            cv2.putText(img, line, (10, 18 + 18 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        for i, ((ff, sign), colour) in enumerate(colours.items()):
            y = 58 + 16 * i
            cv2.line(img, (14, y - 4), (40, y - 4), colour, 2)
            amount = f"{abs(sel[0]['offset_m']) * 1e3:.0f} mm" if lid else f"{biggest * 100:.0f} %"
            label = f"{'+' if sign > 0 else '-'}{amount}, {'with' if ff else 'no'} force feedback"
            cv2.putText(img, label, (46, y), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.line(img, (pad, size - 18), (pad + int(0.2 * s), size - 18), (0, 0, 0), 2)
        cv2.putText(img, "0.2 m", (pad + int(0.2 * s) + 6, size - 13), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
        panels.append(img)
    if panels:
        ok, png = cv2.imencode(".png", np.hstack(panels))
        if ok:
            path.write_bytes(png.tobytes())


def _meets(sel: list[dict], s: dict) -> bool:
    """Every case succeeded and the worst figures are within :data:`TARGETS`."""
    return bool(sel) and all(c["success"] for c in sel) \
        and s["max_time_to_90_s"] <= TARGETS["time_to_90_s"] and s["max_peak_force_n"] <= TARGETS["peak_force_n"] \
        and s["max_abs_median_radial_error_n"] <= TARGETS["median_radial_band_n"] \
        and s["max_grasp_slip_m"] <= TARGETS["grasp_slip_m"]


def _fmt(x, spec: str, none: str = "-") -> str:
    return none if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def run(args) -> int:
    quick = bool(getattr(args, "quick", False))
    obj = getattr(args, "object", None) or "door"
    out = Path(getattr(args, "out", "bench-out"))
    out.mkdir(parents=True, exist_ok=True)
    if obj == "lid":
        jobs = [("pull", 0.0, ff, 0, "lid", off) for ff in (True, False) for off in lid_offsets(quick)]
        groups = [("lid", "pull")]
    else:
        jobs = [(opens, off, ff) for opens in ("pull", "push") for ff in (True, False) for off in offsets(quick)]
        groups = [("pull", "pull"), ("push", "push")]
    workers = max(1, min(len(jobs), os.cpu_count() or 1))
    t0 = time.perf_counter()
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            cases = list(pool.map(_case, jobs))
    else:
        cases = [_case(j) for j in jobs]
    wall = time.perf_counter() - t0
    for c in cases:
        c["thesis_success"] = THESIS_TABLE3[c["force_feedback"]].get(round(c["offset_m"], 3)) if obj == "lid" else None

    fields = ["object", "opens", "offset_frac", "offset_m", "force_feedback", "success", "max_door_angle_deg",
              "time_to_90_s", "peak_force_n", "median_radial_force_n", "initial_hinge_error_m", "final_hinge_error_m",
              "grasp_slip_m", "grasp_kept", "fault", "thesis_success"]
    with open(out / "hinge_offset.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for c in cases:
            w.writerow({k: c[k] for k in fields})
    _draw(cases, out / "hinge_offset_paths.png")

    summary = {}
    for name, opens in groups:
        for ff in (True, False):
            sel = [c for c in cases if c["opens"] == opens and c["force_feedback"] == ff]
            ok = [c for c in sel if c["success"]]
            key = f"{name}_{'feedback' if ff else 'no_feedback'}"
            summary[key] = {
                "success": f"{len(ok)}/{len(sel)}",
                "max_time_to_90_s": max((c["time_to_90_s"] for c in ok), default=None),
                "max_peak_force_n": max((c["peak_force_n"] or 0.0 for c in sel), default=None),
                "max_abs_median_radial_error_n": max(
                    (abs(c["median_radial_force_n"] - c["desired_radial_force_n"]) for c in ok), default=None),
                "max_final_over_initial_hinge_error": max(
                    (c["final_hinge_error_m"] / c["initial_hinge_error_m"] for c in ok), default=None),
                "max_grasp_slip_m": max((c["grasp_slip_m"] for c in ok), default=None),
            }
            summary[key]["meets_targets"] = _meets(sel, summary[key]) if ff else None
            if obj == "lid":
                thesis = [c["thesis_success"] for c in sel if c["thesis_success"] is not None]
                summary[key]["thesis_success"] = f"{sum(thesis)}/{len(thesis)}"
    if getattr(args, "json", False):
        slim = [{k: v for k, v in c.items() if k not in ("hand_path_xy_m",)} for c in cases]
        print(json.dumps({"bench": "hinge-offset", "object": obj, "door_width_m": DOOR_WIDTH if obj == "door" else None,
                          "force_limit_n": FORCE_LIMIT, "targets": TARGETS, "wall_s": wall, "summary": summary,
                          "cases": slim, "csv": str(out / "hinge_offset.csv"),
                          "png": str(out / "hinge_offset_paths.png")}))
        return 0
    if obj == "lid":
        print(f"hinge-offset: the thesis's box lid (0.15 m, no latch; handle {cases[0]['radius_m']:.3f} m from the "
              f"hinge), hinge estimate moved along the lid by the offset; force limit {FORCE_LIMIT:.0f} N; "
              f"thesis: Table 3 (CoppeliaSim)")
    else:
        print(f"hinge-offset: {DOOR_WIDTH} m latched lever door, hinge estimate moved along the door "
              f"by offset x radius ({cases[0]['radius_m']:.2f} m); force limit {FORCE_LIMIT:.0f} N")
    head = (f"{'door':5} {'offset_%':>8} {'off_mm':>6} {'fb':>3} {'ok':>3} {'max_deg':>7} {'t90_s':>6} {'peak_N':>6} "
            f"{'medFr_N':>7} {'herr0_mm':>8} {'herr_mm':>7} {'slip_mm':>7}" + ("  thesis" if obj == "lid" else "")
            + "  fault")
    print(head)
    for c in cases:
        thesis = "" if c["thesis_success"] is None else f"  {'Success' if c['thesis_success'] else 'Fail':>6}"
        print(f"{c['object'] if obj == 'lid' else c['opens']:5} {c['offset_frac'] * 100:+8.0f} {c['offset_m'] * 1e3:+6.0f} "
              f"{'y' if c['force_feedback'] else 'n':>3} "
              f"{'Y' if c['success'] else '-':>3} {c['max_door_angle_deg']:7.1f} {_fmt(c['time_to_90_s'], '6.1f'):>6} "
              f"{_fmt(c['peak_force_n'], '6.1f'):>6} {_fmt(c['median_radial_force_n'], '7.1f'):>7} "
              f"{c['initial_hinge_error_m'] * 1e3:8.0f} {c['final_hinge_error_m'] * 1e3:7.0f} "
              f"{_fmt(c['grasp_slip_m'] * 1e3, '7.1f'):>7}{thesis}  {c['fault'] or ''}")
    for key, s in summary.items():
        thesis = f" (thesis {s['thesis_success']})" if "thesis_success" in s else ""
        print(f"{key:20} success {s['success']:>6}{thesis}  max t90 {_fmt(s['max_time_to_90_s'], '.1f')} s  "
              f"max peak {_fmt(s['max_peak_force_n'], '.1f')} N  "
              f"max |medFr - 2| {_fmt(s['max_abs_median_radial_error_n'], '.1f')} N  "
              f"max final/initial hinge error {_fmt(s['max_final_over_initial_hinge_error'], '.2f')}  "
              f"max slip {_fmt((s['max_grasp_slip_m'] or float('nan')) * 1e3, '.1f')} mm"
              + ("" if s["meets_targets"] is None else f"  targets {'met' if s['meets_targets'] else 'NOT met'}"))
    print(f"targets with force feedback: every case to 90 deg within {TARGETS['time_to_90_s']:.0f} s, "
          f"peak <= {TARGETS['peak_force_n']:.0f} N, median F_r within {TARGETS['median_radial_band_n']:.0f} N "
          f"of the desired, slip <= {TARGETS['grasp_slip_m'] * 1e3:.0f} mm")
    print(f"wrote {out / 'hinge_offset.csv'} and {out / 'hinge_offset_paths.png'} "
          f"({wall:.0f} s wall, {workers} workers)")
    return 0
