"""Progress a log can show: a bar on a terminal, and otherwise a line every few percent.

A run in cron, CI or `nohup` writes to a file; a tqdm bar there is one ever-growing line
of carriage returns, and prints buffered by a pipe arrive minutes late. So: on a terminal,
a bar; elsewhere, a flushed line per `every_percent` of the phase, with the rate, the time
left and (for evaluation) each task's count.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TextIO, TypeVar

T = TypeVar("T")


def say(message: str) -> None:
    """A line on stdout, flushed at once (a log file sees it when it happens)."""
    print(message, flush=True)


def duration(seconds: float) -> str:
    """A time for a progress line: seconds, minutes or hours."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class Progress:
    """Counts one phase's units (episodes, jobs). `detail` returns a short text for the
    line (e.g. each task's count); `bar` allows a tqdm bar when `stream` is a terminal."""

    def __init__(self, label: str, total: int, initial: int = 0, unit: str = "ep",
                 bar: bool = True, stream: TextIO | None = None, every_percent: float = 5.0,
                 echo: Callable[[str], None] = say,
                 detail: Callable[[], str] | None = None) -> None:
        self.label, self.total, self.done, self.unit = label, total, initial, unit
        self.echo, self.detail = echo, detail
        self.every = max(1, int(total * every_percent / 100))
        self._next = initial + self.every
        self._t0, self._start = time.perf_counter(), initial
        stream = stream or sys.stderr
        self._bar = None
        if bar and total > 0 and getattr(stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, unit=unit, desc=label,
                             dynamic_ncols=True, file=stream)
        elif total > 0:
            self.echo(f"{label}: {total - initial} {unit} to run"
                      + (f" ({initial} of {total} already done)" if initial else ""))

    def update(self, n: int = 1) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
        elif self.done >= self._next or self.done == self.total:
            self._next = self.done + self.every
            self.echo(self.line())

    def line(self) -> str:
        elapsed = time.perf_counter() - self._t0
        ran = self.done - self._start
        rate = ran / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        pct = 100.0 * self.done / self.total if self.total else 100.0
        text = (f"{self.label}: {self.done}/{self.total} {self.unit} ({pct:.0f}%), "
                f"{duration(elapsed)} elapsed")
        if self.done < self.total and rate > 0:
            text += f", about {duration(left)} left"
        if self.detail is not None:
            text += f"; {self.detail()}"
        return text

    def write(self, message: str) -> None:
        """A message that does not break the bar."""
        if self._bar is not None:
            self._bar.write(message)
        else:
            self.echo(message)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def tracked(items: Iterable[T], label: str, total: int, unit: str, bar: bool = True,
            echo: Callable[[str], None] = say) -> Iterator[T]:
    """`items` passed through, counted by a Progress."""
    progress = Progress(label, total, unit=unit, bar=bar, echo=echo)
    try:
        for item in items:
            progress.update(1)
            yield item
    finally:
        progress.close()


def job_label(jobs: list[Any]) -> str:
    """What a list of jobs is, for its progress line (a Job's `label`, else its class)."""
    kinds = sorted({getattr(j, "label", type(j).__name__) for j in jobs})
    return ", ".join(kinds) or "jobs"
