"""The results store: one SQLite file (stdlib :mod:`sqlite3`, WAL), one row per episode, inserted
and committed by the campaign's process as each episode finishes.

A row is final: ``PRIMARY KEY (idx)`` makes a second insert of one episode an error, and
``--resume`` runs only the episodes that have no row. ``meta`` holds the spec's text and digest,
so a store answers only to the campaign that made it; ``sessions`` holds each run of the
campaign (workers, backend, wall-clock time, busy time) for episodes per hour and utilisation.
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path

from ..errors import DoraError

# The outcome's figures, one column each (dora-bt run --json's keys).
FIGURES = ("door_opened", "door_angle_deg", "max_door_angle_deg", "sim_time_s", "wall_time_s", "ticks", "peak_force_n",
           "door_center_error_m", "handle_error_m", "hinge_error_m")

SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY, backend TEXT, workers INTEGER, started REAL, updated REAL,
    episodes INTEGER DEFAULT 0, busy_s REAL DEFAULT 0);
CREATE TABLE IF NOT EXISTS episodes (
    idx INTEGER PRIMARY KEY,
    seed INTEGER NOT NULL,
    params TEXT NOT NULL,            -- JSON: the values drawn for the door, look, start, noise and faults
    faults TEXT NOT NULL,            -- JSON list of --fault texts
    argv TEXT NOT NULL,              -- JSON: the dora-bt argv that ran it
    command TEXT NOT NULL,           -- the same as one shell line
    status TEXT NOT NULL,            -- SUCCESS, FAILURE, TIME_LIMIT, SKIPPED, crashed, hung
    reason TEXT,
    failed_node TEXT,
    {", ".join(f"{k} REAL" for k in FIGURES)},
    episode_s REAL,                  -- the worker's wall-clock time for the whole episode (set-up included)
    worker TEXT,
    start_redraws INTEGER DEFAULT 0, -- starts refused (inside an obstacle) before this one
    recording TEXT,                  -- .rrd path relative to the store's folder, where kept
    reproduced INTEGER,              -- the recording rerun gave the same outcome (1), not (0), not rerun (NULL)
    traceback TEXT,
    outcome TEXT,                    -- JSON: the whole outcome
    session INTEGER,
    finished REAL
);
"""


class Store:
    """The campaign's SQLite file."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.db = sqlite3.connect(self.path, timeout=30.0)
        self.db.row_factory = sqlite3.Row
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")  # a commit survives the process being killed
        self.db.executescript(SCHEMA)
        self.db.commit()
        self.session = None

    @classmethod
    def open(cls, path: Path, spec, spec_text: str, resume: bool) -> "Store":
        """Create the store of ``spec``, or (``resume``) reopen it; refuse a store of another spec,
        and an existing store without ``resume``."""
        path = Path(path)
        existed = path.exists()
        if existed and not resume:
            raise DoraError(f"{path} already holds a campaign: use --resume or another --out")
        store = cls(path)
        digest = store.meta("digest")
        if digest is None:
            with store.db:
                store.db.executemany("INSERT INTO meta VALUES (?, ?)",
                                     [("digest", spec.digest), ("spec", spec_text), ("spec_path", spec.path),
                                      ("created", str(time.time()))])
        elif digest != spec.digest:
            store.close()
            raise DoraError(f"{path} holds a campaign of another spec (or tree): --resume needs the same spec, "
                            f"seed and tree (stored {digest[:12]}, given {spec.digest[:12]}); use another --out")
        with store.db:
            store.db.execute("INSERT OR REPLACE INTO meta VALUES ('episodes', ?)", (str(spec.episodes),))
        return store

    def meta(self, key: str) -> str | None:
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return row[0] if row else None

    def begin_session(self, backend: str, workers: int) -> int:
        now = time.time()
        with self.db:
            cur = self.db.execute("INSERT INTO sessions (backend, workers, started, updated) VALUES (?, ?, ?, ?)",
                                  (backend, workers, now, now))
        self.session = cur.lastrowid
        return self.session

    def set_session_workers(self, session: int, workers: int) -> None:
        with self.db:
            self.db.execute("UPDATE sessions SET workers = ? WHERE id = ?", (workers, session))

    def finished(self) -> set[int]:
        return {r[0] for r in self.db.execute("SELECT idx FROM episodes")}

    def insert(self, episode, result: dict, recording: str | None) -> None:
        """Commit the row of a finished episode (``result``: the worker's) in one transaction."""
        outcome = result.get("outcome") or {}
        params = result.get("params") or episode.params
        state = result["state"]
        status = outcome.get("status") if state == "done" else state
        reason = outcome.get("reason") if state == "done" else result.get("reason")
        row = {
            "idx": episode.index, "seed": episode.seed, "params": json.dumps(params),
            "faults": json.dumps(params["faults"]), "argv": json.dumps(result["argv"]),
            "command": "dora-bt " + _shell(result["argv"]), "status": status, "reason": reason,
            "failed_node": outcome.get("failed_node"),
            **{k: (float(outcome[k]) if outcome.get(k) is not None else None) for k in FIGURES},
            "episode_s": result.get("episode_s"), "worker": result.get("worker"),
            "start_redraws": result.get("start_redraws", 0), "recording": recording,
            "traceback": result.get("traceback"), "outcome": json.dumps(outcome) if outcome else None,
            "session": self.session, "finished": time.time(),
        }
        keys = ", ".join(row)
        marks = ", ".join("?" for _ in row)
        with self.db:
            self.db.execute(f"INSERT INTO episodes ({keys}) VALUES ({marks})", tuple(row.values()))
            self._touch(result.get("episode_s") or 0.0, 1)

    def set_recording(self, index: int, recording: str | None, reproduced: bool, busy_s: float) -> None:
        with self.db:
            self.db.execute("UPDATE episodes SET recording = ?, reproduced = ? WHERE idx = ?",
                            (recording, int(reproduced), index))
            self._touch(busy_s, 0)

    def _touch(self, busy_s: float, episodes: int) -> None:
        if self.session is not None:
            self.db.execute("UPDATE sessions SET updated = ?, busy_s = busy_s + ?, episodes = episodes + ? WHERE id = ?",
                            (time.time(), busy_s, episodes, self.session))

    def rows(self, limit: int | None = None) -> list[dict]:
        """Every episode row (``limit``: those with an index below it), as dicts, by index."""
        return self._select("SELECT * FROM episodes" + (" WHERE idx < ?" if limit is not None else "") + " ORDER BY idx",
                            (limit,) if limit is not None else ())

    def row(self, index: int) -> dict | None:
        rows = self._select("SELECT * FROM episodes WHERE idx = ?", (index,))
        return rows[0] if rows else None

    def _select(self, sql: str, values: tuple) -> list[dict]:
        out = []
        for r in self.db.execute(sql, values):
            row = dict(r)
            for key in ("params", "faults", "argv", "outcome"):
                if row[key] is not None:
                    row[key] = json.loads(row[key])
            out.append(row)
        return out

    def sessions(self) -> list[dict]:
        return [dict(r) for r in self.db.execute("SELECT * FROM sessions ORDER BY id")]

    def close(self) -> None:
        self.db.close()


def _shell(argv) -> str:
    import shlex

    return shlex.join(argv)
