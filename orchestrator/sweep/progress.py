"""Progress of a sweep: a bar with the rate and the time left on a terminal, one line
per tenth of the runs otherwise (a log file, CI)."""
from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress", "format_duration"]


def format_duration(s: float) -> str:
    if s != s or s == float("inf"):
        return "--:--"
    s = int(round(s))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m:02d}:{sec:02d}"


class Progress:
    """Counts finished runs; ``total`` are this invocation's runs (resumed ones not)."""

    BAR = 24
    REDRAW_S = 0.2

    def __init__(self, total: int, stream: TextIO | None = None, tty: bool | None = None,
                 label: str = "sweep"):
        self.total = total
        self.stream = stream or sys.stdout
        self.tty = self.stream.isatty() if tty is None else tty
        self.label = label
        self.done = 0
        self.failed = 0
        self.t0 = time.monotonic()
        self._last_draw = 0.0
        self._next_tenth = 1
        self._drawn = False

    def rate(self) -> float:
        dt = time.monotonic() - self.t0
        return self.done / dt if dt > 0 else 0.0

    def eta(self) -> float:
        r = self.rate()
        return (self.total - self.done) / r if r > 0 else float("inf")

    def _text(self) -> str:
        pct = 100.0 * self.done / self.total if self.total else 100.0
        fail = f", {self.failed} not passed" if self.failed else ""
        return (f"{self.done}/{self.total} runs ({pct:.0f}%){fail}, {self.rate():.2f} runs/s, "
                f"{format_duration(time.monotonic() - self.t0)} elapsed, "
                f"ETA {format_duration(self.eta())}")

    def update(self, passed: bool = True) -> None:
        self.done += 1
        if not passed:
            self.failed += 1
        if self.tty:
            now = time.monotonic()
            if now - self._last_draw >= self.REDRAW_S or self.done == self.total:
                self._draw()
                self._last_draw = now
        else:
            crossed = False
            while self.total and self._next_tenth <= 10 and self.done * 10 >= self._next_tenth * self.total:
                self._next_tenth += 1
                crossed = True
            if crossed:
                print(f"{self.label}: {self._text()}", file=self.stream, flush=True)

    def _draw(self) -> None:
        filled = int(self.BAR * self.done / self.total) if self.total else self.BAR
        bar = "#" * filled + "-" * (self.BAR - filled)
        self.stream.write(f"\r\x1b[K{self.label} [{bar}] {self._text()}")
        self.stream.flush()
        self._drawn = True

    def note(self, message: str) -> None:
        """A message on a line of its own (the bar is drawn again below it)."""
        if self.tty and self._drawn:
            self.stream.write("\r\x1b[K")
        print(message, file=self.stream, flush=True)
        if self.tty and self._drawn:
            self._draw()

    def close(self) -> None:
        if self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
