"""One episode, as a worker runs it: its ``dora-bt run`` argv through the CLI's own parser and
``cmd_run``, so that the command line stored with the row reproduces it by construction.

This module runs inside worker processes (local or Ray); the parent never calls
:func:`execute_job` itself.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import time
import traceback
from dataclasses import dataclass

from ..errors import DoraError, StartRefused
from .spec import MAX_START_REDRAWS, CampaignSpec, draw_episode

# dora_bt.runner.make_world's message for a start whose footprint overlaps an obstacle (a
# start drawn into the table, a wall); such a start is drawn again from the episode's stream.


@dataclass(frozen=True)
class Job:
    """What a worker is asked to do: run episode ``index`` (``kind`` "episode"), or rerun it with
    a recording (``kind`` "recording", ``record``: the .rrd path) from its final argv."""

    index: int
    kind: str
    argv: tuple
    spec: CampaignSpec | None = None  # to draw another start when one is refused (episodes only)
    record: str | None = None
    timeout: float = 300.0  # s of wall-clock time


def recording_argv(argv, record: str) -> tuple:
    """``argv`` with ``--no-record`` replaced by ``--record record``."""
    argv = list(argv)
    i = argv.index("--no-record")
    return tuple(argv[:i] + ["--record", record] + argv[i + 1:])


_parser = None


def run_argv(argv) -> tuple[int, dict]:
    """Run ``dora-bt <argv>`` (a ``run ... --json`` command) in this process: the exit code and
    the outcome it printed."""
    global _parser
    from .. import cli

    if _parser is None:
        _parser = cli.build_parser()
    args = _parser.parse_args(list(argv))
    if args.func is not cli.cmd_run or not args.json:
        raise DoraError(f"an episode is a 'dora-bt run ... --json' command, not {' '.join(argv)}")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = args.func(args)
    lines = [line for line in out.getvalue().splitlines() if line.startswith("{")]
    return int(code or 0), json.loads(lines[-1])


def execute_job(job: Job, worker: str) -> dict:
    """Run ``job``; never raises for what happens inside the episode. Returns the result the
    parent stores: ``state`` "done" with the ``outcome``, or "crashed" with the ``traceback``."""
    t0 = time.perf_counter()
    argv = tuple(job.argv)  # what the row stores: the --no-record command line
    redraws, params = 0, None
    result = {"index": job.index, "kind": job.kind, "worker": worker, "start_redraws": 0, "params": None,
              "outcome": None, "traceback": None, "reason": None}
    try:
        while True:
            try:
                code, outcome = run_argv(argv if job.record is None else recording_argv(argv, job.record))
                break
            except StartRefused:  # inside an obstacle or outside the room: draw the start again
                if job.spec is None or redraws >= MAX_START_REDRAWS:
                    raise
                redraws += 1
                episode = draw_episode(job.spec, job.index, redraws)
                argv, params = episode.argv, episode.params
        result.update(state="done", outcome=outcome, exit_code=code)
    except BaseException as exc:  # an episode that raises is a crashed episode, and the worker goes on
        if isinstance(exc, KeyboardInterrupt):
            raise
        result.update(state="crashed", traceback=traceback.format_exc(),
                      reason=f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
    result.update(argv=list(argv), params=params, start_redraws=redraws, episode_s=time.perf_counter() - t0,
                  pid=os.getpid())
    return result
