"""The benchmark commands run and print their figures (the figures themselves are read
by people from `dora-bt bench ...`; here only what must always hold is checked)."""

import json
import subprocess
import sys


def bench(*args, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "dora_bt.cli", "bench", *args, "--json", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


def test_bench_sim_prints_every_figure(tmp_path):
    out = bench("sim", "--runs", "1", tmp_path=tmp_path)  # one round of the mission (the benchmark's default 3)
    for key in ("mj_step_ms", "ik_solve_ms", "rgb_640x480_ms", "depth_640x480_ms", "physics_ik_100hz_realtime_factor"):
        assert out[key] > 0


def test_bench_pose_grid_quick(tmp_path):
    out = bench("pose-grid", "--quick", tmp_path=tmp_path)
    assert out["cases_detected"] == out["cases_total"] > 0
    # Issue targets, checked on the quick grid (edges and 45 degree views included).
    assert out["median_center_error_m"] <= 0.03
    assert out["p95_center_error_after_remeasure_m"] <= 0.06
    assert out["median_normal_error_deg"] <= 2.0
    assert out["median_handle_error_m"] <= 0.015
    ok, total = map(int, out["hinge_side_correct"].split("/"))
    assert ok == total
    assert (tmp_path / "pose_grid.csv").is_file() and (tmp_path / "pose_grid.png").is_file()
    assert {"family", "distance_m", "dx_m", "dz_m", "trusted"} <= set(out["cases"][0])


def test_bench_tree_prints_every_figure(tmp_path):
    out = bench("tree", tmp_path=tmp_path)
    assert out["logic_tree_nodes"] >= 40
    for key in ("load_open_door_ms", "check_open_door_ms", "tick_logic_tree_us", "tick_py_trees_equivalent_us"):
        assert out[key] > 0
