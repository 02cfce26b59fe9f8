"""``dora-bt``: run a mission tree, check a tree, render a scene, print benchmarks or the node model.

Thin on purpose: parse, call, print. Any :class:`dora_bt.errors.DoraError` becomes one
line on stderr and exit code 2; so does a bad command line.
"""

from __future__ import annotations

import argparse
import sys

from .errors import DoraError, InvalidSpec


def _key_values(items: list[str] | None, flag: str = "--door") -> dict[str, str]:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InvalidSpec(flag, "value", item, "key=value")
        out[key.strip()] = value.strip()
    return out


def _door_spec(args):
    from .world import DoorSpec

    overrides = _key_values(args.door)
    return DoorSpec().with_overrides(overrides) if overrides else None


def _world_options(args):
    """``--look``, ``--noise`` and ``--fault`` as a DoorLook, a SensorNoise and Faults."""
    from .world import DoorLook, SensorNoise
    from .world.faults import parse_fault

    look = _key_values(getattr(args, "look", None), "--look")
    noise = _key_values(getattr(args, "noise", None), "--noise")
    return (DoorLook().with_overrides(look) if look else None,
            SensorNoise().with_overrides(noise) if noise else None,
            tuple(parse_fault(text) for text in getattr(args, "fault", None) or ()))


def cmd_scene(args) -> int:
    from .world.render import scene_picture

    path = scene_picture(args.scene, door=_door_spec(args), seed=args.seed, out=args.out, view=args.view)
    print(f"wrote {path}")
    return 0


def cmd_bench(args) -> int:
    from . import bench

    return bench.main(args)


def _user_nodes(args):
    from .bt import load_node_modules

    return load_node_modules(getattr(args, "nodes", None))


def cmd_run(args) -> int:
    from .runner import run_cli

    door = _door_spec(args)
    look, noise, faults = _world_options(args)
    nodes, _origins = _user_nodes(args)
    cabinet = _cabinet_overrides(args)
    if cabinet:
        return run_cli(args, door=door, nodes=nodes, look=look, noise=noise, faults=faults, cabinet=cabinet)
    return run_cli(args, door=door, nodes=nodes, look=look, noise=noise, faults=faults)


def _cabinet_overrides(args) -> tuple:
    """``--cabinet key=value`` as (key, value) pairs, checked against CabinetSpec's fields and
    the kitchen scene (the values are checked when the kitchen is built)."""
    overrides = _key_values(getattr(args, "cabinet", None), "--cabinet")
    if not overrides:
        return ()
    if args.scene != "kitchen":
        raise DoraError(f"--cabinet sets the kitchen's target front: it needs --scene kitchen, not {args.scene!r}")
    from .world.kitchen import CabinetSpec

    CabinetSpec().with_overrides({k: v for k, v in overrides.items() if k not in ("kind", "mount")})  # names and types
    return tuple(sorted(overrides.items()))


def cmd_campaign(args) -> int:
    from .campaign import run_cli

    return run_cli(args)


def cmd_nodes(args) -> int:
    from .tree import groot_nodes_model

    nodes, origins = _user_nodes(args)
    print(groot_nodes_model(nodes, origins, include_builtin=args.builtin))
    return 0


def cmd_check(args) -> int:
    from .tree import check_tree

    nodes, origins = _user_nodes(args)
    problems = check_tree(args.tree, nodes, origins)
    for problem in problems:
        print(problem)
    errors = sum(p.severity == "error" for p in problems)
    warnings = len(problems) - errors
    if not problems:
        print(f"{args.tree}: no problems")
    else:
        print(f"{args.tree}: {errors} error(s), {warnings} warning(s)", file=sys.stderr)
    return 2 if errors else 0


def seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a seed: give an integer >= 0")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a count: give an integer >= 1")
    return value


DEFAULT_VIEWER = "rerun+http://127.0.0.1:9876/proxy"  # a Rerun Viewer's own gRPC server
FAULT_NAMES = ("camera_blackout", "depth_dropout", "ft_bias_step", "ft_spikes", "ft_dead", "grasp_slip", "locked_door",
               "blocked_door", "door_pushback", "wheel_slip", "path_obstacle", "stiff_lever")


class OneLineParser(argparse.ArgumentParser):
    """argparse, with its errors on one line (``dora-bt: error: ...``) and exit code 2."""

    def error(self, message: str):
        self.exit(2, f"dora-bt: error: {self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="dora-bt", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def scene_args(sp, default="workshop"):
        sp.add_argument("--scene", default=default, help="workshop | door-detect | door-opening | random | kitchen | mixed (the seed picks a door, cabinet door, drawer or lid)")
        sp.add_argument("--door", action="append", metavar="KEY=VALUE", help="override a DoorSpec field (repeatable)")
        sp.add_argument("--seed", type=seed, default=None, help="seed (an integer >= 0) for the random scene and sensor noise")

    def nodes_arg(sp):
        sp.add_argument("--nodes", action="append", metavar="FILE.py|package.module",
                        help="register the behaviours a Python module defines (repeatable)")

    run = sub.add_parser("run", help="run a behaviour tree until SUCCESS, FAILURE or its time limit")
    run.add_argument("tree", nargs="?", default=None, help="BehaviorTree.CPP v4 XML (default trees/open_door.xml)")
    scene_args(run)
    run.add_argument("--start", default=None, metavar="D,LATERAL,HEADING", help="start: m from the door plane, m along the wall, rad")
    run.add_argument("--cabinet", action="append", metavar="KEY=VALUE",
                     help="kitchen scene: set a field of the target front's CabinetSpec, e.g. kind=drawer (repeatable)")
    run.add_argument("--look", action="append", metavar="PART=R,G,B", help="the door's colours: wall, casing, leaf, handle (repeatable)")
    run.add_argument("--noise", action="append", metavar="FIELD=VALUE", help="a SensorNoise field, e.g. depth_k=0.02, ft=false (repeatable)")
    run.add_argument("--fault", action="append", metavar="NAME[:KEY=VALUE,...]",
                     help="inject a fault: " + ", ".join(FAULT_NAMES) + " (repeatable)")
    rec = run.add_mutually_exclusive_group()
    rec.add_argument("--record", default=None, metavar="PATH", help="Rerun recording path (.rrd)")
    rec.add_argument("--no-record", action="store_true", help="do not record")
    live = run.add_argument_group("watching a run live (each with or without --record)")
    live.add_argument("--connect", nargs="?", const=DEFAULT_VIEWER, default=None, metavar="URL",
                      help=f"stream to a running Rerun Viewer (default {DEFAULT_VIEWER})")
    live.add_argument("--spawn", action="store_true", help="start a Rerun Viewer and stream to it")
    live.add_argument("--serve-web", nargs="?", const=9090, default=None, type=int, metavar="PORT",
                      help="host Rerun's web viewer on PORT (default 9090) and stream to it; it stays up until Ctrl-C")
    live.add_argument("--groot", nargs="?", const=1667, default=None, type=int, metavar="PORT",
                      help="serve BehaviorTree.CPP's Groot2 monitor protocol on PORT and PORT+1 (default 1667)")
    pace = live.add_mutually_exclusive_group()
    pace.add_argument("--realtime", action="store_true", help="run at the speed of simulated time (same as --pace 1)")
    pace.add_argument("--pace", type=float, default=None, metavar="X",
                      help="run X times faster than real time (default: as fast as possible)")
    run.add_argument("--json", action="store_true", help="print one JSON object with the outcome")
    run.add_argument("--time-limit", type=float, default=None, help="simulated seconds (default: 240)")
    run.add_argument("--snapshot", default=None, metavar="PNG", help="write overview pictures of the start, grasp and end")
    nodes_arg(run)
    dev = run.add_argument_group("developing a tree")
    dev.add_argument("--watch", action="store_true", help="rerun whenever the tree file (or a --nodes module) is saved")
    dev.add_argument("--from", dest="from_node", default=None, metavar="NODE",
                     help="with --watch: reruns start from a checkpoint taken when NODE (a name or path) first started")
    run.set_defaults(func=cmd_run)

    ck = sub.add_parser("check", help="check a tree without simulating: file:line: problems; exit 2 on an error")
    ck.add_argument("tree", help="BehaviorTree.CPP v4 XML")
    nodes_arg(ck)
    ck.set_defaults(func=cmd_check)

    sc = sub.add_parser("scene", help="render a scene: overview and wrist camera side by side")
    scene_args(sc)
    sc.add_argument("--out", default="scene.png", help="PNG to write")
    sc.add_argument("--view", action="store_true", help="open the interactive MuJoCo viewer (needs a display)")
    sc.set_defaults(func=cmd_scene)

    b = sub.add_parser("bench", help="benchmarks that print figures")
    b.add_argument("name", choices=["sim", "pose-grid", "hinge-offset", "doors", "tree", "recording", "campaign"],
                   help="which benchmark")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--out", default="bench-out", help="folder for CSV/PNG outputs")
    b.add_argument("--quick", action="store_true", help="a smaller grid (for a first look)")
    b.add_argument("--object", choices=["door", "lid"], default=None,
                   help="hinge-offset: the 0.9 m door (default) or the thesis's box lid (its Table 3 grid)")
    b.add_argument("--seeds", type=int, default=20, help="doors: number of random seeds")
    b.add_argument("--first-seed", type=int, default=0, help="doors: the first seed")
    b.add_argument("--runs", type=int, default=None, help="recording: missions with and without a recording (default 5)")
    b.add_argument("--spec", default=None, help="campaign: the spec (default campaigns/default.toml)")
    b.add_argument("--episodes", type=positive_int, default=None, help="campaign: episodes per run (default 8, --quick 4)")
    b.add_argument("--workers", type=positive_int, default=None, help="campaign: N, compared with 1 (default: one per core)")
    b.set_defaults(func=cmd_bench)

    cp = sub.add_parser("campaign", help="run many randomized missions from a TOML spec: results in SQLite, report.html")
    cp.add_argument("spec", help="campaign spec (TOML), e.g. campaigns/default.toml")
    cp.add_argument("--workers", type=positive_int, default=None, help="worker processes (default: one per core)")
    cp.add_argument("--ray", default=None, metavar="auto|ADDRESS",
                    help="run on Ray: auto starts a local instance, ADDRESS joins a cluster (pip install -e '.[cluster]')")
    cp.add_argument("--out", default=None, metavar="DIR",
                    help="folder for results.sqlite, report.html, plots and recordings (default campaign-out/<spec name>)")
    cp.add_argument("--resume", action="store_true", help="run only the episodes the store in --out does not hold yet")
    cp.add_argument("--episodes", type=positive_int, default=None, help="override the spec's number of episodes")
    cp.add_argument("--seed", type=seed, default=None, help="override the spec's campaign seed")
    cp.add_argument("--json", action="store_true", help="print one JSON object with the campaign's figures")
    cp.set_defaults(func=cmd_campaign)

    n = sub.add_parser("nodes", help="print the Groot2 TreeNodesModel of dora-bt's (and --nodes) behaviours")
    nodes_arg(n)
    n.add_argument("--builtin", action="store_true", help="include BehaviorTree.CPP's built-in nodes")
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
