"""``dora-bt``: run a mission tree, render a scene, print benchmarks or the node model.

Thin on purpose: parse, call, print. Any :class:`dora_bt.errors.DoraError` becomes one
line on stderr and exit code 2; argparse's own errors exit 2 too.
"""

from __future__ import annotations

import argparse
import sys

from .errors import DoraError, InvalidSpec


def _key_values(items: list[str] | None) -> dict[str, str]:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InvalidSpec("--door", "value", item, "key=value")
        out[key.strip()] = value.strip()
    return out


def _door_spec(args):
    from .world import DoorSpec

    overrides = _key_values(args.door)
    return DoorSpec().with_overrides(overrides) if overrides else None


def cmd_scene(args) -> int:
    from .world.render import scene_picture

    path = scene_picture(args.scene, door=_door_spec(args), seed=args.seed, out=args.out, view=args.view)
    print(f"wrote {path}")
    return 0


def cmd_bench(args) -> int:
    from . import bench

    return bench.main(args)


def cmd_run(args) -> int:
    from .runner import run_cli

    return run_cli(args, door=_door_spec(args))


def cmd_nodes(args) -> int:
    from .tree import groot_nodes_model

    print(groot_nodes_model())
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="dora-bt", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def scene_args(sp, default="workshop"):
        sp.add_argument("--scene", default=default, help="workshop | door-detect | door-opening | random")
        sp.add_argument("--door", action="append", metavar="KEY=VALUE", help="override a DoorSpec field (repeatable)")
        sp.add_argument("--seed", type=int, default=None, help="seed for the random scene and sensor noise")

    run = sub.add_parser("run", help="run a behaviour tree until SUCCESS, FAILURE or its time limit")
    run.add_argument("tree", nargs="?", default=None, help="BehaviorTree.CPP v4 XML (default trees/open_door.xml)")
    scene_args(run)
    run.add_argument("--start", default=None, metavar="D,LATERAL,HEADING", help="start: m from the door plane, m along the wall, rad")
    rec = run.add_mutually_exclusive_group()
    rec.add_argument("--record", default=None, metavar="PATH", help="Rerun recording path (.rrd)")
    rec.add_argument("--no-record", action="store_true", help="do not record")
    run.add_argument("--json", action="store_true", help="print one JSON object with the outcome")
    run.add_argument("--time-limit", type=float, default=None, help="simulated seconds (default: 240)")
    run.add_argument("--snapshot", default=None, metavar="PNG", help="write overview pictures of the start, grasp and end")
    run.set_defaults(func=cmd_run)

    sc = sub.add_parser("scene", help="render a scene: overview and wrist camera side by side")
    scene_args(sc)
    sc.add_argument("--out", default="scene.png", help="PNG to write")
    sc.add_argument("--view", action="store_true", help="open the interactive MuJoCo viewer (needs a display)")
    sc.set_defaults(func=cmd_scene)

    b = sub.add_parser("bench", help="benchmarks that print figures")
    b.add_argument("name", choices=["sim", "pose-grid", "hinge-offset", "doors"], help="which benchmark")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--out", default="bench-out", help="folder for CSV/PNG outputs")
    b.add_argument("--quick", action="store_true", help="a smaller grid (for a first look)")
    b.add_argument("--seeds", type=int, default=20, help="doors: number of random seeds")
    b.add_argument("--first-seed", type=int, default=0, help="doors: the first seed")
    b.set_defaults(func=cmd_bench)

    n = sub.add_parser("nodes", help="print the Groot2 TreeNodesModel of dora-bt's behaviours")
    n.set_defaults(func=cmd_nodes)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except DoraError as exc:
        print(f"dora-bt: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dora-bt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
