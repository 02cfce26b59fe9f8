"""``dora-bt run TREE --watch [--from NODE]``: rerun the mission whenever the tree file (or
a ``--nodes`` module) is saved.

With ``--from NODE`` (a node's path, ``FirstAttempt/Grasp``, or its name, ``Grasp``) the
first run keeps a checkpoint taken just before the tick in which that node first
started: the world's whole state (:meth:`dora_bt.world.World.save_state`: MuJoCo's
``mj_getState``, the robot's controllers), the blackboard, and what every node had
returned. Every rerun starts there: the world and the blackboard are put back, and the
nodes before NODE's branch return what they returned then without running
(:func:`dora_bt.bt.runtime.replay_to`), so the mission goes on at NODE. Someone editing the
grasp subtree does not drive to the door again each time. The tree's own time limits
(``Timeout``) count from the checkpoint.

A tree that fails to load keeps the last good one running, and the error is printed.
Each run writes a recording of its own (``--record X.rrd`` gives ``X-1.rrd``, ``X-2.rrd``,
...) or, to a viewer, a recording with a new id. Ctrl-C stops.
"""

from __future__ import annotations

import copy
import json
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import py_trees

from .bt import load_node_modules
from .bt.registry import node_module_files
from .bt.runtime import replay_to
from .errors import DoraError

POLL_S = 0.3  # s between two looks at the files' modification times


class Restart(Exception):
    """The tree (or a node module) changed and loads: start the mission again."""

    def __init__(self, loaded):
        super().__init__("the tree changed")
        self.loaded = loaded


@dataclass
class Checkpoint:
    path: str  # the node it was taken for
    world: object  # dora_bt.world.WorldState
    blackboard: dict
    results: dict  # node path -> what it had last returned
    time: float  # s of simulated time


class Checkpointer:
    """Pre- and post-tick handlers: keep the state from just before the tick in which the
    node ``target`` (a path or a name) first started."""

    def __init__(self, world, target: str):
        self.world, self.target = world, target
        self.checkpoint: Checkpoint | None = None
        self._pending = None
        self._nodes = None

    def _matches(self, node) -> bool:
        path = getattr(node, "bt_path", "")
        return path == self.target or path.split("::")[0].endswith("/" + self.target) or node.name == self.target

    def before(self, tree) -> None:
        if self.checkpoint is not None:
            return
        if self._nodes is None:
            self._nodes = list(tree.root.iterate())
            if not any(self._matches(n) for n in self._nodes):
                raise DoraError(f"--from {self.target}: no node of that name or path in the tree")
        storage = py_trees.blackboard.Blackboard.storage
        self._pending = (self.world.save_state(), copy.deepcopy(dict(storage)), self.world.time)

    def after(self, tree) -> None:
        if self.checkpoint is not None or self._pending is None:
            return
        for node in self._nodes:
            if self._matches(node) and getattr(node, "bt_last", None) is not None:
                # The world and the blackboard from before this tick; what the nodes before
                # NODE's branch returned from after it (some completed in this very tick).
                state, board, t = self._pending
                results = {getattr(n, "bt_path", n.name): getattr(n, "bt_last", (None,))[0] for n in self._nodes}
                self.checkpoint = Checkpoint(node.bt_path, state, board, results, t)
                print(f"dora-bt: checkpoint at t = {t:.2f} s, as {node.bt_path} starts: reruns start there",
                      file=sys.stderr, flush=True)
                return


class FileWatcher:
    """A post-tick handler that raises :class:`Restart` once the watched files change and
    the tree loads again; a tree that does not load is reported once and the run goes on."""

    def __init__(self, load, files_of):
        self.load, self.files_of = load, files_of
        self.stamps = self._stamps()
        self._next = time.monotonic() + POLL_S

    def _stamps(self) -> dict:
        stamps = {}
        for path in self.files_of():
            try:
                stamps[str(path)] = path.stat().st_mtime_ns
            except OSError:
                stamps[str(path)] = None
        return stamps

    def changed(self) -> bool:
        stamps = self._stamps()
        if stamps != self.stamps:
            self.stamps = stamps
            return True
        return False

    def __call__(self, tree=None) -> None:
        if time.monotonic() < self._next:
            return
        self._next = time.monotonic() + POLL_S
        if self.changed():
            loaded = self.load()
            if loaded is not None:
                raise Restart(loaded)


def watch(args, door, start, live, pace, world_options: dict | None = None) -> int:
    """The ``--watch`` loop (see the module docstring); ``world_options``: ``make_world``'s
    look, noise, faults and cabinet, as ``dora-bt run`` without ``--watch`` gets them."""
    from .runner import RECORDINGS_DIR, execute, make_world, opens_lid
    from .tree import load_tree, scene_tree
    from .world.scenes import resolve_scene

    options = dict(world_options or {})
    scene, options["cabinet"] = resolve_scene(args.scene, args.seed, options.get("cabinet", ()))
    tree_path = Path(args.tree) if args.tree else scene_tree(scene)
    specs = getattr(args, "nodes", None) or []

    def load():
        try:
            nodes, _origins = load_node_modules(specs, fresh=True)
            py_trees.blackboard.Blackboard.storage.clear()
            root = load_tree(tree_path, nodes=nodes)
        except DoraError as exc:
            print(f"dora-bt: error: {exc} (the last good tree stays)", file=sys.stderr, flush=True)
            return None
        for problem in root.warnings:
            print(f"dora-bt: {problem}", file=sys.stderr)
        return root

    def files():
        return [tree_path, *node_module_files(specs)]

    root = load()
    if root is None:
        raise DoraError(f"{tree_path}: the tree does not load; fix it and run again")
    watcher = FileWatcher(load, files)

    def new_world():
        # The lid's start is the lid's, as run_mission places it (the tree may change between runs).
        target = "lid" if opens_lid(scene, root) else "door"
        return make_world(scene, door=door, start=start, seed=args.seed, target=target, **options)

    checkpoint: Checkpoint | None = None
    runs = 0
    try:
        while True:
            runs += 1
            world = new_world()
            forced: list[str] = []
            if checkpoint is not None:
                world.restore_state(checkpoint.world)
                storage = py_trees.blackboard.Blackboard.storage
                storage.clear()
                storage.update(copy.deepcopy(checkpoint.blackboard))
                try:
                    forced = replay_to(root, checkpoint.path, checkpoint.results)
                except KeyError:
                    print(f"dora-bt: {checkpoint.path} is no longer in the tree: starting from the beginning",
                          file=sys.stderr, flush=True)
                    checkpoint = None
                    world.close()
                    world = new_world()
            keeper = None
            if args.from_node and checkpoint is None:
                keeper = Checkpointer(world, args.from_node)
            record = _record_path(args, runs, RECORDINGS_DIR, tree_path)
            handlers = [watcher]
            tree_hooks = {}
            if keeper is not None:
                handlers.insert(0, keeper.after)
                tree_hooks["pre_tick"] = keeper.before
            sinks = live
            try:
                outcome = execute(root, world, time_limit=args.time_limit, record=record, live=sinks, pace=pace,
                                  handlers=handlers, recording_id=str(uuid.uuid4()), **tree_hooks)
            except Restart as restart:
                print(f"dora-bt: {tree_path} changed: rerunning", file=sys.stderr, flush=True)
                root = restart.loaded
                if keeper is not None and keeper.checkpoint is not None:
                    checkpoint = keeper.checkpoint
                continue
            finally:
                world.close()
            if keeper is not None and keeper.checkpoint is not None:
                checkpoint = keeper.checkpoint
            if checkpoint is not None:
                outcome["from_checkpoint"] = {"node": checkpoint.path, "sim_time_s": round(checkpoint.time, 3),
                                              "replayed": forced}
            _report(args, outcome, runs)
            print(f"dora-bt: watching {', '.join(str(f) for f in files())} (Ctrl-C stops)", file=sys.stderr, flush=True)
            while True:  # wait for the next change that loads
                time.sleep(POLL_S)
                if watcher.changed():
                    loaded = load()
                    if loaded is not None:
                        root = loaded
                        break
    except KeyboardInterrupt:
        return 130


def _record_path(args, run: int, folder: Path, tree_path: Path) -> Path | None:
    if args.record:
        path = Path(args.record)
        return path.with_name(f"{path.stem}-{run}{path.suffix}")
    if args.no_record or getattr(args, "connect", None) or getattr(args, "spawn", False) or getattr(args, "serve_web", None):
        return None
    folder.mkdir(exist_ok=True)
    return folder / f"{tree_path.stem}-{time.strftime('%Y%m%d-%H%M%S')}-{run}.rrd"


def _report(args, outcome: dict, run: int) -> None:
    if args.json:
        print(json.dumps(dict(outcome, run=run)), flush=True)
        return
    print(f"run {run}: {outcome['status']}: {outcome['reason']}", flush=True)
    if outcome.get("recording"):
        print(f"recording: {outcome['recording']}", flush=True)
