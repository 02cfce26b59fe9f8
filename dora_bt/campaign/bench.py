"""``dora-bt bench campaign``: the parallel efficiency of a campaign from 1 to N workers.

Runs the same K episodes of a spec (default ``campaigns/default.toml``, K = ``--episodes``, 8;
4 with ``--quick``) twice, on 1 local worker and on N (``--workers``, default one per core), each
into a fresh store under ``--out``, and prints the wall-clock times T1 and TN of the whole
campaign (worker start-up, episodes, recording reruns), the speed-up T1/TN and the efficiency
T1/(N TN), with episodes per hour and each run's utilisation (sum of episode wall times /
(workers x elapsed)). Both runs do the same work: the episodes and their outcomes are the same,
which the bench checks.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

from ..errors import DoraError
from .run import Campaign, same_outcome
from .store import Store

DEFAULT_SPEC = Path(__file__).resolve().parent.parent.parent / "campaigns" / "default.toml"


def run(args) -> int:
    spec = Path(getattr(args, "spec", None) or DEFAULT_SPEC)
    k = getattr(args, "episodes", None) or (4 if args.quick else 8)
    n = getattr(args, "workers", None) or os.cpu_count() or 1
    if n < 2:
        raise DoraError("bench campaign compares 1 worker with N: give --workers 2 or more")
    out = Path(args.out) / "campaign"
    runs = {}
    for workers in (1, n):
        folder = out / f"workers-{workers}"
        shutil.rmtree(folder, ignore_errors=True)
        t0 = time.perf_counter()
        summary = Campaign(str(spec), out=folder, workers=workers, episodes=k, progress=False).run()
        runs[workers] = (time.perf_counter() - t0, summary, folder)
    outcomes = []
    for workers in (1, n):
        store = Store(runs[workers][2] / "results.sqlite")
        outcomes.append({r["idx"]: r["outcome"] or {"status": r["status"]} for r in store.rows()})
        store.close()
    differ = [i for i in outcomes[0] if not same_outcome(outcomes[0][i], outcomes[1].get(i, {}))]
    t1, tn = runs[1][0], runs[n][0]
    result = {
        "spec": str(spec),
        "episodes": k,
        "workers": n,
        "t1_s": round(t1, 2),
        "tn_s": round(tn, 2),
        "speedup": round(t1 / tn, 3),
        "efficiency": round(t1 / (n * tn), 3),  # T1 / (N TN)
        "episodes_per_hour_1": round(k / t1 * 3600.0, 1),
        "episodes_per_hour_n": round(k / tn * 3600.0, 1),
        "utilisation_1": round(runs[1][1]["utilisation"] or 0.0, 3),
        "utilisation_n": round(runs[n][1]["utilisation"] or 0.0, 3),
        "succeeded_1": runs[1][1]["succeeded"],
        "succeeded_n": runs[n][1]["succeeded"],
        "outcomes_differ": differ,
        "cores": os.cpu_count(),
    }
    (out / "campaign.json").write_text(json.dumps(result, indent=1))
    if args.json:
        print(json.dumps(result))
        return 0 if not differ else 1
    print(f"{k} episodes of {spec} on 1 and {n} local workers ({os.cpu_count()} cores)")
    print(f"{'workers':>7} {'wall s':>8} {'ep/h':>8} {'utilisation':>11} {'SUCCESS':>8}")
    for workers in (1, n):
        wall, summary, _ = runs[workers]
        print(f"{workers:7d} {wall:8.1f} {k / wall * 3600:8.0f} {100 * (summary['utilisation'] or 0):10.0f}% "
              f"{summary['succeeded']:5d}/{k}")
    print(f"speed-up T1/TN = {result['speedup']:.2f}; parallel efficiency T1/(N TN) = {result['efficiency']:.2f}")
    if differ:
        print(f"outcomes differ between the runs in episodes {differ}")
    print(f"wrote {out / 'campaign.json'}")
    return 0 if not differ else 1
