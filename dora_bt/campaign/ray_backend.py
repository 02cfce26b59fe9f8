"""The Ray backend (``pip install -e '.[cluster]'``): the same jobs on Ray actors, one long-lived
actor per worker, so that each imports dora-bt once.

``--ray auto`` starts a local Ray instance with ``workers`` CPUs; ``--ray ADDRESS`` joins a
running cluster (``ray start --head`` on one machine, ``ray start --address ...`` on the others;
every node needs dora-bt installed and the tree at the same path; recordings are written on the
node that runs the episode, at the path the campaign's --out gives). A hung episode's actor is
killed and replaced (``hung``); an actor that dies is replaced (``crashed``, with Ray's account of
the death). The episode itself runs exactly as in the local pool
(:func:`dora_bt.campaign.episode.execute_job`), so the same seeds give the same results.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass, field

from ..errors import DoraError
from .episode import Job


class EpisodeActor:
    """One Ray worker process that runs jobs one at a time."""

    def __init__(self, name: str):
        import faulthandler
        import sys

        faulthandler.enable(file=sys.stderr, all_threads=True)  # a segfault's stacks into Ray's worker log
        from . import episode  # noqa: F401  (warm up)
        from .. import cli, runner, world  # noqa: F401

        self.name = name

    def where(self) -> str:
        import ray

        return f"{self.name} pid {os.getpid()} on {ray.util.get_node_ip_address()}"

    def run(self, job: Job) -> dict:
        from .episode import execute_job

        return execute_job(job, self.where())


@dataclass
class RayPool:
    """``workers`` actors on a Ray cluster (``address``: "auto" starts a local instance)."""

    workers: int | None  # None: one per CPU of the cluster
    address: str
    backend: str = "ray"
    _actors: list = field(default_factory=list)
    _count: int = 0

    def __post_init__(self):
        try:
            import ray
        except ImportError:
            raise DoraError("--ray needs Ray: pip install -e '.[cluster]'") from None
        self._ray = ray
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        kwargs = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING,
                      ignore_reinit_error=True)
        try:
            if self.address == "auto":  # start a local instance (ray.init(address="auto") would join one)
                ray.init(num_cpus=self.workers, **kwargs)
            else:
                ray.init(address=self.address, **kwargs)
        except Exception as exc:  # Ray raises ConnectionError, RuntimeError, ValueError, ...
            raise DoraError(f"--ray {self.address}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
        if self.workers is None:  # a cluster: one actor per CPU it has
            self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._remote = ray.remote(num_cpus=1, max_restarts=0, max_concurrency=1)(EpisodeActor)
        self._actors = [self._spawn() for _ in range(self.workers)]

    def _spawn(self) -> dict:
        self._count += 1
        name = f"ray-{self._count - 1}"
        return {"name": name, "actor": self._remote.remote(name), "ref": None, "job": None, "started": 0.0}

    def idle(self) -> int:
        return sum(a["job"] is None for a in self._actors)

    def busy(self) -> int:
        return sum(a["job"] is not None for a in self._actors)

    def submit(self, job: Job) -> None:
        slot = next(a for a in self._actors if a["job"] is None)
        slot.update(job=job, ref=slot["actor"].run.remote(job), started=time.monotonic())

    def wait(self, timeout: float) -> list[dict]:
        ray = self._ray
        busy = [a for a in self._actors if a["job"] is not None]
        if not busy:
            time.sleep(min(timeout, 0.05))
            return []
        now = time.monotonic()
        limit = max(0.0, min([timeout] + [a["started"] + a["job"].timeout - now for a in busy]))
        done, _ = ray.wait([a["ref"] for a in busy], num_returns=1, timeout=limit)
        done = set(done)
        results = []
        for i, a in enumerate(self._actors):
            if a["job"] is None:
                continue
            if a["ref"] in done or ray.wait([a["ref"]], timeout=0)[0]:
                try:
                    results.append(ray.get(a["ref"]))
                    a.update(job=None, ref=None)
                except ray.exceptions.RayError as exc:  # the actor died (a segfault, os._exit, OOM)
                    results.append(self._lost(a, "crashed", f"Ray worker died: {type(exc).__name__}", str(exc)))
                    self._actors[i] = self._spawn()
            elif time.monotonic() - a["started"] > a["job"].timeout:
                ray.kill(a["actor"], no_restart=True)
                results.append(self._lost(a, "hung", f"no result within {a['job'].timeout:g} s of wall-clock time (killed)", ""))
                self._actors[i] = self._spawn()
        return results

    def _lost(self, a: dict, state: str, reason: str, detail: str) -> dict:
        job = a["job"]
        return {"index": job.index, "kind": job.kind, "state": state, "reason": reason, "outcome": None,
                "traceback": f"{reason}\n{detail}".strip(), "params": None, "argv": list(job.argv), "start_redraws": 0,
                "episode_s": time.monotonic() - a["started"], "worker": a["name"], "pid": None}

    def close(self) -> None:
        for a in self._actors:
            try:
                self._ray.kill(a["actor"], no_restart=True)
            except Exception:
                pass
        self._actors = []
        self._ray.shutdown()
