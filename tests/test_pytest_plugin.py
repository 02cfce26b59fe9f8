"""dora-bt's pytest plugin, as users meet it: the fixtures (used here directly, as any
project's tests would, with no conftest.py), the trace queries and their messages, and the
recordings a failing test leaves (the example project run in a subprocess)."""

import subprocess
import sys
from pathlib import Path

import pytest
import rerun as rr

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "my_robot_nodes"

LOGIC = """<root BTCPP_format="4"><BehaviorTree ID="Logic">
  <Sequence>
    <Script code="n := 0"/>
    <RetryUntilSuccessful name="Retry" num_attempts="5">
      <Sequence name="Attempt">
        <Script name="Count" code="n += 1"/>
        <Sleep name="Think" msec="100"/>
        <ScriptCondition name="Enough" code="n >= 3"/>
      </Sequence>
    </RetryUntilSuccessful>
    <AlwaysSuccess name="Done"/>
  </Sequence>
</BehaviorTree></root>"""


def test_run_tree_pure_logic_and_trace_queries(run_tree):
    result = run_tree(LOGIC)
    trace = result.trace
    assert result.outcome["status"] == "SUCCESS"
    assert trace.blackboard("n") == 3
    assert trace.blackboard("/n", t=0.0) == 1  # the first attempt's count, at the first tick
    assert trace.node("Enough").succeeded_before("Done")
    assert not trace.node("Done").succeeded_before("Enough")
    assert trace.status_at(t=0.0)["Think"] == "RUNNING"
    assert trace.never("Done", status="FAILURE")
    # the Sleep runs on the tree's clock: three attempts of 100 ms, one tick per 50 ms
    assert result.outcome["sim_time_s"] == pytest.approx(0.3, abs=0.051)


def test_a_failed_query_says_why_with_the_last_ticks(run_tree):
    trace = run_tree(LOGIC).trace
    check = trace.never("Enough", status="FAILURE")
    assert not check
    message = repr(check)
    assert message.startswith("Enough was FAILURE at t = 0.10 s")
    assert "tick" in message and "Enough" in message.splitlines()[1]  # the table of the last ticks
    with pytest.raises(LookupError, match="no node 'Nope'"):
        trace.node("Nope")


def test_run_node_in_a_world(dora_world, run_node):
    world = dora_world(scene="workshop", start=(3.0, 0.0, 0.0), seed=2)
    seen = run_node("DetectDoor", {"frames": 3}, world=world)
    assert seen.status == "SUCCESS", seen.outcome["reason"]
    door = seen.outputs["door"]
    assert abs(door.center - world.truth.door().center).max() < 0.03
    assert seen.trace.node("DetectDoor").succeeded()
    turned = run_node("TurnInPlace", {"angle": 0.5}, world=world)
    assert turned.status == "SUCCESS"
    assert turned.outcome["sim_time_s"] > seen.outcome["sim_time_s"]  # the same world goes on


def test_worlds_share_the_compiled_model_not_the_state(dora_world):
    a = dora_world(scene="workshop", door={"opens": "push"}, seed=4)
    b = dora_world(scene="workshop", door={"opens": "push"}, seed=4)
    assert a.model is not b.model and a.data is not b.data
    a.robot.command_gripper(0.0, force=10.0)  # the robot writes the gripper's force range into its model
    assert (a.model.actuator_forcerange != b.model.actuator_forcerange).any()
    a.step(0.5)
    assert a.time == pytest.approx(0.5) and b.time == 0.0
    assert a.dora_args == ["--scene", "workshop", "--door", "opens=push", "--start", "3,0,0", "--seed", "4"]


def test_dora_world_injects_faults_and_its_command_line_names_them(dora_world):
    from dora_bt.errors import DoraError

    world = dora_world(faults=["ft_dead:at=0.5", "camera_blackout"])
    assert world.dora_args[-4:] == ["--fault", "ft_dead:at=0.5", "--fault", "camera_blackout:start=0,duration=3"]
    world.step(0.6)
    first = world.robot.wrench()
    world.step(0.2)
    assert world.robot.wrench().stamp == first.stamp  # the dead sensor's reading no longer changes
    assert not world.robot.rgbd().rgb.any()  # a black frame
    with pytest.raises(DoraError, match="unknown fault"):
        dora_world(faults=["camera_blakout"])


def pytest_example(*args, cwd=EXAMPLE):
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args],
                          cwd=cwd, capture_output=True, text=True, timeout=600)


def test_a_failing_test_leaves_a_readable_recording_and_its_rerun_command(tmp_path):
    out = tmp_path / "out"
    proc = pytest_example("-m", "demo_failure", "--dora-record-failures", str(out))
    assert proc.returncode == 1, proc.stdout[-3000:]
    assert "recording:" in proc.stdout and "rerun: cd " in proc.stdout
    rrds = sorted(out.glob("*.rrd"))
    assert len(rrds) == 2  # NavigateToHandle, then the knock that failed
    entities = {str(chunk.entity_path) for chunk in rr.chunk.RrdReader(str(rrds[-1])).stream()}
    assert {"/world/base", "/events/KnockBeforeOpening", "/tree/state/KnockBeforeOpening", "/summary"} <= entities
    note = rrds[-1].with_suffix(".txt").read_text()
    assert "python -m pytest tests/test_knock.py::test_demo_a_failing_knock_leaves_a_recording" in note
    assert "'status': 'FAILURE'" in note and str(rrds[-1]) in note
    assert not (out / ".in-progress").exists()


def test_passing_tests_leave_nothing_unless_asked(tmp_path):
    out = tmp_path / "out"
    proc = pytest_example("-k", "three_times", "--dora-record-failures", str(out))
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert list(out.glob("*")) == []
    proc = pytest_example("-k", "three_times", "--dora-record-failures", str(out), "--dora-record-all")
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert len(list(out.glob("*.rrd"))) == 2


def test_the_readme_test_passes_as_written(tmp_path):
    readme = (EXAMPLE.parent.parent / "README.md").read_text()
    head = "def test_the_door_opens_and_the_grasp_comes_first"
    code = head + readme.split("```python\n" + head, 1)[1].split("```", 1)[0]
    (tmp_path / "test_readme.py").write_text(code)
    proc = pytest_example(str(tmp_path / "test_readme.py"), "--rootdir", str(tmp_path), cwd=EXAMPLE.parent.parent)
    assert proc.returncode == 0, proc.stdout[-3000:]
