"""Progress lines during long interval iterations (symgame/progress.py, symgame/solving/interval.py).

A long iteration inside a phase prints, every `TICK_SECONDS`, the phase (the model), the
sweep and its bounds at the initial state; without a stream (``-q``) nothing is printed.
"""

from __future__ import annotations

import io

from test_verified_guess import stale_reply_game

import symgame.progress as progress_module
from symgame.progress import Progress, iteration_ticker
from symgame.solving import solve_game


def test_a_long_game_iteration_prints_sweep_and_bounds(monkeypatch) -> None:
    monkeypatch.setattr(progress_module, "TICK_SECONDS", 0.0)
    stream = io.StringIO()
    progress = Progress(stream=stream, threshold=100.0)
    with progress.phase("solve game"):
        solve_game(stale_reply_game(), precision=1e-3, method="gauss-seidel", at_initial=True, max_iterations=2_000)
    lines = [line for line in stream.getvalue().splitlines() if "sweep" in line]
    assert lines and lines[0].startswith("symgame: solve game: sweep 1, initial state [")
    lower, upper = (float(v) for v in lines[-1].split("[")[1].rstrip("]").split(", "))
    assert 0.0 <= lower <= 0.55 <= upper <= 1.0
    assert iteration_ticker() is None  # the phase is closed


def test_quiet_progress_prints_no_iteration_lines(monkeypatch) -> None:
    monkeypatch.setattr(progress_module, "TICK_SECONDS", 0.0)
    progress = Progress(stream=None)
    with progress.phase("solve game"):
        assert iteration_ticker() is None
