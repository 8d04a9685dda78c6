"""Certified intervals of the pure symbolic engine (issue 11 item 5; docs/certified.md).

The symbolic interval iteration (`symgame.symbolic.interval_iteration.interval_symbolic`: a
lower and an upper ADD, Player-2 reply, MEC deflation on BDDs) must give intervals that

* contain the exact rational value (games brute-forced in `fractions.Fraction`),
* are at most ``precision`` wide at the initial state,
* converge on end components, where the upper iterate without deflation stays at 1,
* overlap the explicit engine's intervals on examples and random worlds, with the
  symbolic lifted interval inside ``[game.lower, mdp.upper]``.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_certified import LOOP_GAME, exact_game_values, inside
from test_engines_agree import _example
from strategies import worlds
from test_solving_games import make_game, random_game

from symgame.engines import get_engine
from symgame.model import Refinement
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.solving import PLAYER1, PLAYER2, fix_strategies
from symgame.symbolic.add import bdd_to_add
from symbolic_from_sparse import decode_strategy, dense_state_values, symbolic_from_sparse
from symgame.symbolic.qualitative import GameView, almost_sure_attractor, end_components, positive_attractor
from symgame.symbolic.interval_iteration import can_stay, interval_symbolic
from symgame.symbolic.operator import SymbolicBellman
from symgame.symbolic.solve import certified_symbolic_game


def test_symbolic_upper_add_converges_on_end_components() -> None:
    model = symbolic_from_sparse(make_game(**LOOP_GAME), collapse=False)
    view = GameView.of(model)
    positive = positive_attractor(view)
    almost = almost_sure_attractor(view, positive.states)
    undecided = positive.states & ~almost.states
    one = bdd_to_add(model.adds, almost.states)
    system = SymbolicBellman.build(model, view, undecided, one)
    up = bdd_to_add(model.adds, undecided)
    for _ in range(200):  # the plain operator from 1: the loop of states 0 and 1 keeps 1 for ever
        up = system.apply(up)
    assert up.max_value() == 1.0
    run = interval_symbolic(model, precision=1e-9)
    assert run.converged and run.end_components >= 1
    assert run.lower <= 0.5 <= run.upper and run.upper - run.lower <= 1e-9
    assert run.upper_sweeps < 100
    values = dense_state_values(model, run.upper_values)
    states = model.sparse_state
    for s, exact in zip(states, values):
        if s in (0, 1, 2):
            assert exact == pytest.approx(0.5, abs=1e-9)


# no play stays among 0, 1, 2 forever (1's loop back to 0 leaves to goal with 1/2), but they cycle
NO_EC_GAME = dict(
    players=[PLAYER2, PLAYER1, PLAYER1, PLAYER1, PLAYER1],
    choices=[[{1: 1.0}, {2: 1.0}], [{0: 0.5, 3: 0.5}, {3: 0.2, 4: 0.8}], [{0: 0.9, 4: 0.1}, {3: 0.4, 4: 0.6}],
             [{3: 1.0}], [{4: 1.0}]],
    goal=[3], bad=[4], initial=0,
)


def _undecided(model):
    view = GameView.of(model)
    positive = positive_attractor(view)
    almost = almost_sure_attractor(view, positive.states)
    return view, positive.states & ~almost.states


def test_symbolic_game_without_end_component_iterates_its_own_upper_add() -> None:
    # V = (0.4, 0.7, 0.4): Player 2 sends 0 to 2, which leaves at once
    model = symbolic_from_sparse(make_game(**NO_EC_GAME), collapse=False)
    view, undecided = _undecided(model)
    assert not can_stay(view, undecided)
    run = interval_symbolic(model, precision=1e-9)
    assert run.converged and run.replies == 0 and run.end_components == 0
    assert "the game's own upper ADD" in run.stopping_rule
    assert run.lower <= 0.4 <= run.upper and run.upper - run.lower <= 1e-9
    highs = dense_state_values(model, run.upper_values)
    for s, hi in zip(model.sparse_state, highs):
        assert float(hi) >= [0.4, 0.7, 0.4, 1.0, 0.0][s] - 1e-13


def test_symbolic_game_own_upper_add_too_slow_goes_over_to_a_reply() -> None:
    # 0 (Player 2) -> 1 -> 0 leaks 2 % a round (V = 0.98 V + 0.01 = 0.5 < 0.6 by way of 2):
    # no end component, but the gap halves only every ~70 sweeps, so U goes over to a reply
    game = make_game(players=[PLAYER2, PLAYER1, PLAYER1, PLAYER1, PLAYER1],
                     choices=[[{1: 1.0}, {2: 1.0}], [{0: 0.98, 3: 0.01, 4: 0.01}], [{3: 0.6, 4: 0.4}],
                              [{3: 1.0}], [{4: 1.0}]], goal=[3], bad=[4], initial=0)
    model = symbolic_from_sparse(game, collapse=False)
    view, undecided = _undecided(model)
    assert not can_stay(view, undecided)
    run = interval_symbolic(model, precision=1e-9)
    assert run.converged and run.replies >= 1
    assert run.lower <= 0.5 <= run.upper and run.upper - run.lower <= 1e-9


def test_symbolic_game_with_end_component_takes_a_reply() -> None:
    model = symbolic_from_sparse(make_game(**LOOP_GAME), collapse=False)
    view, undecided = _undecided(model)
    assert can_stay(view, undecided)  # 0 and 1 pass the play to each other
    run = interval_symbolic(model, precision=1e-9)
    assert run.replies >= 1 and run.lower <= 0.5 <= run.upper


def test_symbolic_mdp_end_component_deflated() -> None:
    # 0 and 1 loop for ever (value 0 without the exit of 2); 2 leaves to goal with 1/4
    game = make_game(players=[PLAYER1] * 5,
                     choices=[[{1: 1.0}, {2: 1.0}], [{0: 1.0}], [{3: 0.25, 4: 0.75}, {0: 1.0}], [{3: 1.0}],
                              [{4: 1.0}]], goal=[3], bad=[4])
    model = symbolic_from_sparse(game)
    view = GameView.of(model)
    positive = positive_attractor(view)
    almost = almost_sure_attractor(view, positive.states)
    mecs = end_components(view, positive.states & ~almost.states)
    assert len(mecs) == 1
    assert model.bdd.count(mecs[0].states, nvars=len(model.x_bits)) == 3
    run = interval_symbolic(model, precision=1e-12)
    assert run.converged and abs(run.upper - 0.25) <= 1e-12 and abs(run.lower - 0.25) <= 1e-12


@pytest.mark.parametrize("seed", range(10))
def test_symbolic_random_game_intervals_contain_exact_value(seed: int) -> None:
    rng = np.random.default_rng(5000 + seed)
    game = random_game(rng, max_states=7, max_pairs=24)
    exact = exact_game_values(game)
    precision = [1e-3, 1e-6, 1e-9][seed % 3]
    for _ in (0,):
        model = symbolic_from_sparse(game, collapse=False)  # any initial state, Player-2 states as states
        run = interval_symbolic(model, precision=precision)
        assert run.converged
        assert inside(exact[game.initial], run.lower, run.upper), (exact[game.initial], run.lower, run.upper)
        assert run.upper - run.lower <= precision
        # every state: lower ADD <= exact <= upper ADD (up to the rounding allowance)
        states = model.sparse_state
        lows = dense_state_values(model, run.lower_values)
        highs = dense_state_values(model, run.upper_values)
        for s, lo, hi in zip(states, lows, highs):
            assert Fraction(float(lo)) - Fraction(1e-13) <= exact[s] <= Fraction(float(hi)) + Fraction(1e-13)
        cert = certified_symbolic_game(model, precision=precision)
        assert inside(exact[game.initial], cert.lower, cert.upper) and cert.upper - cert.lower <= precision
        # the lower end is what the strategy guarantees: its exact value against every reply
        sigma = decode_strategy(model, game, cert.strategy)
        is_p2 = np.asarray(game.player) == PLAYER2
        sigma[is_p2] = -1
        fixed = exact_game_values(fix_strategies(game, player1=sigma))
        assert fixed[game.initial] >= Fraction(cert.lower)


def _symbolic_and_explicit(scenario, refinement: Refinement, precision: float, mdp: bool = True):
    opts = SolveOptions(refinement=refinement, precision=precision, mdp=mdp)
    return get_engine("symbolic").solve(scenario, opts, silent()), get_engine("explicit").solve(scenario, opts, silent())


def _check(sym, exp, precision: float) -> None:
    for name in ("game", "lifted", "mdp", "naive"):
        s, e = getattr(sym, name), getattr(exp, name)
        if s is None:
            assert e is None
            continue
        assert s.upper is not None and s.upper - s.lower <= precision, name
        if name != "lifted":  # each engine lifts its own strategy
            assert s.lower <= e.upper + 1e-12 and e.lower <= s.upper + 1e-12, (name, s, e)
            assert (s.states, s.transitions) == (e.states, e.transitions), name
    # issue 11 item 7: each engine's lifted interval lies in [game.lower, mdp.upper]
    assert sym.game.lower <= sym.lifted.upper + 1e-12
    if sym.mdp is not None:
        assert sym.lifted.lower <= sym.mdp.upper + 1e-12
        assert sym.game.lower <= exp.mdp.upper + 1e-12 and sym.lifted.lower <= exp.mdp.upper + 1e-12
    assert not any("not certified" in c for c in sym.checks)


@pytest.mark.slow
@pytest.mark.parametrize("precision", [1e-2, 1e-6])
def test_symbolic_intervals_overlap_explicit_on_tiny(precision: float) -> None:
    sym, exp = _symbolic_and_explicit(_example("tiny_3x3.sg"), Refinement.ONE_STEP, precision)
    _check(sym, exp, precision)
    assert "interval iteration (MTBDD)" in sym.stopping_rule


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sc1_grid.sg", "sc2_cross.sg", "sc5_corridor.sg"])
@pytest.mark.parametrize("refinement", [Refinement.NONE, Refinement.ONE_STEP])
def test_symbolic_intervals_overlap_explicit_on_examples(name: str, refinement: Refinement) -> None:
    sym, exp = _symbolic_and_explicit(_example(name), refinement, 1e-6)
    _check(sym, exp, 1e-6)


@pytest.mark.slow
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_symbolic_intervals_overlap_explicit_on_random_worlds(scenario) -> None:
    sym, exp = _symbolic_and_explicit(scenario, Refinement.ONE_STEP, 1e-6)
    _check(sym, exp, 1e-6)


@pytest.mark.slow
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.sampled_from([Refinement.NONE, Refinement.ONE_STEP, Refinement.COMPONENTS,
                                        Refinement.MULTI_STEP]), st.sampled_from([1e-3, 1e-6]))
def test_symbolic_intervals_overlap_explicit_on_many_random_worlds(scenario, refinement, precision) -> None:
    sym, exp = _symbolic_and_explicit(scenario, refinement, precision)
    _check(sym, exp, precision)
