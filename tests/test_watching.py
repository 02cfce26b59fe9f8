"""Watching a mission as users do: ``dora-bt run --groot`` with a real Groot2 client
(btview), ``--connect`` to a real Rerun server, ``--serve-web`` in a real browser
(headless Chromium), and ``--realtime``/``--pace``. Each run is a subprocess of the CLI."""

import json
import os
import signal
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

DORA = [sys.executable, "-m", "dora_bt.cli"]


def free_port(pair: bool = False) -> int:
    for _ in range(50):
        with socket.socket() as a:
            a.bind(("127.0.0.1", 0))
            port = a.getsockname()[1]
            if not pair:
                return port
            with socket.socket() as b:
                try:
                    b.bind(("127.0.0.1", port + 1))
                    return port
                except OSError:
                    continue
    raise RuntimeError("no free port")


def lanes(rrd: Path) -> dict[str, set[str]]:
    """Every state a node's lane took in a recording: node path -> {status names}."""
    states: dict[str, set[str]] = {}
    for chunk in rr.chunk.RrdReader(str(rrd)).stream():
        path = str(chunk.entity_path)
        if not path.startswith("/tree/state/"):
            continue
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.endswith(":state"):
                for value in batch.column(name).to_pylist():
                    if value:
                        states.setdefault(path[len("/tree/state/"):], set()).update(value)
    return states


def test_groot2_client_follows_a_live_mission(tmp_path):
    zmq = pytest.importorskip("zmq", reason="pyzmq (dora-bt[groot]) is not installed")  # noqa: F841
    btview = pytest.importorskip("btview.client", reason="btview (a Groot2 client) is not installed")
    from btview.model import NodeStatus

    port = free_port(pair=True)
    rrd = tmp_path / "groot.rrd"
    run = subprocess.Popen([*DORA, "run", "--groot", str(port), "--pace", "3", "--time-limit", "12", "--record", str(rrd),
                            "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        client = btview.Groot2Client("127.0.0.1", port, timeout_ms=500)
        deadline, model = time.monotonic() + 60, None
        while model is None and time.monotonic() < deadline:
            try:
                model = client.fetch_tree()
            except Exception:
                time.sleep(0.2)
        assert model is not None, "no FULLTREE reply"
        names = {n.uid: n.name for root in model.roots for n in root.walk()}
        assert {"DetectDoor", "NavigateToDoor", "AdaptiveOpen", "Mission"} <= set(names.values())
        polls = []
        while run.poll() is None and time.monotonic() < deadline:
            try:
                polls.append({names[uid]: (s.previous if s.status is NodeStatus.IDLE and s.previous else s.status)
                              for uid, s in client.poll().statuses.items() if uid in names})
            except Exception:
                break
            time.sleep(0.25)
        client.close()
    finally:
        out, err = run.communicate(timeout=120)
    assert run.returncode in (0, 1), err
    # at least two updates in which some node changed status
    changes = [i for i in range(1, len(polls)) if polls[i] != polls[i - 1]]
    assert len(changes) >= 2, polls
    # ... and every non-idle status the client saw is one the run's own recording shows for that node
    recorded = lanes(rrd)
    by_name: dict[str, set[str]] = {}
    for path, states in recorded.items():
        by_name.setdefault(path.rsplit("/", 1)[-1], set()).update(states)
    # (an idle node counts with the status it had before: "was SUCCESS")
    seen = {(name, status.name) for poll in polls for name, status in poll.items() if status is not NodeStatus.IDLE}
    assert ("NavigateToDoor", "RUNNING") in seen and ("Mission", "RUNNING") in seen, seen
    for name, status in seen:
        assert status in by_name.get(name, set()), (name, status, by_name.get(name))
    assert json.loads(out)["ticks"] > 0


def test_connect_streams_to_a_running_rerun_server(tmp_path):
    port = free_port()
    received = tmp_path / "received.rrd"
    rerun_cli = Path(sys.executable).parent / "rerun"  # the viewer rerun-sdk installs beside this Python
    # Its own process group: `rerun` is a Python launcher whose child is the server; a
    # terminate() of the launcher alone left the server running after the test.
    server = subprocess.Popen([str(rerun_cli), "--port", str(port), "--save", str(received)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        time.sleep(3)
        run = subprocess.run([*DORA, "run", "--connect", f"rerun+http://127.0.0.1:{port}/proxy", "--no-record",
                              "--time-limit", "4", "--json"], capture_output=True, text=True, timeout=300)
        assert run.returncode == 1, run.stderr  # TIME_LIMIT
        time.sleep(2)
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=30)
    assert received.is_file()
    entities = {str(chunk.entity_path) for chunk in rr.chunk.RrdReader(str(received)).stream()}
    assert {"/world/base", "/world/camera_live/image", "/tree/text", "/plots/angle/door_deg", "/summary"} <= entities


def test_pace_holds_simulated_time_to_wall_time():
    out = []
    for flags in ([], ["--realtime"], ["--pace", "2"]):
        run = subprocess.run([*DORA, "run", *flags, "--no-record", "--time-limit", "3", "--json"],
                             capture_output=True, text=True, timeout=300)
        out.append(json.loads(run.stdout))
    free, realtime, pace2 = (o["sim_time_s"] / o["wall_time_s"] for o in out)
    # The pace is a ceiling: a machine busy with other work (a campaign beside the suite) may
    # not reach it, and then the run goes as fast as it can, as the unpaced run shows.
    for speed, pace in ((realtime, 1.0), (pace2, 2.0)):
        assert speed <= pace + 0.1 * pace
        if free > 1.5 * pace:  # the machine could keep up: the pace is held, not undercut
            assert speed == pytest.approx(pace, rel=0.125)


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed (apt-get install chromium)")
def test_serve_web_shows_the_mission_in_a_browser(tmp_path):
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright (the browser driver) is not installed")
    port = free_port()
    run = subprocess.Popen([*DORA, "run", "--serve-web", str(port), "--time-limit", "20"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = run.stderr.readline()
            if "web viewer stays up at" in line:
                url = line.split(" at ", 1)[1].split(" until")[0]
        assert url, "the run did not say where its web viewer is"
        logs = []
        with playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"), headless=True, args=[
                "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
                "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update",
                "--disable-sync"])
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.on("console", lambda message: logs.append(message.text))
            page.goto(url)
            # The viewer (WebAssembly on a software GPU) takes 20-60 s to draw on a busy
            # 2-core machine: look every 5 s, for up to 120 s (a fixed 30 s wait failed
            # in a full suite run).
            shot = tmp_path / "web.png"
            green = 0.0
            deadline = time.monotonic() + 120
            page.wait_for_timeout(20000)
            while True:
                page.screenshot(path=str(shot))
                green = _green_fraction(shot)
                if green > 0.005 or time.monotonic() > deadline:
                    break
                page.wait_for_timeout(5000)
            browser.close()
    finally:
        run.terminate()
        run.wait(timeout=30)
    assert not [line for line in logs if "Data source failed" in line], logs[-5:]
    assert green > 0.005, f"the page shows no recording (green fraction {green:.4f})"


def _green_fraction(png) -> float:
    """The share of clearly green pixels: the node lanes' SUCCESS and the tree's colours."""
    import cv2

    image = cv2.imread(str(png))
    b, g, r = (image[..., k].astype(int) for k in range(3))
    return float(np.mean((g > r + 40) & (g > b + 40)))


def test_watch_reruns_from_a_checkpoint_and_keeps_the_last_good_tree(tmp_path):
    from dora_bt.tree import DEFAULT_TREE

    tree = tmp_path / "tree.xml"
    tree.write_text(DEFAULT_TREE.read_text())
    run = subprocess.Popen([*DORA, "run", str(tree), "--watch", "--from", "Grasp", "--no-record", "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = json.loads(run.stdout.readline())
        assert first["run"] == 1 and first["status"] == "SUCCESS" and first["door_opened"]
        assert first["from_checkpoint"]["node"] == "FirstAttempt/Grasp"
        # the user edits the opening: only 60 degrees
        tree.write_text(tree.read_text().replace('force_limit="80"/>', 'force_limit="80" target_angle_deg="60"/>'))
        second = json.loads(run.stdout.readline())
        assert second["run"] == 2 and second["status"] == "SUCCESS"
        assert 55.0 < second["max_door_angle_deg"] < 75.0  # the edit took
        replayed = second["from_checkpoint"]["replayed"]
        assert {"FindDoor", "NavigateToDoor", "FirstAttempt/ApproachHandle"} <= set(replayed)  # not driven again
        assert second["wall_time_s"] < first["wall_time_s"]
        # a tree that does not load: one error line, and the last good tree stays
        tree.write_text('<root BTCPP_format="4"><BehaviorTree')
        deadline = time.monotonic() + 30
        line = ""
        while "does not" not in line and "malformed" not in line and time.monotonic() < deadline:
            line = run.stderr.readline()
        assert "malformed XML" in line and "the last good tree stays" in line
    finally:
        run.terminate()
        run.wait(timeout=30)
