"""The whole mission: the default tree opens the workshop door, and its recording reads back."""

import json
import subprocess
import sys

import numpy as np
import pytest
import rerun as rr


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    rrd = tmp_path_factory.mktemp("rec") / "mission.rrd"
    proc = subprocess.run(
        [sys.executable, "-m", "dora_bt.cli", "run", "--json", "--record", str(rrd)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    return proc, rrd


def test_default_run_opens_the_door(mission):
    proc, rrd = mission
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    assert out["status"] == "SUCCESS"
    assert out["door_angle_deg"] >= 90.0
    assert out["door_center_error_m"] < 0.03
    assert out["handle_error_m"] < 0.015
    assert out["hinge_error_m"] < 0.03
    assert out["peak_force_n"] < 80.0
    assert out["recording"] == str(rrd)
    assert set(out) >= {"status", "reason", "sim_time_s", "wall_time_s", "ticks", "recording"}


def test_recording_has_every_tick_and_the_entities(mission):
    proc, rrd = mission
    out = json.loads(proc.stdout)
    assert rrd.is_file() and not rrd.with_name(rrd.name + ".part").exists()
    assert rrd.stat().st_size < 50e6
    ticks_of: dict[str, set] = {}
    for chunk in rr.chunk.RrdReader(str(rrd)).stream():
        path = str(chunk.entity_path)
        batch = chunk.to_record_batch()
        if "tick" in batch.schema.names:
            ticks_of.setdefault(path, set()).update(int(t) for t in batch.column("tick").to_pylist() if t is not None)
        else:
            ticks_of.setdefault(path, set())
    for entity in (
        "/world/base",
        "/world/ur_forearm_link",
        "/world/door0_leaf",
        "/world/camera/image",
        "/world/camera_live/image",
        "/world/camera_depth/depth",
        "/tree/graph",
        "/tree/text",
        "/events/mission",
        "/summary",
        "/plots/angle/door_deg",
        "/plots/force/radial_n",
        "/plots/force/limit_n",
        "/plots/hinge/error_m",
        "/plots/speed/base_m_s",
        "/world/hand/v_ref",
        "/world/hand/v_ref_no_feedback",
        "/world/estimate/door",
        "/world/truth/door",
    ):
        assert entity in ticks_of, f"{entity} missing"
    ticks = out["ticks"]
    # Every tick is there, on per-tick series, on the wrist camera's pose and on the tree's
    # state lanes, which get one closing row after the last tick.
    assert ticks_of["/plots/angle/door_deg"] == set(range(ticks))
    assert ticks_of["/world/base"] == set(range(ticks))
    assert ticks_of["/world/camera_live"] >= set(range(ticks))
    lanes = [p for p in ticks_of if p.startswith("/tree/state/")]
    assert len(lanes) >= 10 and all(ticks in ticks_of[p] for p in lanes)
    # The live wrist camera is a stream over the whole run (perception took only a few frames).
    live = sorted(ticks_of["/world/camera_live/image"])
    assert len(live) >= 5 and live[0] == 0 and live[-1] > 0.8 * ticks
    assert len(live) > len(ticks_of["/world/camera/image"])
    # Blackboard entities are named by their keys.
    board = {p for p in ticks_of if p.startswith("/tree/blackboard/")}
    assert "/tree/blackboard/door" in board and "/tree/blackboard/FirstAttempt/handle" in board
    assert "/tree/blackboard/target" in board  # FirstAttempt's target, remapped to the mission's
    assert not [p for p in board if "-" in p.rsplit("/", 1)[-1]]  # no py_trees UUIDs
    # The door angle series ends open.
    angles = _scalars(rrd, "/plots/angle/door_deg")
    assert angles[-1] >= 90.0 and angles[0] < 1.0


def _scalars(rrd, entity) -> np.ndarray:
    rows = []
    for chunk in rr.chunk.RrdReader(str(rrd)).stream():
        if str(chunk.entity_path) != entity:
            continue
        batch = chunk.to_record_batch()
        col = [n for n in batch.schema.names if n.endswith("scalars")][0]
        ticks = batch.column("tick").to_pylist()
        values = batch.column(col).to_pylist()
        rows += [(t, v[0]) for t, v in zip(ticks, values)]
    rows.sort()
    return np.array([v for _, v in rows])
