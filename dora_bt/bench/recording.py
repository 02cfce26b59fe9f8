"""``dora-bt bench recording``: what recording costs a mission (the default one).

Runs the mission ``--runs`` times without and with a recording, alternating (the machine
is shared: compare within one run of the bench), and prints the median wall times, the
recording's overhead (%, against the runs without), the recorder's own time, the live
wrist-camera frames it kept, and the file's size per simulated minute.
"""

from __future__ import annotations

import json
import statistics
import tempfile
from pathlib import Path


def run(args) -> int:
    from ..runner import run_mission

    runs = max(1, int(getattr(args, "runs", None) or 5))
    with tempfile.TemporaryDirectory() as folder:
        rrd = Path(folder) / "bench.rrd"
        run_mission(record=rrd)  # warm: imports, the first GL context
        plain, recorded, sizes = [], [], []
        for _ in range(runs):
            plain.append(run_mission()["wall_time_s"])
            recorded.append(run_mission(record=rrd))
            sizes.append(rrd.stat().st_size)
    m_plain = statistics.median(plain)
    m_rec = statistics.median(r["wall_time_s"] for r in recorded)
    sim = recorded[-1]["sim_time_s"]
    figures = {
        "runs": runs,
        "wall_without_recording_s": round(m_plain, 3),
        "wall_with_recording_s": round(m_rec, 3),
        "recording_overhead_pct": round(100.0 * (m_rec / m_plain - 1.0), 1),
        "recorder_own_time_s": round(statistics.median(r["recording_cost_s"] for r in recorded), 3),
        "live_camera_frames": int(statistics.median(r["live_frames"] for r in recorded)),
        "sim_time_s": sim,
        "mb_per_simulated_minute": round(statistics.median(sizes) / 1e6 * 60.0 / sim, 2),
    }
    if args.json:
        print(json.dumps(figures))
    else:
        for k, v in figures.items():
            print(f"{k:32s} {v}")
    return 0
