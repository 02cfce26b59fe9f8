"""A one-line progress bar on a terminal: done/total, the running success rate, episodes per
hour and the time left."""

from __future__ import annotations

import shutil
import sys
import time


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    if seconds >= 60:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds}s"


class ProgressBar:
    """Redrawn in place on ``stream`` (stderr) when it is a terminal; silent otherwise."""

    def __init__(self, total: int, done: int = 0, succeeded: int = 0, stream=sys.stderr):
        self.total, self.done, self.succeeded = total, done, succeeded
        self.stream = stream
        self.enabled = stream.isatty()
        self.t0 = time.monotonic()
        self.new = 0  # episodes finished in this session (the rate counts these)
        self._last = 0.0

    def update(self, succeeded: bool, running: int = 0, force: bool = False) -> None:
        self.done += 1
        self.new += 1
        self.succeeded += int(succeeded)
        self.draw(running, force)

    def line(self, running: int = 0) -> str:
        elapsed = max(time.monotonic() - self.t0, 1e-6)
        rate = self.new / elapsed * 3600.0
        left = self.total - self.done
        eta = _duration(left / (self.new / elapsed)) if self.new else "?"
        width = 24
        filled = int(width * self.done / max(self.total, 1))
        success = f"{100.0 * self.succeeded / self.done:5.1f}%" if self.done else "  -  "
        return (f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total}  success {success}  "
                f"{rate:6.0f} ep/h  {running} running  ETA {eta}")

    def draw(self, running: int = 0, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self._last < 0.2:
            return
        self._last = now
        columns = shutil.get_terminal_size((100, 20)).columns
        self.stream.write("\r" + self.line(running)[: columns - 1].ljust(columns - 1))
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
