"""The sweep's progress bar on stderr, drawn by tqdm.

On a terminal tqdm redraws one line (at most 10 times a second); elsewhere
(logs, CI) a line is printed at every further 10 % so a log stays short and
free of carriage returns. :func:`starting` prints the line shown while the
executor starts (a Dask cluster takes a few seconds before the first batch).
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm

__all__ = ["Progress", "starting"]


def starting(
    what: str, tasks: int, walkers: int, *, enabled: bool = True, stream=None, label: str = "benchmark"
) -> None:
    """One line saying that ``what`` (the executor) is starting for ``tasks`` batches of ``walkers`` runs."""
    if not enabled:
        return
    stream = sys.stderr if stream is None else stream
    stream.write(f"{label}: starting {what} for {walkers} runs in {tasks} batches …\n")
    stream.flush()


class Progress:
    """Progress of ``total`` walkers (runs) in ``tasks`` batches.

    Args:
        total: walkers to simulate.
        tasks: batches to run.
        enabled: False draws nothing.
        stream: where to draw (default ``sys.stderr``).
        label: the bar's name (``benchmark``, ``noise-study``).
    """

    def __init__(
        self, total: int, tasks: int, *, enabled: bool = True, stream=None, label: str = "benchmark"
    ):
        self.label = label
        self.total = max(int(total), 0)
        self.tasks = int(tasks)
        self.done = 0
        self.tasks_done = 0
        self.enabled = enabled
        self.stream = sys.stderr if stream is None else stream
        self._tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self._start = time.perf_counter()
        self._decile = -1
        self._bar = None
        if self._tty:
            self._bar = tqdm(
                total=self.total, desc=self.label, unit="run", file=self.stream, mininterval=0.1, leave=True,
                dynamic_ncols=True, postfix=self._postfix(),
            )  # fmt: skip

    def _postfix(self) -> str:
        return f"{self.tasks_done}/{self.tasks} batches"

    def reset(self):
        """Restart the clock and the counts."""
        self.done = self.tasks_done = 0
        self._start = time.perf_counter()
        self._decile = -1
        if self._bar is not None:
            self._bar.reset(total=self.total)

    def update(self, walkers: int):
        """One more batch of ``walkers`` is done."""
        self.done += walkers
        self.tasks_done += 1
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(self._postfix(), refresh=False)
            self._bar.update(walkers)
            if self.tasks_done >= self.tasks:
                self._bar.close()
            return
        decile = int(10 * self.done / self.total) if self.total else 10
        if decile > self._decile or self.tasks_done >= self.tasks:
            self._decile = decile
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def line(self) -> str:
        """The current progress as one line of text (tqdm's format)."""
        return tqdm.format_meter(
            self.done,
            self.total,
            time.perf_counter() - self._start,
            prefix=self.label,
            unit="run",
            ncols=100,
            ascii=True,  # a log file: no block characters
            postfix=self._postfix(),
        )

    def close(self):
        """End the line on a terminal if the sweep stopped early."""
        if self._bar is not None:
            self._bar.close()
