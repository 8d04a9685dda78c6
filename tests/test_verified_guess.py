"""Verified guesses of interval iteration (symgame/solving/interval.py, docs/certified.md).

When the upper iterate from 1 is far slower than the lower one, `interval_iteration` tries
``lower + delta`` and keeps it only once a sweep proves it a pre-fixpoint.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_certified import exact_game_values, inside
from test_solving_games import make_game

from symgame.solving import interval, solve_game
from symgame.solving.bellman import BellmanSystem
from symgame.solving.interval import verified_guess
from symgame.solving.qualitative import ChoiceGraph, almost_sure_attractor, positive_attractor

GOAL, BAD = 1, 2


def slow_upper_mdp(stay: float = 0.999):
    """State 0: a fair coin between goal and bad (value 1/2), or a loop that keeps ``stay``
    and else fails. The value is 1/2; the upper iterate from 1 prefers the loop and decays
    like ``stay ** k``, the lower iterate settles in one sweep."""
    return make_game([1, 1, 1], [[{GOAL: 0.5, BAD: 0.5}, {0: stay, BAD: 1 - stay}], [{GOAL: 1.0}], [{BAD: 1.0}]],
                     goal=[GOAL], bad=[BAD])


def system_of(game):
    graph = ChoiceGraph.of(game)
    positive = positive_attractor(game, graph)
    almost = almost_sure_attractor(game, graph, positive.states)
    states = np.flatnonzero(positive.states & ~almost.states)
    return BellmanSystem.build(game, states, almost.states, graph)


def test_slow_upper_iterate_is_replaced_by_a_verified_guess():
    sol = solve_game(slow_upper_mdp(), precision=1e-6, method="gauss-seidel", at_initial=True)
    lo, hi = sol.interval(0)
    assert sol.converged
    assert lo <= 0.5 <= hi and hi - lo <= 1e-6
    # from 1 the upper iterate needs log(2) / -log(0.999) = 693 sweeps to come near 1/2
    assert sol.iterations < 300
    assert "interval iteration" in sol.stopping_rule


def test_verified_guess_is_sound_and_refuses_a_guess_below_the_value():
    system = system_of(slow_upper_mdp())
    bound = verified_guess(system, None, None, np.array([0.5]), 1e-7)
    assert bound is not None and 0.5 <= bound[0] <= 0.5 + 1e-7
    # a guess below the value is no pre-fixpoint: the first sweep raises it ...
    assert verified_guess(system, None, None, np.array([0.4]), 1e-7, sweeps=1) is None
    # ... and a later one proves the raised vector, which is sound again
    later = verified_guess(system, None, None, np.array([0.4]), 1e-7)
    assert later is not None and later[0] >= 0.5


def stale_reply_game():
    """A game whose Player-2 reply, read off the early lower iterate, is wrong for thousands of sweeps.

    State 0 (Player 1): go to 1, or a loop that keeps 0.99999 (the upper iterate from 1 is
    slow). State 1 (Player 2): to state 2, or a coin giving goal with 0.55. State 2 (Player 1)
    reaches goal with 0.6 in the end, but its lower iterate creeps (0.999 per sweep), so the
    first reply picks state 2 (value 0.6); the optimal reply is the coin (0.55), the game value
    0.55. No guess near 0.55 is a pre-fixpoint of the MDP against the first reply.
    """
    G, B = 3, 4
    return make_game([1, 2, 1, 1, 1],
                     [[{1: 1.0}, {0: 0.99999, B: 0.00001}], [{2: 1.0}, {G: 0.55, B: 0.45}],
                      [{2: 0.999, G: 0.0006, B: 0.0004}], [{G: 1.0}], [{B: 1.0}]], goal=[G], bad=[B])


def test_a_game_guess_is_verified_by_the_game_operator_not_by_a_stale_reply():
    sol = solve_game(stale_reply_game(), precision=1e-3, method="gauss-seidel", at_initial=True,
                     max_iterations=40_000)
    lo, hi = sol.interval(0)
    assert sol.converged, sol.stopping_rule
    assert lo <= 0.55 <= hi and hi - lo <= 1e-3
    assert sol.replies == 1  # the reply was never taken again: the guess alone closed the gap


def loopy_game(rng: np.random.Generator):
    """A random game of 4-6 undecided states whose choices mostly stay put (0.9 to 0.99), plus goal
    and bad: the iterates creep, so a forced slow-upper rule really has to guess."""
    n = int(rng.integers(4, 7))
    goal, bad = n, n + 1
    players = rng.choice([1, 2], size=n).tolist() + [1, 1]
    choices = []
    for s in range(n):
        rows = []
        for _ in range(int(rng.integers(1, 3))):
            stay = float(rng.choice([0.9, 0.97, 0.99]))
            other = int(rng.integers(0, n))
            split = float(rng.uniform(0.1, 0.9)) * (1 - stay)
            row = {s: stay, goal: split, bad: 1 - stay - split}
            if other != s and rng.random() < 0.5:  # sometimes move on instead of ending
                row[other], row[bad] = row[bad], 0.0
            rows.append({t: p for t, p in row.items() if p > 0})
        choices.append(rows)
    return make_game(players, choices + [[{goal: 1.0}], [{bad: 1.0}]], goal=[goal], bad=[bad])


@pytest.mark.parametrize("seed", range(12))
def test_forced_game_guesses_still_contain_the_exact_value(seed: int, monkeypatch) -> None:
    # the upper iterate counts as slow from round 4 on: only verified guesses lower the bound
    monkeypatch.setattr(interval, "upper_is_slow", lambda *args: True)
    monkeypatch.setattr(interval, "SLOW_WINDOW", 1)
    monkeypatch.setattr(interval, "SLOW_AFTER", 1)
    monkeypatch.setattr(interval, "GUESS_EVERY", 1)
    game = loopy_game(np.random.default_rng(5000 + seed))
    exact = exact_game_values(game)
    precision = [1e-3, 1e-6][seed % 2]
    sol = solve_game(game, precision=precision, method="gauss-seidel", max_iterations=20_000)
    assert sol.converged, sol.stopping_rule
    for s in range(game.n_states):
        lo, hi = sol.interval(s)
        assert inside(exact[s], lo, hi), (s, exact[s], lo, hi)
        assert hi - lo <= precision
