"""A small progress bar for the sweep, on stderr.

On a terminal it redraws one line (at most 10 times a second); elsewhere
(logs, CI) it prints a line at every further 10 % so a log stays short.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60:02d}:{seconds % 60:02d}"


class Progress:
    """Progress of ``total`` walkers in ``tasks`` batches.

    Args:
        total: walkers to simulate.
        tasks: batches to run.
        enabled: False draws nothing.
        stream: where to draw (default ``sys.stderr``).
    """

    def __init__(self, total: int, tasks: int, *, enabled: bool = True, stream=None):
        self.total = max(int(total), 0)
        self.tasks = int(tasks)
        self.done = 0
        self.tasks_done = 0
        self.enabled = enabled
        self.stream = sys.stderr if stream is None else stream
        self._tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self._start = time.perf_counter()
        self._drawn = 0.0
        self._decile = -1

    def reset(self):
        """Restart the clock and the counts."""
        self.done = self.tasks_done = 0
        self._start = time.perf_counter()
        self._decile = -1

    def update(self, walkers: int):
        """One more batch of ``walkers`` is done."""
        self.done += walkers
        self.tasks_done += 1
        self._draw(final=self.tasks_done >= self.tasks)

    def line(self) -> str:
        """The current progress as one line of text."""
        fraction = self.done / self.total if self.total else 1.0
        width = 24
        filled = int(round(fraction * width))
        elapsed = time.perf_counter() - self._start
        eta = elapsed * (1 - fraction) / fraction if fraction > 0 else float("nan")
        eta_text = _clock(eta) if eta == eta else "--:--"
        return (
            f"benchmark {fraction:4.0%} |{'#' * filled}{'.' * (width - filled)}| "
            f"{self.tasks_done}/{self.tasks} batches, {self.done}/{self.total} runs, "
            f"{_clock(elapsed)} elapsed, ETA {eta_text}"
        )

    def _draw(self, final=False):
        if not self.enabled:
            return
        now = time.perf_counter()
        if self._tty:
            if final or now - self._drawn >= 0.1:
                self.stream.write("\r" + self.line() + ("\n" if final else ""))
                self.stream.flush()
                self._drawn = now
            return
        decile = int(10 * self.done / self.total) if self.total else 10
        if decile > self._decile or final:
            self._decile = decile
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def close(self):
        """End the line on a terminal if the sweep stopped early."""
        if self._tty and self.tasks_done < self.tasks:
            self.stream.write("\n")
            self.stream.flush()
