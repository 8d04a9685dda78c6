"""The compiled sweep kernels (symgame/solving/kernels.py) against the numpy kernel.

* ``numba`` (the default) gives the numpy kernel's values, upper bounds, strategies and sweep
  counts bit for bit, on random games and on a grid game;
* ``numba-inplace`` (true Gauss-Seidel) keeps every lower iterate below and every upper
  iterate above the exact values (the certified intervals contain them);
* the kernel is chosen by ``SYMGAME_KERNEL`` (default ``auto``: compiled from
  `COMPILED_MIN_STATES` states on); an unknown name is an error.

numba is the optional ``fast`` extra (also in the ``test`` extra); without it these tests skip.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_certified import exact_game_values, inside
from test_solving_games import random_game

from lang import load_file
from symgame.explicit.engine import ExplicitEngine
from symgame.model import Refinement
from symgame.progress import Progress
from symgame.results import SolveOptions
from symgame.solving import solve_game
from symgame.solving.kernels import COMPILED_MIN_STATES, KERNEL_ENV, kernel_name

pytest.importorskip("numba")


def _solve(game, kernel: str, monkeypatch: pytest.MonkeyPatch, **options):
    monkeypatch.setenv(KERNEL_ENV, kernel)
    assert kernel_name(game.n_states) == kernel
    return solve_game(game, method="gauss-seidel", **options)


@pytest.mark.parametrize("seed", range(25))
def test_numba_kernel_equals_the_numpy_kernel_bit_for_bit(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    game = random_game(np.random.default_rng(seed))
    a = _solve(game, "numpy", monkeypatch, precision=1e-9)
    b = _solve(game, "numba", monkeypatch, precision=1e-9)
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.upper, b.upper)
    np.testing.assert_array_equal(a.player1_strategy, b.player1_strategy)
    np.testing.assert_array_equal(a.player2_strategy, b.player2_strategy)
    assert (a.iterations, a.upper_iterations, a.replies) == (b.iterations, b.upper_iterations, b.replies)


@pytest.mark.parametrize("seed", range(25))
def test_inplace_gauss_seidel_intervals_contain_the_exact_values(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    game = random_game(np.random.default_rng(100 + seed), max_states=8, max_pairs=64)
    exact = exact_game_values(game)
    for precision in (1e-3, 1e-9):
        sol = _solve(game, "numba-inplace", monkeypatch, precision=precision)
        for s in range(game.n_states):
            assert inside(exact[s], float(sol.values[s]), float(sol.upper[s])), (s, precision)


def test_the_grid_game_is_solved_alike_by_both_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = load_file("examples/sc1_grid.sg", {"W": 8, "H": 8})
    options = SolveOptions(refinement=Refinement.ONE_STEP, lift=False, mdp=False, naive=False, precision=1e-6)
    runs = {}
    for kernel in ("numpy", "numba", "numba-inplace"):
        monkeypatch.setenv(KERNEL_ENV, kernel)
        runs[kernel] = ExplicitEngine().solve(scenario, options, Progress(stream=None)).game
    assert runs["numpy"].lower == runs["numba"].lower and runs["numpy"].upper == runs["numba"].upper
    # in-place Gauss-Seidel: other iterates, both intervals certified, so they overlap
    assert runs["numba-inplace"].lower <= runs["numpy"].upper and runs["numpy"].lower <= runs["numba-inplace"].upper


def test_the_kernel_comes_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(KERNEL_ENV, raising=False)
    # the default, auto: compiled only for large systems (numba's import costs more than it saves on small ones)
    assert kernel_name() == kernel_name(COMPILED_MIN_STATES) == "numba"
    assert kernel_name(COMPILED_MIN_STATES - 1) == "numpy"
    monkeypatch.setenv(KERNEL_ENV, "auto")
    assert kernel_name() == kernel_name(COMPILED_MIN_STATES) == "numba"
    assert kernel_name(COMPILED_MIN_STATES - 1) == "numpy"
    monkeypatch.setenv(KERNEL_ENV, "numba")
    assert kernel_name(10) == "numba"
    monkeypatch.setenv(KERNEL_ENV, "fortran")
    with pytest.raises(ValueError, match="numba, numba-inplace, numpy"):
        kernel_name()
