"""Campaigns for real: real missions in worker processes, a real SQLite store, a real SIGKILL and
--resume, real Ray, the report in real headless Chromium. The campaigns are small and the trees
cheap (tests/campaign_fixtures/: look for the door once and drive towards it for 4 s; a node that
hangs, segfaults, exits or raises), so the whole file runs in about a minute on 2 cores."""

import html
import json
import os
import re
import shlex
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from dora_bt import cli
from dora_bt.campaign import draw_episode, load_spec
from dora_bt.campaign.report import as_expected, normalise_reason, wilson
from dora_bt.campaign.run import COMPARED
from dora_bt.campaign.spec import parse_run_argv

FIXTURES = Path(__file__).parent / "campaign_fixtures"
SMALL = FIXTURES / "small.toml"
CAMPAIGNS = Path(__file__).resolve().parent.parent / "campaigns"
DORA = [sys.executable, "-m", "dora_bt.cli"]
KEYS = {"episodes", "finished", "succeeded", "success_rate", "wilson_low", "crashed", "hung", "episodes_per_hour",
        "workers", "backend", "by_fault", "results", "report"}


def campaign(*args, timeout=180, **kwargs):
    return subprocess.run([*DORA, "campaign", *map(str, args)], capture_output=True, text=True, timeout=timeout, **kwargs)


def rows(store: Path) -> dict[int, dict]:
    db = sqlite3.connect(store)
    db.row_factory = sqlite3.Row
    out = {r["idx"]: dict(r) for r in db.execute("SELECT * FROM episodes")}
    db.close()
    for r in out.values():
        r["outcome"] = json.loads(r["outcome"]) if r["outcome"] else None
    return out


def same(a: dict, b: dict) -> bool:
    return all(a.get(k) == b.get(k) for k in COMPARED)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """20 cheap episodes of tests/campaign_fixtures/small.toml on 2 local workers."""
    out = tmp_path_factory.mktemp("small")
    proc = campaign(SMALL, "--episodes", 20, "--workers", 2, "--out", out, "--json")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, json.loads(proc.stdout), proc


# -- the spec -----------------------------------------------------------------------------------


@pytest.mark.parametrize("text, expected", [
    ("episodes = 3\nunknown_key = 1\n", "unknown key 'unknown_key'"),
    ("[door]\nwdith = 0.9\n", "[door]: unknown key 'wdith'"),
    ("[door]\nwidth = {uniform = [1.0]}\n", "door.width: uniform takes [lo, hi]"),
    ("[door]\nwidth = {uniform = [1.1, 0.8]}\n", "lo > hi"),
    ("[door]\nhinge = {choice = []}\n", "door.hinge: choice takes a non-empty list"),
    ("[door]\nhinge = {choice = ['left'], weights = [1, 2]}\n", "weights must be 1 numbers"),
    ("[door]\nwidth = {gauss = [0.9, 0.1]}\n", "a distribution is a value"),
    ("episodes = 3\n[door]\nwidth = {uniform = [0.5, 1.0]}\n", "): DoorSpec.width="),  # some widths below 0.7: the episode is named
    ("episodes = 3\n[start]\nheading = {uniform = [3.0, 3.5]}\n", "start.heading="),
    ("[faults.no_such_fault]\nprobability = 0.5\n", "unknown fault 'no_such_fault'"),
    ("[faults.blocked_door]\nprobability = 0.5\nsharpness = 2\n", "[faults.blocked_door]: unknown key 'sharpness'"),
    ("[faults.blocked_door]\nprobability = 1.5\n", "is not a probability"),
    ("[faults.locked_door]\nprobability = 0.6\n[faults.blocked_door]\nprobability = 0.6\n", "add up to at most 1"),
    ("episodes = 4\n[faults.blocked_door]\nprobability = 1.0\nangle = {uniform = [0.0, 4.0]}\n", "fault blocked_door.angle="),
    ("scene = 'moon'\n", "scene: 'moon' is not one of"),
    ("episodes = 0\n", "episodes: 0 is not an integer >= 1"),
    ("tree = 'missing.xml'\n", "tree file"),
    ("[door\nwidth = 1\n", "malformed TOML"),
])
def test_a_bad_spec_is_one_line_and_exit_2_before_anything_runs(tmp_path, capsys, text, expected):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    out = tmp_path / "out"
    code = cli.main(["campaign", str(spec), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("dora-bt: error: ") and err.count("\n") == 1, err
    assert expected in err, err
    assert not out.exists()  # nothing started, nothing written


def test_bad_command_lines_are_one_line_and_exit_2(tmp_path, capsys):
    for argv in (["campaign", str(tmp_path / "nope.toml")], ["campaign", str(SMALL), "--workers", "0"],
                 ["campaign", str(SMALL), "--workers", "many"], ["campaign", str(SMALL), "--episodes", "-3"]):
        try:
            code = cli.main(argv)
        except SystemExit as exc:  # argparse's own errors
            code = exc.code
        err = capsys.readouterr().err
        assert code == 2 and err.startswith("dora-bt: error: ") and err.count("\n") == 1, (argv, err)


def test_shipped_specs_load_and_every_episode_checks():
    from dora_bt.world import DoorSpec
    from dora_bt.world.faults import FAULTS

    default = load_spec(CAMPAIGNS / "default.toml")
    assert default.episodes == 1000 and default.scene == "random" and not default.faults
    assert set(default.door) == set(DoorSpec.field_names()) - {"initial_angle"}  # a door ajar is not clean
    assert (default.start["distance"].low, default.start["distance"].high) == (1.5, 5.0)
    assert default.door["closer"].high == 6.0 and set(default.door["opens"].values) == {"pull", "push"}
    faults = load_spec(CAMPAIGNS / "faults.toml", episodes=24)
    assert set(faults.faults) == set(FAULTS) and len(FAULTS) == 12
    for index in range(24):  # cycle: every fault, in turn, with parameters that parse
        episode = draw_episode(faults, index)
        assert [t.partition(":")[0] for t in episode.faults] == [list(faults.faults)[index % 12]]
        *_, parsed = parse_run_argv(episode.argv)
        assert [f.name for f in parsed] == [list(faults.faults)[index % 12]]


def test_episodes_come_from_the_campaign_seed_and_index_and_their_argv_is_exact():
    spec = load_spec(SMALL)
    a, b = draw_episode(spec, 3), draw_episode(spec, 3)
    assert a == b and a.argv == b.argv
    assert draw_episode(spec, 4).params != a.params and draw_episode(spec, 4).seed != a.seed
    assert load_spec(SMALL, seed=6).digest != spec.digest and draw_episode(load_spec(SMALL, seed=6), 3).params != a.params
    assert load_spec(SMALL, episodes=50).digest == spec.digest  # --episodes extends a campaign
    # the argv parses back to exactly the values drawn (floats as repr)
    _args, door, start, look, noise, faults = parse_run_argv(a.argv)
    assert door.width == a.params["door"]["width"] and door.closer == a.params["door"]["closer"]
    assert (start.distance, start.lateral, start.heading) == tuple(a.params["start"][k] for k in ("distance", "lateral", "heading"))
    assert look.leaf[:3] == tuple(a.params["look"]["leaf"]) and noise.depth_k == a.params["noise"]["depth_k"]
    # a redrawn start comes from the same stream; nothing else changes
    again = draw_episode(spec, 3, start_redraws=1)
    assert again.params["start"] != a.params["start"] and again.params["door"] == a.params["door"]


def test_wilson_interval_and_reason_normalisation():
    lo, hi = wilson(99, 100)
    assert lo == pytest.approx(0.9455, abs=1e-3) and hi == pytest.approx(0.9982, abs=1e-3)
    assert wilson(0, 0) == (None, None)
    assert normalise_reason("FirstAttempt/AdaptiveOpen: force_limit: |F|=118.3 N > limit 80.0 N") == \
        normalise_reason("FirstAttempt/AdaptiveOpen: force_limit: |F|=92 N > limit 80 N")
    assert normalise_reason("Switch2 failed after 3 tries") == "Switch2 failed after # tries"
    locked = "FAILURE: latch did not release"
    assert as_expected(locked, {"status": "FAILURE", "reason": "FirstAttempt/Unlatch: latch did not release: ..."})
    assert not as_expected(locked, {"status": "FAILURE", "reason": "FirstAttempt/AdaptiveOpen: grasp lost"})
    assert not as_expected(locked, {"status": "SUCCESS", "reason": "tree succeeded"})
    either = "SUCCESS (the opening resumes) or FAILURE: force limit (a safe stop)"
    assert as_expected(either, {"status": "SUCCESS", "reason": ""})
    # a tree that succeeded with the door short of 90 deg by the truth recovered nothing
    assert not as_expected(either, {"status": "SUCCESS", "reason": "tree succeeded, but ...", "door_opened": 0})
    assert as_expected(either, {"status": "FAILURE", "reason": "AdaptiveOpen: force limit: |F|=81 N"})
    assert not as_expected(either, {"status": "TIME_LIMIT", "reason": "time limit"})
    from dora_bt.world.faults import WheelSlip

    drifted = "FirstAttempt/ApproachHandle: odometry drift: the door's face is -9 cm and 2 deg from where it was " \
              "measured, and the corrected stand-off is unreachable: goal (0.21, 3.79) m is inside an obstacle"
    assert as_expected(WheelSlip.expected, {"status": "FAILURE", "reason": drifted})
    assert not as_expected(WheelSlip.expected, {"status": "FAILURE", "reason": "Grasp: timed out after 4.0 s"})


def test_a_door_is_told_by_whether_its_leaf_let_go_at_90_deg_closes_by_itself():
    from dora_bt.campaign.report import door_closing

    def row(**door):
        return {"params": {"door": door}, "outcome": None}

    assert door_closing(row(closer=4.0, friction=6.0)).startswith("closes by itself")  # 6.3 N m > 6 N m
    assert door_closing(row(closer=3.0, friction=6.0)).startswith("stays open")  # 4.7 N m < 6 N m
    assert door_closing(row(closer=0.0, friction=6.0)) == "no closer"
    assert door_closing(row(closer=4.0, friction=6.0, opens="pull")).startswith("pull: closes by itself")
    assert door_closing(row(closer=4.0)) is None  # the friction not drawn
    assert door_closing({"params": {"door": {"closer": 4.0, "friction": 1.0}},
                         "outcome": json.dumps({"target_kind": "drawer"})}) is None


# -- a campaign ---------------------------------------------------------------------------------


def test_a_campaign_commits_a_row_per_episode_and_prints_one_object(small):
    out, summary, proc = small
    assert KEYS <= set(summary)
    assert proc.stdout.count("\n") == 1  # exactly one object on stdout
    store = rows(out / "results.sqlite")
    assert sorted(store) == list(range(20)) and summary["finished"] == summary["episodes"] == 20
    statuses = [r["status"] for r in store.values()]
    assert summary["succeeded"] == statuses.count("SUCCESS") > 0
    assert summary["succeeded_not_opened"] == sum(r["status"] == "SUCCESS" and not r["door_opened"] for r in store.values())
    assert set(statuses) - {"SUCCESS"}, "the fixture should give some failures too"
    assert summary["crashed"] == summary["hung"] == 0 and summary["backend"] == "local" and summary["workers"] == 2
    assert summary["by_fault"] == {"none": {"episodes": 20, "succeeded": summary["succeeded"]}}
    assert summary["wilson_low"] < summary["success_rate"] and summary["episodes_per_hour"] > 0
    assert 0 < summary["utilisation"] <= 1.0
    assert Path(summary["results"]) == (out / "results.sqlite").resolve() and Path(summary["report"]).is_file()
    assert {r["worker"].split(" ")[0] for r in store.values()} == {"local-0.0", "local-1.0"}  # long-lived workers
    # recordings: every episode that is not SUCCESS, and the first successes (recordings.successes = 1)
    for r in store.values():
        if r["status"] != "SUCCESS":
            assert r["recording"] and (out / r["recording"]).is_file(), r
            assert r["reproduced"] in (None, 1), f"episode {r['idx']} ended otherwise when rerun to record it"
    kept = [r for r in store.values() if r["status"] == "SUCCESS" and r["recording"]]
    assert len(kept) <= 1 + 1  # one, and at most one more that was already running with a recording
    assert len(list((out / "recordings").glob("*.rrd"))) == len([r for r in store.values() if r["recording"]])
    assert not list(out.rglob("*.part"))


def test_a_printed_rerun_command_reproduces_its_row(small):
    out, _summary, _proc = small
    store = rows(out / "results.sqlite")
    page = (out / "report.html").read_text()
    # the most telling episode: one whose mission ran (a door seen and driven to) and did not succeed
    pick = next((r for r in store.values() if r["status"] == "TIME_LIMIT"),
                next(r for r in store.values() if r["status"] != "SUCCESS"))
    match = re.search(rf'<tr data-episode="{pick["idx"]}">.*?<code>(.*?)</code>', page, re.S)
    command = html.unescape(match.group(1))
    argv = shlex.split(command)
    assert argv[0] == "dora-bt" and argv[1] == "run" and argv[-2:] == ["--no-record", "--json"]
    proc = subprocess.run([*DORA, *argv[1:]], capture_output=True, text=True, timeout=120)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]
    outcome = json.loads(proc.stdout)
    assert same(outcome, pick["outcome"]), {k: (outcome.get(k), pick["outcome"].get(k)) for k in COMPARED}
    assert outcome["status"] == pick["status"] and outcome["reason"] == pick["reason"]


def test_an_existing_store_needs_resume_and_the_same_spec(small, tmp_path):
    out, summary, _proc = small
    again = campaign(SMALL, "--episodes", 20, "--out", out, "--json")
    assert again.returncode == 2 and "use --resume or another --out" in again.stderr and again.stderr.count("\n") == 1
    other = campaign(SMALL, "--episodes", 20, "--seed", 9, "--out", out, "--resume")
    assert other.returncode == 2 and "another spec" in other.stderr and other.stderr.count("\n") == 1
    done = campaign(SMALL, "--episodes", 20, "--out", out, "--resume", "--json")  # nothing left to run
    assert done.returncode == 0, done.stderr
    resumed = json.loads(done.stdout)
    assert resumed["finished"] == 20 and resumed["succeeded"] == summary["succeeded"]
    assert len(rows(out / "results.sqlite")) == 20


def test_the_report_shows_the_store_in_a_real_browser(small):
    if shutil.which("chromium") is None:
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright (the browser driver) is not installed")
    out, summary, _proc = small
    store = rows(out / "results.sqlite")
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=shutil.which("chromium"), headless=True,
                                    args=["--no-sandbox", "--no-first-run", "--disable-background-networking"])
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.goto((out / "report.html").resolve().as_uri())
        page.wait_for_load_state("load")
        images = page.eval_on_selector_all("img", "els => els.map(e => [e.getAttribute('src'), e.complete, e.naturalWidth])")
        cell = {key: page.inner_text(f"#{key}") for key in ("finished", "succeeded", "crashed", "hung", "episodes")}
        failed = page.eval_on_selector_all("#failed tr[data-episode]", "els => els.map(e => [e.dataset.episode, "
                                           "e.querySelector('.status').innerText])")
        kinds = page.eval_on_selector_all("#by-kind tr[data-kind]", "els => els.map(e => [e.dataset.kind, "
                                          "e.querySelector('.episodes').innerText, e.querySelector('.succeeded').innerText])")
        closing = page.eval_on_selector_all("#by-closer tr[data-closing]", "els => els.map(e => [e.dataset.closing, "
                                            "e.querySelector('.episodes').innerText])")
        browser.close()
    assert len(images) >= 5  # door kinds, failure reasons, success against each randomized parameter
    assert all(complete and width > 0 for _src, complete, width in images), images
    assert {src for src, *_ in images} >= {"plots/by-door-kind.png", "plots/failure-reasons.png", "plots/param-door-width.png",
                                          "plots/param-start-heading.png"}
    assert cell == {"finished": "20", "succeeded": str(summary["succeeded"]), "crashed": "0", "hung": "0", "episodes": "20"}
    assert sorted((int(i), s) for i, s in failed) == sorted((i, r["status"]) for i, r in store.items() if r["status"] != "SUCCESS")
    expected = {}
    for r in store.values():
        door = json.loads(r["params"])["door"]
        k = expected.setdefault(f"{door['opens']}-{door['hinge']}", [0, 0])
        k[0] += 1
        k[1] += r["status"] == "SUCCESS"
    assert {kind: [int(n), int(s)] for kind, n, s in kinds} == expected
    by_closer = Counter()
    for r in store.values():
        door = json.loads(r["params"])["door"]
        by_closer[door["opens"], "no" if door["closer"] == 0 else "closes" if door["closer"] * 1.5708 > door["friction"]
                  else "stays"] += 1
    assert {tuple(c.replace(":", "").split()[:2]): int(n) for c, n in closing} == by_closer


def test_ray_gives_the_local_pools_results(small, tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[cluster]')")
    out, summary, _proc = small
    proc = campaign(SMALL, "--episodes", 20, "--workers", 2, "--ray", "auto", "--out", tmp_path, "--json")
    assert proc.returncode == 0, proc.stderr[-3000:]
    on_ray = json.loads(proc.stdout)
    assert on_ray["backend"] == "ray" and on_ray["workers"] == 2 and on_ray["finished"] == 20
    local, remote = rows(out / "results.sqlite"), rows(tmp_path / "results.sqlite")
    assert sorted(remote) == sorted(local)
    for i in local:
        assert remote[i]["argv"] == local[i]["argv"] and remote[i]["params"] == local[i]["params"]
        assert same(remote[i]["outcome"], local[i]["outcome"]), i
        assert remote[i]["worker"].startswith("ray-")
    assert on_ray["succeeded"] == summary["succeeded"]


# -- workers that go wrong, campaigns that are killed ------------------------------------------


def test_workers_that_hang_or_die_are_recorded_and_replaced(tmp_path):
    sys.path.insert(0, str(FIXTURES))
    try:
        from misbehave import mode_for
    finally:
        sys.path.remove(str(FIXTURES))
    proc = campaign(FIXTURES / "misbehave.toml", "--workers", 2, "--out", tmp_path, "--json")
    assert proc.returncode == 1, proc.stderr[-3000:]  # the campaign ran to its end; some episodes did not
    summary = json.loads(proc.stdout)
    store = rows(tmp_path / "results.sqlite")
    assert sorted(store) == list(range(6)) and summary["finished"] == 6
    modes = {i: mode_for(json.loads(r["params"])["start"]["lateral"]) for i, r in store.items()}
    assert set(modes.values()) == {"ok", "hang", "segfault", "exception", "exit"}
    for i, r in store.items():
        mode, trace = modes[i], r["traceback"] or ""
        if mode == "ok":
            assert r["status"] == "SUCCESS", r
        elif mode == "hang":
            assert r["status"] == "hung" and "no result within 8 s" in r["reason"]
            assert "misbehave.py" in trace and "in update" in trace  # faulthandler's stacks before the kill
        elif mode == "segfault":
            assert r["status"] == "crashed" and "SIGSEGV" in r["reason"]
            assert "Segmentation fault" in trace and "misbehave.py" in trace
        elif mode == "exit":
            assert r["status"] == "crashed" and "exit code 3" in r["reason"]
        else:
            assert r["status"] == "crashed" and "ZeroDivisionError" in r["reason"] and "Traceback" in trace
    assert summary["crashed"] == sum(m in ("segfault", "exit", "exception") for m in modes.values())
    assert summary["hung"] == 1
    # every episode after a crash ran on a fresh worker of the same slot
    workers = {r["worker"].split(" ")[0] for r in store.values()}
    assert any(w.endswith(".1") or w.endswith(".2") for w in workers), workers


def _wait_for_rows(store: Path, n: int, proc, timeout: float = 90.0) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if store.exists():
            try:
                db = sqlite3.connect(store, timeout=1.0)
                count = db.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
                db.close()
                if count >= n:
                    return count
            except sqlite3.OperationalError:
                pass
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} rows after {timeout} s")


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0]
    except (FileNotFoundError, IndexError):
        return True
    return state in "ZX"


def test_resume_after_sigkill_loses_and_duplicates_nothing(small, tmp_path):
    reference = rows(small[0] / "results.sqlite")
    store = tmp_path / "results.sqlite"
    proc = subprocess.Popen([*DORA, "campaign", str(SMALL), "--episodes", "16", "--workers", "2", "--out", str(tmp_path),
                             "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        _wait_for_rows(store, 4, proc)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its workers, mid-episode
        proc.wait(timeout=30)
    before = rows(store)
    assert 4 <= len(before) < 16
    resumed = campaign(SMALL, "--episodes", 16, "--workers", 2, "--out", tmp_path, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    after = rows(store)
    assert sorted(after) == list(range(16)) and json.loads(resumed.stdout)["finished"] == 16
    for i, r in before.items():  # what was committed stays as it was
        assert after[i]["finished"] == r["finished"] and after[i]["session"] == r["session"] == 1
    assert {r["session"] for i, r in after.items() if i not in before} == {2}  # only the unfinished ran again
    for i, r in after.items():  # and gave what an uninterrupted campaign gives
        assert r["argv"] == reference[i]["argv"] and same(r["outcome"], reference[i]["outcome"]), i
    assert not list(tmp_path.rglob("*.part"))
    db = sqlite3.connect(store)
    assert db.execute("SELECT COUNT(*) FROM sessions").fetchone()[0] == 2
    db.close()


def test_workers_exit_when_the_campaign_dies(tmp_path):
    store = tmp_path / "results.sqlite"
    proc = subprocess.Popen([*DORA, "campaign", str(SMALL), "--episodes", "200", "--workers", "2", "--out", str(tmp_path),
                             "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        _wait_for_rows(store, 2, proc)
        db = sqlite3.connect(store)
        pids = {int(w.rsplit(" ", 1)[1]) for (w,) in db.execute("SELECT worker FROM episodes")}
        db.close()
        assert pids and not any(_gone(pid) for pid in pids)
        os.kill(proc.pid, signal.SIGKILL)  # the campaign alone: its workers must follow
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15
        while not all(_gone(pid) for pid in pids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert all(_gone(pid) for pid in pids), pids
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_bench_campaign_prints_the_parallel_efficiency(tmp_path):
    proc = subprocess.run([*DORA, "bench", "campaign", "--spec", str(SMALL), "--episodes", "4", "--workers", "2", "--json",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    assert out["episodes"] == 4 and out["workers"] == 2 and out["outcomes_differ"] == []  # 1 and 2 workers: same results
    assert out["t1_s"] > 0 and out["tn_s"] > 0
    assert out["efficiency"] == pytest.approx(out["t1_s"] / (2 * out["tn_s"]), rel=0.01)
    assert out["succeeded_1"] == out["succeeded_n"]


def test_a_start_inside_an_obstacle_is_drawn_again_from_the_same_stream(tmp_path):
    spec = load_spec(FIXTURES / "table.toml")
    in_table = lambda start: (start["distance"], start["lateral"]) == (5.2, 2.4)  # noqa: E731 (the workshop's table)
    expected = {}
    for i in range(spec.episodes):
        k = 0
        while in_table(draw_episode(spec, i, k).params["start"]):
            k += 1
        expected[i] = k
    assert sum(expected.values()) > 0
    proc = campaign(FIXTURES / "table.toml", "--workers", 1, "--out", tmp_path, "--json")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout)["start_redraws"] == sum(expected.values())
    for i, r in rows(tmp_path / "results.sqlite").items():
        final = draw_episode(spec, i, expected[i])
        assert r["start_redraws"] == expected[i] and r["status"] != "crashed", r
        assert json.loads(r["argv"]) == list(final.argv) and json.loads(r["params"]) == final.params
        assert not in_table(final.params["start"])
