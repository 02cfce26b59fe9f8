"""``dora-bt campaign SPEC.toml``: check the spec and every episode, then run the episodes on a
backend (local processes or Ray), commit each row as it finishes, keep the recordings the spec
asks for, and write the report.

Recordings: the first ``recordings.successes`` episodes are run with a recording (as long as
fewer successes than that have one); an episode that ends other than SUCCESS without one is run
again with ``--record`` once it has finished (``recordings.failed``). That costs one more
mission per failure instead of the recorder's share on every episode, and checks on the way that
the failure reproduces from its command line (the row's ``reproduced``).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from ..errors import DoraError
from .episode import Job
from .report import SUCCESS, summarize, write_report
from .spec import draw_all, load_spec
from .store import Store

# The outcome's keys that must agree for two runs of one episode to count as the same.
COMPARED = ("status", "reason", "failed_node", "door_opened", "door_angle_deg", "max_door_angle_deg", "sim_time_s",
            "ticks", "peak_force_n", "door_center_error_m", "handle_error_m", "hinge_error_m")


def same_outcome(a: dict, b: dict) -> bool:
    return all(a.get(k) == b.get(k) for k in COMPARED)


@dataclass
class Campaign:
    """One run of a campaign: the spec, where it writes, and the backend it runs on."""

    spec_path: str
    out: Path | None = None
    workers: int | None = None
    ray: str | None = None
    resume: bool = False
    episodes: int | None = None
    seed: int | None = None
    progress: bool = True

    def run(self) -> dict:
        spec = load_spec(self.spec_path, episodes=self.episodes, seed=self.seed)
        episodes = draw_all(spec)  # every episode checked before anything starts
        out = Path(self.out) if self.out is not None else Path("campaign-out") / Path(self.spec_path).stem
        out.mkdir(parents=True, exist_ok=True)
        store = Store.open(out / "results.sqlite", spec, Path(self.spec_path).read_text(), self.resume)
        try:
            return self._run(spec, episodes, out, store)
        finally:
            store.close()

    def _run(self, spec, episodes, out: Path, store: Store) -> dict:
        recordings = out / "recordings"
        recordings.mkdir(exist_ok=True)
        for part in recordings.glob("*.part"):  # a recording cut short by a killed campaign
            part.unlink()
        done = store.finished()
        todo = deque(e for e in episodes if e.index not in done)
        by_index = {e.index: e for e in episodes}
        rows = store.rows(spec.episodes)
        reruns = deque()
        if spec.record_failed:
            for r in rows:
                if r["status"] not in (SUCCESS, "crashed", "hung") and r["recording"] is None and r["reproduced"] is None:
                    reruns.append(self._rerun_job(spec, r["idx"], r["argv"], recordings))
        kept = sum(r["status"] == SUCCESS and r["recording"] is not None for r in rows)
        backend_name = "ray" if self.ray else "local"
        workers = self.workers or (None if self.ray and self.ray != "auto" else os.cpu_count() or 1)
        jobs = len(todo) + len(reruns)
        if jobs:
            if not self.ray:
                workers = min(workers, jobs)  # no more processes than jobs
            session = store.begin_session(backend_name, workers or 0)  # the clock starts before the workers do
            backend = self._backend(workers, out)
            workers = backend.workers
            store.set_session_workers(session, workers)
            try:
                self._loop(spec, store, backend, todo, reruns, by_index, recordings, out, kept, len(done))
            except KeyboardInterrupt:
                self._report(out, spec, store, backend_name, workers)
                raise
            finally:
                backend.close()
        return self._report(out, spec, store, backend_name, workers)

    def _backend(self, workers: int, out: Path):
        if self.ray:
            from .ray_backend import RayPool

            return RayPool(workers, self.ray)
        from .workers import LocalPool

        return LocalPool(workers, out / "workers")

    @staticmethod
    def _rerun_job(spec, index: int, argv, recordings: Path) -> Job:
        return Job(index, "recording", tuple(argv), None, str((recordings / f"episode-{index:06d}.rrd").resolve()),
                   spec.episode_timeout)

    def _loop(self, spec, store, backend, todo, reruns, by_index, recordings: Path, out: Path, kept: int,
              done: int) -> None:
        from .progress import ProgressBar

        rows = store.rows(spec.episodes)
        bar = ProgressBar(spec.episodes, done=len(rows), succeeded=sum(r["status"] == SUCCESS for r in rows),
                          stream=sys.stderr if self.progress else _Silent())
        recording_in_flight = 0
        in_flight: dict[tuple[str, int], Job] = {}
        while todo or reruns or in_flight:
            while backend.idle() and (todo or reruns):
                if reruns:
                    job = reruns.popleft()
                else:
                    episode = todo.popleft()
                    record = None
                    if kept + recording_in_flight < spec.record_successes:
                        record = str((recordings / f"episode-{episode.index:06d}.rrd").resolve())
                        recording_in_flight += 1
                    job = Job(episode.index, "episode", episode.argv, spec, record, spec.episode_timeout)
                backend.submit(job)
                in_flight[(job.kind, job.index)] = job
            for result in backend.wait(0.5):
                job = in_flight.pop((result["kind"], result["index"]))
                if job.kind == "recording":
                    self._recorded(store, job, result, out)
                    continue
                status = (result.get("outcome") or {}).get("status") if result["state"] == "done" else result["state"]
                recording = None
                if job.record is not None:
                    recording_in_flight -= 1
                    path = Path(job.record)
                    keep = result["state"] == "done" and (status == SUCCESS or spec.record_failed)
                    if keep and path.is_file():
                        recording = str(path.relative_to(out.resolve()))
                        kept += status == SUCCESS
                    else:
                        path.unlink(missing_ok=True)
                        path.with_name(path.name + ".part").unlink(missing_ok=True)
                store.insert(by_index[job.index], result, recording)
                if (result["state"] == "done" and status != SUCCESS and recording is None and spec.record_failed):
                    reruns.append(self._rerun_job(spec, job.index, result["argv"], recordings))
                bar.update(status == SUCCESS, running=backend.busy())
            bar.draw(running=backend.busy())
        bar.close()

    @staticmethod
    def _recorded(store: Store, job: Job, result: dict, out: Path) -> None:
        """A recording rerun finished: keep its file, and say whether it ended as the row did."""
        path = Path(job.record)
        row = store.row(job.index)
        reproduced = result["state"] == "done" and same_outcome(result["outcome"], row["outcome"] or {})
        recording = str(path.relative_to(out.resolve())) if result["state"] == "done" and path.is_file() else None
        if recording is None:
            path.with_name(path.name + ".part").unlink(missing_ok=True)
        store.set_recording(job.index, recording, reproduced, result.get("episode_s") or 0.0)

    def _report(self, out: Path, spec, store: Store, backend: str, workers: int) -> dict:
        rows = store.rows(spec.episodes)
        sessions = store.sessions()
        report = (out / "report.html").resolve()
        summary = summarize(rows, spec, sessions, backend, workers, store.path.resolve(), report)
        write_report(out, rows, spec, summary, sessions)
        return summary


def _interrupt(signum, frame):
    raise KeyboardInterrupt


class _Silent:
    def isatty(self) -> bool:
        return False


def run_cli(args) -> int:
    """``dora-bt campaign``: run, then print the summary (``--json``: one object)."""
    if args.ray is not None and not args.ray.strip():
        raise DoraError("--ray takes auto or a cluster ADDRESS (host:port)")
    t0 = time.monotonic()
    signal.signal(signal.SIGTERM, _interrupt)  # a scheduler's stop: like Ctrl-C, the report is written
    summary = Campaign(args.spec, out=args.out, workers=args.workers, ray=args.ray, resume=args.resume,
                       episodes=args.episodes, seed=args.seed, progress=not args.json).run()
    if args.json:
        print(json.dumps(summary))
    else:
        s = summary
        low, high = s["wilson_low"], s["wilson_high"]
        print(f"{s['succeeded']}/{s['finished']} SUCCESS"
              + (f" ({100 * s['success_rate']:.1f} %, 95 % Wilson {100 * low:.1f}-{100 * high:.1f} %)" if s["finished"] else "")
              + f"; {s['crashed']} crashed, {s['hung']} hung; {s['finished']}/{s['episodes']} finished")
        for name, entry in s["by_fault"].items():
            if name != "none" or len(s["by_fault"]) > 1:
                print(f"  {name:16s} {entry['succeeded']}/{entry['episodes']} SUCCESS")
        eph = s["episodes_per_hour"]
        util = s["utilisation"]
        print(f"{eph:.0f} episodes/hour on {s['workers']} {s['backend']} worker(s), utilisation {100 * util:.0f} %"
              if eph and util else f"{s['workers']} {s['backend']} worker(s)")
        print(f"results: {s['results']}\nreport:  {s['report']}  ({time.monotonic() - t0:.0f} s)")
    return 1 if summary["crashed"] or summary["hung"] else 0
