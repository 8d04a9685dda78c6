"""Verified guesses of interval iteration (symgame/solving/interval.py, docs/certified.md).

When the upper iterate from 1 is far slower than the lower one, `interval_iteration` tries
``lower + delta`` and keeps it only once a sweep proves it a pre-fixpoint.
"""

from __future__ import annotations

import numpy as np
from test_solving_games import make_game

from symgame.solving import solve_game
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
