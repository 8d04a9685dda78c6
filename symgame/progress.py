"""Phase timing and progress lines on stderr for long work.

Every engine runs its work in named phases (``with progress.phase("build game"): ...``).
The time of each phase is recorded for the report; a phase that runs longer than a second
announces itself on stderr while it runs and says when it is done, so a user waiting on a
large grid sees what is happening. An interrupt (Ctrl-C) that arrives inside a phase
carries the innermost phase's name as ``symgame_phase``, for the CLI's one-line message.

Long iterations inside a phase (the interval iterations of `symgame.solving.interval` and
`symgame.symbolic.interval_iteration`) ask `iteration_ticker` for a `Ticker` and ask it after
every sweep whether a line is due; every `TICK_SECONDS` it prints the phase (the model), the sweep and the current
bounds at the initial state. A `Progress` without a stream (``-q``) prints nothing.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

TICK_SECONDS = 5.0
"""Seconds between two progress lines of a long iteration (`iteration_ticker`)."""

_active = threading.local()
"""Per thread, the stack of open phases with a stream: ``(progress, name)``."""


class Progress:
    """Record phase times; print a line for phases longer than ``threshold`` seconds."""

    def __init__(self, stream: TextIO | None = sys.stderr, threshold: float = 1.0) -> None:
        self.stream = stream
        self.threshold = threshold
        self.times: dict[str, float] = {}

    def note(self, message: str) -> None:
        """Print ``message`` on the progress stream (if any)."""
        if self.stream is not None:
            print(f"symgame: {message}", file=self.stream, flush=True)

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """Time the enclosed block as phase ``name`` (times of repeated names add up)."""
        announced = threading.Event()

        def announce() -> None:
            announced.set()
            self.note(f"{name} ...")

        timer = None
        if self.stream is not None and self.threshold <= 0:
            announce()  # announce every phase, synchronously
        elif self.stream is not None:
            timer = threading.Timer(self.threshold, announce)
            timer.daemon = True
            timer.start()
        start = time.perf_counter()
        stack = _phases()
        if self.stream is not None:
            stack.append((self, name))
        try:
            yield
        except KeyboardInterrupt as interrupt:
            # the innermost phase sees the interrupt first: it is the one to name
            if not hasattr(interrupt, "symgame_phase"):
                interrupt.symgame_phase = name  # type: ignore[attr-defined]
            raise
        finally:
            if self.stream is not None and stack and stack[-1] == (self, name):
                stack.pop()
            elapsed = time.perf_counter() - start
            if timer is not None:
                timer.cancel()
            self.times[name] = self.times.get(name, 0.0) + elapsed
            if announced.is_set():
                self.note(f"{name} done in {elapsed:.1f} s")


def silent() -> Progress:
    """Return a progress recorder that prints nothing."""
    return Progress(stream=None)


def _phases() -> list[tuple[Progress, str]]:
    """Return this thread's stack of open phases that print."""
    if not hasattr(_active, "stack"):
        _active.stack = []
    return _active.stack


class Ticker:
    """Progress lines of one long iteration: `due` says whether a line is wanted now (one clock read)."""

    def __init__(self, progress: Progress, name: str, every: float) -> None:
        self.progress = progress
        self.name = name
        self.every = every
        self.next = time.perf_counter() + every

    def due(self) -> bool:
        """Return whether the next line is due (then `report` is expected)."""
        return time.perf_counter() >= self.next

    def report(self, sweep: int, lower: float, upper: float) -> None:
        """Print ``<phase>: sweep N, initial state [lower, upper]`` and wait ``every`` seconds for the next."""
        self.next = time.perf_counter() + self.every
        self.progress.note(f"{self.name}: sweep {sweep:,}, initial state [{lower:.7f}, {upper:.7f}]")


def iteration_ticker(every: float | None = None) -> Ticker | None:
    """Return a `Ticker` for a long iteration in the innermost open phase, or None if nothing prints.

    The iteration calls ``ticker.due()`` after every sweep and, when it is true,
    ``ticker.report(sweep, lower, upper)`` with its bounds at the initial state: a line
    every ``every`` seconds (default `TICK_SECONDS`) on the phase's stream (quiet with ``-q``).
    """
    stack = _phases()
    if not stack:
        return None
    progress, name = stack[-1]
    return Ticker(progress, name, TICK_SECONDS if every is None else every)
