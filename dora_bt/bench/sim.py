"""``dora-bt bench sim``: cost of the simulation's parts on this machine
(see :mod:`dora_bt.world.timing` for what each figure times)."""

from __future__ import annotations

import json

from ..world.timing import simulation_timings


def run(args) -> int:
    figures = simulation_timings()
    if args.json:
        print(json.dumps({k: round(v, 4) for k, v in figures.items()}))
    else:
        for k, v in figures.items():
            print(f"{k:36s} {v:10.3f}")
    return 0
