"""``dora-bt bench doors``: the mission on ``--seeds`` random rooms (issue target: 19 of 20).

Seed ``k`` draws the room, the door (spec and look) and the start: 2-4 m from the door
plane, up to 1.5 m to the side, heading up to +-30 degrees off facing the door (so the
door may first sit at the image edge). Each run is the default tree with recording off
(recording costs are measured by ``dora-bt run``). Prints one row per seed, the success
count (SUCCESS with the door reaching 90 degrees), and the sim/wall time ratio; ``--json`` prints one JSON object.
"""

from __future__ import annotations

import csv
import json
import math
import multiprocessing as mp
from pathlib import Path

import numpy as np

from ..errors import DoraError
from ..runner import Start, run_mission


def start_for(seed: int) -> Start:
    rng = np.random.default_rng(10_000 + seed)
    return Start(
        distance=float(rng.uniform(2.0, 4.0)),
        lateral=float(rng.uniform(-1.5, 1.5)),
        heading=float(rng.uniform(-math.radians(30), math.radians(30))),
    )


def _one(seed: int) -> dict:
    from ..world.scenes import build_scene

    start = start_for(seed)
    spec = build_scene("random", seed=seed).door.spec
    row = {
        "seed": seed,
        "start_distance_m": round(start.distance, 3),
        "start_lateral_m": round(start.lateral, 3),
        "start_heading_deg": round(math.degrees(start.heading), 1),
        "door_width_m": round(spec.width, 3),
        "hinge": spec.hinge,
        "opens": spec.opens,
    }
    try:
        out = run_mission(None, scene="random", seed=seed, start=start, record=None)
    except Exception as exc:  # a crash is a failed case, reported, not a stopped campaign
        out = {"status": "ERROR", "reason": f"{type(exc).__name__}: {exc}".splitlines()[0]}
    row.update(out)
    return row


def run(args) -> int:
    if args.seeds < 1:
        raise DoraError(f"--seeds must be at least 1, got {args.seeds}")
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    with mp.get_context("spawn").Pool(processes=min(2, len(seeds))) as pool:
        rows = pool.map(_one, seeds)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    keys = sorted({k for r in rows for k in r})
    with open(out_dir / "doors.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    # Success as the thesis scores it: the tree succeeded and the door reached 90 degrees
    # (a door with a closer swings back after the release, so the peak angle counts).
    for r in rows:
        r["opened"] = r["status"] == "SUCCESS" and (r.get("max_door_angle_deg") or 0.0) >= 90.0
    successes = sum(r["opened"] for r in rows)
    sim = sum(r.get("sim_time_s") or 0 for r in rows)
    wall = sum(r.get("wall_time_s") or 0 for r in rows)
    summary = {
        "cases": rows,
        "successes": successes,
        "runs": len(rows),
        "realtime_factor": round(sim / wall, 2) if wall else None,
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{'seed':>4} {'d m':>5} {'lat m':>6} {'head deg':>8} {'width m':>7} {'hinge':>5} {'opens':>5} "
          f"{'status':>8} {'max deg':>7} {'end deg':>7} {'sim s':>6} {'wall s':>6} {'peak N':>6}  reason")
    for r in rows:
        peak = r.get("peak_force_n")
        print(
            f"{r['seed']:4d} {r['start_distance_m']:5.2f} {r['start_lateral_m']:6.2f} {r['start_heading_deg']:8.1f} "
            f"{r['door_width_m']:7.2f} {r['hinge']:>5} {r['opens']:>5} {r['status']:>8} "
            f"{r.get('max_door_angle_deg', float('nan')):7.1f} {r.get('door_angle_deg', float('nan')):7.1f} "
            f"{r.get('sim_time_s', float('nan')):6.1f} "
            f"{r.get('wall_time_s', float('nan')):6.1f} {peak if peak is not None else float('nan'):6.1f}  {r['reason']}"
        )
    print(f"opened (SUCCESS and >= 90 deg reached): {successes}/{len(rows)}; real-time factor (sum sim s / sum wall s): {summary['realtime_factor']}")
    print(f"wrote {out_dir / 'doors.csv'}")
    return 0
