"""``dora-bt bench NAME``: benchmarks that print figures (each named with its units)."""

from __future__ import annotations

from ..errors import DoraError


def main(args) -> int:
    if args.name == "sim":
        from .sim import run
    elif args.name == "hinge-offset":
        from .hinge_offset import run
    elif args.name == "pose-grid":
        from .pose_grid import run
    elif args.name == "doors":
        from .doors import run
    elif args.name == "tree":
        from .tree import run
    elif args.name == "recording":
        from .recording import run
    elif args.name == "campaign":
        from ..campaign.bench import run
    else:  # argparse's choices make this unreachable from the CLI
        raise DoraError(f"unknown benchmark {args.name!r}")
    return run(args)
