"""dora-bt's pytest plugin: behaviour tests for trees and nodes, in any project that has
dora-bt installed (the ``pytest11`` entry point loads it; no ``conftest.py`` needed).

Fixtures:

* ``dora_world(scene="workshop", door={...}, start=(d, lateral, heading), seed=None,
  noise=None)`` -> a ready :class:`dora_bt.world.World` (its Robot is ``world.robot``),
  closed after the test. The compiled model is cached per (scene, door, seed) for the
  session; every world has its own copy and its own state.
* ``run_tree(tree, nodes=None, world=None, time_limit=60.0, blackboard=None)`` ->
  :class:`dora_bt.testing.RunResult` (``.outcome`` is ``dora-bt run --json``'s object,
  ``.trace`` the :class:`dora_bt.testing.Trace`). Without a world the tree is pure logic.
* ``run_node(node, ports=None, nodes=None, world=None, time_limit=30.0)`` ->
  :class:`dora_bt.testing.NodeResult` (``.status``, ``.outputs``, ``.trace``).

Options: ``--dora-record-failures DIR`` (ini: ``dora_record_failures``) keeps the Rerun
recording of every world run of a failing test in DIR, with a ``.txt`` beside it holding
the command that reruns the test; passing tests leave nothing. ``--dora-record-all`` keeps
every test's recordings (in DIR, or ``dora-recordings/``).

Markers: ``dora_slow`` (mark heavy tests yourself; ``-m "not dora_slow"`` skips them) and
``dora_world``, given automatically to every test that uses ``dora_world``.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

_RECORDINGS = pytest.StashKey[list]()


def pytest_addoption(parser):
    group = parser.getgroup("dora-bt")
    group.addoption("--dora-record-failures", metavar="DIR", default=None,
                    help="keep the Rerun recordings (.rrd) of failing tests in DIR, with the command that reruns them")
    group.addoption("--dora-record-all", action="store_true", default=False,
                    help="keep every test's recordings (in --dora-record-failures DIR, or dora-recordings/)")
    parser.addini("dora_record_failures", "folder for the recordings of failing tests (like --dora-record-failures)", default="")


def pytest_configure(config):
    config.addinivalue_line("markers", "dora_slow: a heavy dora-bt test (skip with -m 'not dora_slow')")
    config.addinivalue_line("markers", "dora_world: the test simulates a world (given to tests using dora_world)")


def pytest_collection_modifyitems(items):
    for item in items:
        if "dora_world" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.dora_world)


def _record_dir(config) -> Path | None:
    folder = config.getoption("--dora-record-failures") or config.getini("dora_record_failures")
    if not folder and config.getoption("--dora-record-all"):
        folder = "dora-recordings"
    return Path(folder) if folder else None


@pytest.fixture
def dora_world(request):
    """A factory of ready worlds, closed after the test."""
    from .testing import make_test_world

    worlds = []

    def make(scene: str = "workshop", door=None, start=None, seed: int | None = None, faults=None, noise=None):
        world = make_test_world(scene, door=door, start=start, seed=seed, faults=faults, noise=noise)
        worlds.append(world)
        return world

    yield make
    for world in worlds:
        world.close()


def _slug(nodeid: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", nodeid).strip("_")[-150:]


def _recording_path(request) -> Path | None:
    """Where the next world run of this test records, while the test runs (or None)."""
    folder = _record_dir(request.config)
    if folder is None:
        return None
    pending = folder / ".in-progress"
    pending.mkdir(parents=True, exist_ok=True)
    runs = request.node.stash.setdefault(_RECORDINGS, [])
    return pending / f"{_slug(request.node.nodeid)}-{len(runs) + 1}.rrd"


@pytest.fixture
def run_tree(request):
    """Run a tree (a path or XML text) in a world from ``dora_world``, or as pure logic."""
    from . import testing

    def run(tree, nodes=None, world=None, time_limit: float = 60.0, blackboard=None):
        record = _recording_path(request) if world is not None else None
        result = testing.run_tree(tree, nodes=nodes, world=world, time_limit=time_limit, blackboard=blackboard,
                                  record=record)
        if record is not None:
            request.node.stash[_RECORDINGS].append((record, tree, world, result.outcome))
        return result

    return run


@pytest.fixture
def run_node(request):
    """Run one behaviour with given ports until it leaves RUNNING."""
    from . import testing

    def run(node, ports=None, nodes=None, world=None, time_limit: float = 30.0):
        record = _recording_path(request) if world is not None else None
        result = testing.run_node(node, ports=ports, nodes=nodes, world=world, time_limit=time_limit, record=record)
        if record is not None:
            request.node.stash[_RECORDINGS].append((record, None, world, result.outcome))
        return result

    return run


def _rerun_command(item) -> str:
    return f"cd {shlex.quote(str(item.config.rootpath))} && python -m pytest {shlex.quote(item.nodeid)}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.when != "call":
        return
    runs = item.stash.get(_RECORDINGS, [])
    if not runs:
        return
    folder = _record_dir(item.config)
    keep = report.failed or item.config.getoption("--dora-record-all")
    lines = []
    for record, tree, world, result in runs:
        if not record.exists():
            continue
        if not keep:
            record.unlink()
            continue
        final = folder / record.name
        shutil.move(str(record), final)
        rerun = _rerun_command(item)
        text = [f"test: {item.nodeid} ({'failed' if report.failed else 'passed'})",
                f"rerun the test: {rerun}",
                f"open the recording: rerun {final}"]
        if isinstance(tree, (str, Path)) and not str(tree).lstrip().startswith("<") and getattr(world, "dora_args", None):
            cli = ["dora-bt", "run", str(tree), *world.dora_args, "--record", str(final.with_suffix(".cli.rrd"))]
            text.append("the same mission from the command line (the test's own nodes need --nodes): "
                        + " ".join(shlex.quote(a) for a in cli))
        text.append(f"outcome: {dict(result, recording=str(final))}")
        final.with_suffix(".txt").write_text("\n".join(text) + "\n")
        lines += [f"recording: {final}", f"rerun: {rerun}"]
    if lines:
        report.sections.append(("dora-bt", "\n".join(lines)))
    item.stash[_RECORDINGS] = []


def pytest_sessionfinish(session):
    folder = _record_dir(session.config)
    if folder is not None:
        shutil.rmtree(folder / ".in-progress", ignore_errors=True)

