"""What a batch shows on stderr: a progress line on a terminal, a line per failure, a summary."""

from __future__ import annotations

import sys
import time

from mocapctl.batch.runner import Reporter, Summary


def _clock(seconds: float) -> str:
    s = int(seconds + 0.5)
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class StderrReporter(Reporter):
    """``batch: 120/200 done, 1 failed, 3.2 takes/s, ETA 0:25`` redrawn in place when ``bar``
    (a terminal, no --quiet); failures always, one line each."""

    def __init__(self, name: str, bar: bool, stream=None):
        self.name = name
        self.bar = bar
        self.stream = stream or sys.stderr
        self._start = time.monotonic()
        self._todo = 0
        self._base = 0
        self._last = 0.0
        self._drawn = False

    def started(self, summary: Summary, todo: int) -> None:
        self._start = time.monotonic()
        self._todo = todo
        self._base = summary.skipped

    def finished(self, job, rec, summary: Summary) -> None:
        if rec["status"] == "failed":
            self.say(f"failed: {job.input}: {rec['error']}")
        self.tick(summary, force=True)

    def tick(self, summary: Summary, force: bool = False) -> None:
        if not self.bar or self._todo == 0:
            return
        now = time.monotonic()
        if now - self._last < 0.2 and not force:
            return
        self._last = now
        ran = summary.done + summary.failed
        elapsed = now - self._start
        rate = ran / elapsed if elapsed > 0 else 0.0
        text = f"batch {self.name}: {ran}/{self._todo} run, {summary.failed} failed"
        if ran:
            text += f", {rate:.1f} takes/s, ETA {_clock((self._todo - ran) / rate)}" if rate else ""
        self.stream.write("\r\x1b[K" + text)
        self.stream.flush()
        self._drawn = True

    def say(self, text: str) -> None:
        if self._drawn:
            self.stream.write("\r\x1b[K")
            self._drawn = False
        self.stream.write(f"mocapctl batch: {text}\n")
        self.stream.flush()

    def close(self) -> None:
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False


def summary_line(s: Summary) -> str:
    parts = [f"{s.done} done", f"{s.skipped} skipped", f"{s.failed} failed"]
    if s.held:
        parts.append(f"{s.held} failed before, not retried (--retry-failed)")
    if s.kept:
        parts.append(f"{s.kept} not replaced (they exist, not made by this command line: --force)")
    head = "interrupted: " if s.interrupted else ""
    return f"{head}{s.total} takes: {', '.join(parts)} in {s.seconds:.1f} s; manifest {s.manifest}"
