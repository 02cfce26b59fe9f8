"""The local backend: long-lived worker processes (imports take seconds), one episode at a time
each, under a wall-clock limit.

- A worker that does not answer within the job's ``timeout`` is asked for its Python stacks
  (``faulthandler`` on SIGUSR1, into its log), then killed and replaced: the episode is ``hung``.
- A worker that dies (a segfault, ``os._exit``, the OOM killer) is replaced: the episode is
  ``crashed``, with what the worker left in its log (``faulthandler`` writes a segfault's
  traceback there) and how it ended.
- A worker exits when the campaign dies: its pipe reaches EOF, and on Linux the kernel sends it
  SIGKILL when its parent goes (``prctl(PR_SET_PDEATHSIG)``).

Each worker's stdout and stderr (MuJoCo's own messages included) go to
``<out>/workers/worker-<slot>.<generation>.log``, never to the campaign's terminal.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import DoraError
from .episode import Job

LOG_TAIL = 8000  # characters of a dead worker's log kept with its episode
EPISODE_MARK = "=== dora-bt campaign: episode "
STARTUP_TIMEOUT = 120.0  # s for a fresh worker to import dora-bt and say it is ready


def _die_with_parent(parent_pid: int) -> None:
    """SIGKILL this process when its parent dies (Linux); exit now if it already has."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
        except OSError:
            pass
    if os.getppid() != parent_pid:
        os._exit(0)


def worker_main(conn, log_path: str, name: str, parent_pid: int) -> None:
    """A worker's life: set up, say ready, then run jobs until the pipe closes or says stop."""
    import faulthandler

    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the campaign's to handle
    log = open(log_path, "a", buffering=1)
    os.dup2(log.fileno(), 1)
    os.dup2(log.fileno(), 2)
    sys.stdout = sys.stderr = log
    faulthandler.enable(file=log, all_threads=True)
    faulthandler.register(signal.SIGUSR1, file=log, all_threads=True)
    from . import episode  # noqa: F401  (warm up: dora-bt, numpy, py_trees)
    from .. import cli, runner, world  # noqa: F401

    conn.send(("ready", os.getpid()))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        print(f"{EPISODE_MARK}{job.index} ({job.kind}) ===", flush=True)
        result = episode.execute_job(job, f"{name} pid {os.getpid()}")
        try:
            conn.send(("result", result))
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Worker:
    slot: int
    generation: int
    process: mp.Process
    conn: object
    log: Path
    ready: bool = False
    job: Job | None = None
    started: float = 0.0
    pid: int | None = None

    @property
    def name(self) -> str:
        return f"local-{self.slot}.{self.generation}"


@dataclass
class LocalPool:
    """``workers`` long-lived processes; :meth:`submit` a job to an idle one, :meth:`wait` for results."""

    workers: int
    log_dir: Path
    backend: str = "local"
    _pool: list = field(default_factory=list)
    _generations: dict = field(default_factory=dict)

    def __post_init__(self):
        self.log_dir = Path(self.log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._ctx = mp.get_context("spawn")
        for slot in range(self.workers):
            self._pool.append(self._spawn(slot))

    def _spawn(self, slot: int) -> _Worker:
        gen = self._generations.get(slot, 0)
        self._generations[slot] = gen + 1
        log = self.log_dir / f"worker-{slot}.{gen}.log"
        parent_conn, child_conn = self._ctx.Pipe()
        name = f"local-{slot}.{gen}"
        process = self._ctx.Process(target=worker_main, args=(child_conn, str(log), name, os.getpid()), daemon=True,
                                    name=f"dora-bt campaign {name}")
        process.start()
        child_conn.close()  # the worker holds the only other end: its recv sees EOF when we go
        return _Worker(slot, gen, process, parent_conn, log, started=time.monotonic())

    def idle(self) -> int:
        return sum(w.ready and w.job is None for w in self._pool)

    def busy(self) -> int:
        return sum(w.job is not None for w in self._pool)

    def submit(self, job: Job) -> None:
        worker = next(w for w in self._pool if w.ready and w.job is None)
        worker.job, worker.started = job, time.monotonic()
        worker.conn.send(job)

    def wait(self, timeout: float) -> list[dict]:
        """Results that came in within ``timeout`` s (hung and crashed episodes included)."""
        now = time.monotonic()
        deadlines = [w.started + (w.job.timeout if w.job else STARTUP_TIMEOUT) - now
                     for w in self._pool if w.job is not None or not w.ready]
        limit = max(0.0, min([timeout] + deadlines))
        waitables = [w.conn for w in self._pool] + [w.process.sentinel for w in self._pool]
        multiprocessing.connection.wait(waitables, timeout=limit)
        results = []
        for i, w in enumerate(list(self._pool)):
            message = None
            try:
                if w.conn.poll():
                    message = w.conn.recv()
            except (EOFError, OSError):
                message = None
            if message is not None and message[0] == "ready":
                w.ready, w.pid = True, message[1]
                continue
            if message is not None and message[0] == "result":
                result = message[1]
                w.job = None
                results.append(result)
                continue
            if not w.process.is_alive():
                w.process.join(timeout=1.0)
                if w.job is None and not w.ready:
                    raise DoraError(f"a campaign worker died while starting ({_how(w.process.exitcode)}); "
                                    f"its log {w.log} ends: {_tail(w.log, 600)!r}")
                if w.job is not None:
                    results.append(self._lost(w, "crashed", f"worker died ({_how(w.process.exitcode)})"))
                self._pool[i] = self._spawn(w.slot)
                continue
            if w.job is not None and time.monotonic() - w.started > w.job.timeout:
                if w.pid is not None:
                    try:
                        os.kill(w.pid, signal.SIGUSR1)  # faulthandler: its Python stacks into the log
                    except ProcessLookupError:
                        pass
                    time.sleep(0.5)
                w.process.kill()
                w.process.join(timeout=5.0)
                results.append(self._lost(w, "hung", f"no result within {w.job.timeout:g} s of wall-clock time (killed)"))
                self._pool[i] = self._spawn(w.slot)
            elif not w.ready and time.monotonic() - w.started > STARTUP_TIMEOUT:
                w.process.kill()
                raise DoraError(f"a campaign worker did not start within {STARTUP_TIMEOUT:g} s; see {w.log}")
        return results

    def _lost(self, w: _Worker, state: str, reason: str) -> dict:
        job = w.job
        w.job = None
        return {"index": job.index, "kind": job.kind, "state": state, "reason": reason, "outcome": None,
                "traceback": f"{reason}\n--- {w.log.name} ---\n{_episode_log(w.log, job.index)}", "params": None,
                "argv": list(job.argv), "start_redraws": 0, "episode_s": time.monotonic() - w.started,
                "worker": f"{w.name} pid {w.pid}", "pid": w.pid}

    def close(self) -> None:
        for w in self._pool:
            try:
                w.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        deadline = time.monotonic() + 5.0
        for w in self._pool:
            w.process.join(timeout=max(0.1, deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.kill()
                w.process.join(timeout=2.0)
            w.conn.close()
        self._pool = []


def _how(exitcode) -> str:
    if exitcode is None:
        return "still running"
    if exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit code {exitcode}"


def _tail(path: Path, n: int = LOG_TAIL) -> str:
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return ""
    return text[-n:]


def _episode_log(path: Path, index: int) -> str:
    """What the worker wrote since it started episode ``index`` (its last part)."""
    text = _tail(path, 10 * LOG_TAIL)
    mark = text.rfind(f"{EPISODE_MARK}{index} ")
    return (text[mark:] if mark >= 0 else text)[-LOG_TAIL:]
