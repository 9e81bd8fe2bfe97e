"""A run's progress on a terminal: simulated time, wall time and the estimated time left, on
one line rewritten in place (at most twice a second). Quiet when the stream is not a terminal
(CI logs, sweeps' worker processes, pipes), so that only interactive runs show it."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class TerminalProgress:
    """Callable ``(t, t_start, t_end)`` after each communication step (s of simulated time).

    The estimate of the time left assumes the rest of the run proceeds at the mean rate so far
    (wall s per simulated s); contact phases make it optimistic before they start.
    """

    def __init__(self, stream: TextIO, label: str = "", interval: float = 0.5) -> None:
        self.stream = stream
        self.label = f"{label}: " if label else ""
        self.interval = interval
        self.started = time.perf_counter()
        self.shown = -float("inf")
        self.width = 0

    @classmethod
    def for_terminal(cls, label: str = "", stream: TextIO | None = None) -> TerminalProgress | None:
        """A progress line on ``stream`` (default stderr) if it is a terminal, else None."""
        stream = sys.stderr if stream is None else stream
        return cls(stream, label) if stream.isatty() else None

    def line(self, t: float, t_start: float, t_end: float, wall: float) -> str:
        """The progress line at simulated time ``t`` after ``wall`` s."""
        done = (t - t_start) / (t_end - t_start) if t_end > t_start else 1.0
        left = wall * (1.0 - done) / done if done > 0 else float("nan")
        eta = f"about {left:.0f} s left" if done > 0 and left == left else "time left unknown"
        return f"{self.label}t = {t:.2f} of {t_end:g} s ({100 * done:.0f} %), wall {wall:.0f} s, {eta}"

    def __call__(self, t: float, t_start: float, t_end: float) -> None:
        now = time.perf_counter()
        if now - self.shown < self.interval and t < t_end:
            return
        self.shown = now
        text = self.line(t, t_start, t_end, now - self.started)
        self.stream.write("\r" + text.ljust(self.width))
        self.width = len(text)
        if t >= t_end:
            self.stream.write("\n")
            self.width = 0
        self.stream.flush()

    def close(self) -> None:
        """End the line if a run stopped before its end left it open (else nothing)."""
        if self.width:
            self.stream.write("\n")
            self.stream.flush()
            self.width = 0
