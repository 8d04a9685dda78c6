"""Phase timing and progress lines on stderr for long work.

Every engine runs its work in named phases (``with progress.phase("build game"): ...``).
The time of each phase is recorded for the report; a phase that runs longer than a second
announces itself on stderr while it runs and says when it is done, so a user waiting on a
large grid sees what is happening. An interrupt (Ctrl-C) that arrives inside a phase
carries the innermost phase's name as ``symgame_phase``, for the CLI's one-line message.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO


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
        try:
            yield
        except KeyboardInterrupt as interrupt:
            # the innermost phase sees the interrupt first: it is the one to name
            if not hasattr(interrupt, "symgame_phase"):
                interrupt.symgame_phase = name  # type: ignore[attr-defined]
            raise
        finally:
            elapsed = time.perf_counter() - start
            if timer is not None:
                timer.cancel()
            self.times[name] = self.times.get(name, 0.0) + elapsed
            if announced.is_set():
                self.note(f"{name} done in {elapsed:.1f} s")


def silent() -> Progress:
    """Return a progress recorder that prints nothing."""
    return Progress(stream=None)
