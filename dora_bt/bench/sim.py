"""``dora-bt bench sim``: cost of the simulation's parts on this machine
(see :mod:`dora_bt.world.timing` for what each figure times), then where one real mission's
wall time goes.

The mission is ``dora-bt run``'s default (workshop, default start and seed), run
``--runs`` rounds (default 3), each round: physics + IK alone (the reference,
:func:`~dora_bt.world.timing.physics_ik_realtime_factor`), the mission without a
recording, the mission with one (to a temporary file), the reference again. Each
mission's real-time factor (simulated s / wall s of the tick loop) is divided by the mean
of its round's two reference factors: ``ratio_without_recording`` and
``ratio_with_recording`` are the medians of those ratios over the rounds, so a machine
that others load at the same time slows both sides of a ratio alike. Cross-checks: the
best factors of the rounds against the best reference, the same ratios in the loop
thread's own CPU time (blind to other processes, not to Rerun's threads taking a core),
and the mission against the reference with its IK solved by :func:`mink.solve_ik` (the
same velocities at the cost they had before :class:`~dora_bt.world.motion.ArmIK` posed
the QP itself: IK is half of that reference, so a cheaper IK speeds the reference up
more than the mission, where it is a sixth).

The ratios come from missions timed as a whole (nothing wrapped); each round then runs the
mission once more without and with a recording with every part timed (a few % slower:
the wrappers), and the breakdown is the one of median wall time. It splits the tick
loop's wall time into exclusive parts (a part nested in
another counts only for itself): physics (mj_step), ik (ArmIK.solve), hand_controller
(the control laws skills run in the 100 Hz control step: the adaptive opening law, its
F/T conditioning), control (the rest of that step: set-points, sensor reads),
rendering (the camera's 640x480 RGB and depth renders), perception (the rest of an RGB-D
frame, its depth noise, and perception's hole filling, detection, estimation, fusion and
view checks), tree (ticking the tree: the behaviours and the tree language, perception excepted),
recording (the Rerun recorder's per-tick handler, its live-view renders included) and
other (what none of these took: the loop, the base's per-step set-points, the latches,
the scoring handlers). ``background_cpu_s`` is the CPU time the process's other threads
(Rerun's encoder and writer) took during the loop: on two shared cores it competes
with the loop. ``recording_close_s`` is the final flush after the loop, outside its wall
time.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

PARTS = ("physics", "ik", "hand_controller", "control", "rendering", "perception", "tree", "recording", "other")
LABELS = {
    "physics": "physics (mj_step)",
    "ik": "IK (ArmIK.solve)",
    "hand_controller": "hand controllers (skills' 100 Hz laws)",
    "control": "control step (set-points, sensor reads)",
    "rendering": "rendering (camera RGB + depth)",
    "perception": "perception (depth noise, detection, estimation)",
    "tree": "tree ticking (behaviours, tree language)",
    "recording": "recording (Rerun recorder)",
    "other": "other (loop, base servo, scoring)",
}
# What perception offers behaviours, looked up on the package at call time: wrapped while
# a mission is timed, so that its CPU time is charged to "perception".
_PERCEPTION_FUNCTIONS = ("estimate_door", "estimate_door_from_detection", "estimate_handle", "fuse_door_estimates",
                         "fuse_handle_estimates", "check_view", "propose_base_pose")
# ... and what behaviours import by name from perception's modules (looked up on the importing
# module): the depth's hole filling, the ajar check, the face check on arrival. Until
# these were wrapped too, their time went to "tree".
_PERCEPTION_IMPORTS = {"behaviours.perception": ("fill_speckle_holes", "measure_ajar"),
                       "behaviours.navigation": ("measure_ajar", "observe_plane_near")}


def _instrument_perception(timing):
    import importlib

    from .. import perception

    saved = [(perception, name, getattr(perception, name)) for name in _PERCEPTION_FUNCTIONS]
    for module_name, names in _PERCEPTION_IMPORTS.items():
        module = importlib.import_module(f"dora_bt.{module_name}")
        saved += [(module, name, getattr(module, name)) for name in names]
    detector = perception.GeometricDoorDetector
    saved.append((detector, "detect", vars(detector)["detect"]))
    for owner, name, fn in saved:
        setattr(owner, name, timing.wrap("perception", fn))

    def undo():
        for owner, name, fn in saved:
            setattr(owner, name, fn)

    return undo


def timed_mission(record: Path | None = None, split: bool = True) -> dict:
    """The default mission (``dora-bt run``'s), its wall time split into parts: the
    outcome, plus ``breakdown`` (part -> s), ``wall_s``, ``realtime_factor``, ``cpu_s``,
    ``background_cpu_s`` and, with a recording, ``recording_close_s``. Not ``split``:
    the tick loop's wall and CPU time only, nothing wrapped (``breakdown`` is all "other")."""
    import py_trees

    from ..runner import Start, execute, make_world
    from ..tree import DEFAULT_TREE, load_tree
    from ..world.timing import Breakdown, instrument

    py_trees.blackboard.Blackboard.storage.clear()
    root = load_tree(DEFAULT_TREE)
    world = make_world("workshop", start=Start())
    timing = Breakdown(split=split)
    if split:
        undo = [instrument(world, timing), _instrument_perception(timing)]
    else:
        world.timing = timing
        undo = []
    try:
        outcome = execute(root, world, record=record)
        after_loop_s = time.perf_counter() - timing.stopped_at
    finally:
        for fn in undo:
            fn()
        world.close()
    outcome["breakdown"] = timing.parts(PARTS)
    outcome["wall_s"] = timing.wall_s
    outcome["realtime_factor"] = outcome["sim_time_s"] / timing.wall_s
    outcome["cpu_s"] = timing.cpu_s
    outcome["main_thread_cpu_s"] = timing.main_thread_cpu_s
    outcome["background_cpu_s"] = timing.cpu_s - timing.main_thread_cpu_s
    if record is not None:
        outcome["recording_close_s"] = after_loop_s
    return outcome


def mission_ratios(rounds: int = 3) -> dict:
    """The mission against physics + IK alone, ``rounds`` times (see the module docstring)."""
    from ..world import World, build_scene
    from ..world.timing import physics_ik_realtime_factor

    reference = World(build_scene("workshop"))
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        rrd = Path(folder) / "bench.rrd"
        timed_mission(record=rrd)  # warm: imports, the first GL context, Rerun's threads
        physics_ik_realtime_factor(reference)
        for _ in range(rounds):
            before = physics_ik_realtime_factor(reference, cpu=True)
            stock_before = physics_ik_realtime_factor(reference, stock_ik=True)
            plain = timed_mission(split=False)
            recorded = timed_mission(record=rrd, split=False)
            stock_after = physics_ik_realtime_factor(reference, stock_ik=True)
            after = physics_ik_realtime_factor(reference, cpu=True)
            split_plain, split_recorded = timed_mission(), timed_mission(record=rrd)
            ref, ref_cpu = (before[0] + after[0]) / 2, (before[1] + after[1]) / 2
            for mission in (plain, recorded):
                mission["cpu_realtime_factor"] = mission["sim_time_s"] / mission["main_thread_cpu_s"]
            stock = (stock_before + stock_after) / 2
            rows.append(dict(
                reference=ref, reference_cpu=ref_cpu, plain=plain, recorded=recorded, stock=stock,
                stock_plain=plain["realtime_factor"] / stock, stock_recorded=recorded["realtime_factor"] / stock,
                ratio_plain=plain["realtime_factor"] / ref, ratio_recorded=recorded["realtime_factor"] / ref,
                cpu_plain=plain["cpu_realtime_factor"] / ref_cpu,
                cpu_recorded=recorded["cpu_realtime_factor"] / ref_cpu,
                best_reference=max(before[0], after[0]),
                split_plain=split_plain, split_recorded=split_recorded,
            ))
    reference.close()
    for row in rows:
        for mission in (row["plain"], row["recorded"], row["split_plain"], row["split_recorded"]):
            if mission["status"] != "SUCCESS":
                raise RuntimeError(f"the timed mission did not succeed: {mission['reason']}")

    def median_split(key):  # the split mission of median wall time
        return sorted((r[key] for r in rows), key=lambda m: m["wall_s"])[len(rows) // 2]

    best_ref = max(r["best_reference"] for r in rows)
    return {
        "rounds": rounds,
        "physics_ik_realtime_factor": statistics.median(r["reference"] for r in rows),
        "realtime_factor_without_recording": statistics.median(r["plain"]["realtime_factor"] for r in rows),
        "realtime_factor_with_recording": statistics.median(r["recorded"]["realtime_factor"] for r in rows),
        "ratio_without_recording": statistics.median(r["ratio_plain"] for r in rows),
        "ratio_with_recording": statistics.median(r["ratio_recorded"] for r in rows),
        "ratios_without_recording": [r["ratio_plain"] for r in rows],
        "ratios_with_recording": [r["ratio_recorded"] for r in rows],
        # Cross-checks: the best of each over the rounds (the least disturbed runs), and
        # the ratios in the loop thread's own CPU time (blind to other processes).
        "best_ratio_without_recording": max(r["plain"]["realtime_factor"] for r in rows) / best_ref,
        "best_ratio_with_recording": max(r["recorded"]["realtime_factor"] for r in rows) / best_ref,
        "cpu_ratio_without_recording": statistics.median(r["cpu_plain"] for r in rows),
        "cpu_ratio_with_recording": statistics.median(r["cpu_recorded"] for r in rows),
        "physics_ik_cpu_realtime_factor": statistics.median(r["reference_cpu"] for r in rows),
        "cpu_realtime_factor_without_recording": statistics.median(r["plain"]["cpu_realtime_factor"] for r in rows),
        "cpu_realtime_factor_with_recording": statistics.median(r["recorded"]["cpu_realtime_factor"] for r in rows),
        # Against physics + IK with the IK as mink.solve_ik solves it (the same velocities,
        # its cost before ArmIK posed the QP itself): the yardstick the issue measured with.
        "physics_stock_ik_realtime_factor": statistics.median(r["stock"] for r in rows),
        "ratio_without_recording_vs_stock_ik": statistics.median(r["stock_plain"] for r in rows),
        "ratio_with_recording_vs_stock_ik": statistics.median(r["stock_recorded"] for r in rows),
        "sim_time_s": rows[0]["plain"]["sim_time_s"],
        "ticks": rows[0]["plain"]["ticks"],
        "without_recording": _summary(median_split("split_plain")),
        "with_recording": _summary(median_split("split_recorded")),
    }


def _summary(mission: dict) -> dict:
    keys = ("wall_s", "realtime_factor", "cpu_s", "background_cpu_s", "recording_close_s", "live_frames")
    out = {k: mission[k] for k in keys if k in mission}
    out["breakdown_s"] = mission["breakdown"]
    out["breakdown_pct"] = {k: 100.0 * v / mission["wall_s"] for k, v in mission["breakdown"].items()}
    return out


def _rounded(value):
    if isinstance(value, float):
        return round(value, 4)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return value


def run(args) -> int:
    from ..world.timing import simulation_timings

    figures = simulation_timings()
    mission = mission_ratios(rounds=max(1, int(getattr(args, "runs", None) or 3)))
    if args.json:
        print(json.dumps(_rounded({**figures, "mission": mission, "ratio_with_recording": mission["ratio_with_recording"],
                                   "ratio_without_recording": mission["ratio_without_recording"]})))
        return 0
    for k, v in figures.items():
        print(f"{k:36s} {v:10.3f}")
    plain, recorded = mission["without_recording"], mission["with_recording"]
    print()
    print(f"default mission: {mission['sim_time_s']:.1f} s simulated, {mission['ticks']} ticks; {mission['rounds']} rounds; "
          f"parts timed in runs of their own (the median's)")
    print(f"{'part of the wall time':48s} {'no recording':>18s} {'recording':>18s}")
    for part in PARTS:
        a, b = plain["breakdown_s"][part], recorded["breakdown_s"][part]
        print(f"{LABELS[part]:48s} {a:8.3f} s {plain['breakdown_pct'][part]:5.1f} % "
              f"{b:8.3f} s {recorded['breakdown_pct'][part]:5.1f} %")
    print(f"{'wall time (tick loop, parts timed)':48s} {plain['wall_s']:8.3f} s {100.0:5.1f} % {recorded['wall_s']:8.3f} s {100.0:5.1f} %")
    print(f"{'  other threads CPU (Rerun), alongside':48s} {plain['background_cpu_s']:8.3f} s {'':7s} "
          f"{recorded['background_cpu_s']:8.3f} s")
    print(f"{'  final flush after the loop':48s} {'':18s} {recorded.get('recording_close_s', 0.0):8.3f} s")
    print()
    print(f"{'physics + IK alone (x real time)':48s} {mission['physics_ik_realtime_factor']:8.2f}")
    print(f"{'mission without recording (x real time)':48s} {mission['realtime_factor_without_recording']:8.2f}")
    print(f"{'mission with recording (x real time)':48s} {mission['realtime_factor_with_recording']:8.2f}")
    print(f"{'ratio_without_recording (mission / physics+IK)':48s} {mission['ratio_without_recording']:8.3f}   "
          f"rounds: {', '.join(f'{r:.3f}' for r in mission['ratios_without_recording'])}")
    print(f"{'ratio_with_recording (mission / physics+IK)':48s} {mission['ratio_with_recording']:8.3f}   "
          f"rounds: {', '.join(f'{r:.3f}' for r in mission['ratios_with_recording'])}")
    print(f"{'  cross-checks: best of the rounds':48s} {mission['best_ratio_without_recording']:8.3f} without, "
          f"{mission['best_ratio_with_recording']:.3f} with recording")
    print(f"{'  in the loop thread CPU time':48s} {mission['cpu_ratio_without_recording']:8.3f} without, "
          f"{mission['cpu_ratio_with_recording']:.3f} with recording (simulated s per CPU s: physics + IK "
          f"{mission['physics_ik_cpu_realtime_factor']:.1f}, mission {mission['cpu_realtime_factor_without_recording']:.1f} / "
          f"{mission['cpu_realtime_factor_with_recording']:.1f})")
    print(f"{'physics + IK as mink.solve_ik (x real time)':48s} {mission['physics_stock_ik_realtime_factor']:8.2f}   "
          f"(the same velocities, the IK's cost before ArmIK posed the QP)")
    print(f"{'  the mission against it':48s} {mission['ratio_without_recording_vs_stock_ik']:8.3f} without, "
          f"{mission['ratio_with_recording_vs_stock_ik']:.3f} with recording")
    return 0
