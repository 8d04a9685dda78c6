"""Tests of the symbolic solvers (`symgame.symbolic.qualitative`, `symgame.symbolic.operator`,
`symgame.symbolic.value_iteration`, `symgame.symbolic.strategy_choice`).

The oracle is the explicit engine `symgame.solving` (itself checked against a brute force
in ``test_solving_games.py``): random SparseGames are converted with
`symbolic_from_sparse`, solved both ways and compared state by state -- values to 1e-6,
positive and almost-sure sets exactly. A symbolic strategy is judged by the value it
attains in the explicit game (Player 1 fixed to it, Player 2 best response), not by
equality with the explicit strategy.
"""

from __future__ import annotations

import gc

import dd.cudd
import numpy as np
import pytest
import scipy.sparse as sp

from symgame.solving import (
    PLAYER1,
    PLAYER2,
    SparseGame,
    fix_strategies,
    solve_game,
)
from symgame.symbolic.add import AddManager, bdd_to_add
from test_solving_games import make_game
from symbolic_from_sparse import (
    SparseInputError,
    add_from_minterms,
    bdd_from_minterms,
    decode_strategy,
    dense_relation,
    dense_state_set,
    dense_state_values,
    symbolic_from_sparse,
)
from symgame.symbolic.qualitative import GameView, SymbolicSolvingError
from symgame.solving.numeric import Extrapolation
from symgame.symbolic.qualitative import almost_sure_attractor, positive_attractor
from symgame.symbolic.operator import SymbolicBellman
from symgame.symbolic.strategy_choice import fix_player1, pick_one_action
from symgame.symbolic.value_iteration import evaluate_chain, solve_symbolic

TOL = 1e-10

# ---------------------------------------------------------------------------------------
# construction helpers


def _distribution(rng: np.random.Generator, targets: np.ndarray, own: int) -> dict[int, float]:
    """Return a random distribution over 1-3 of ``targets`` (sometimes with a self-loop)."""
    size = int(rng.integers(1, min(3, targets.size) + 1))
    succ = rng.choice(targets, size=size, replace=False)
    if own >= 0 and rng.random() < 0.2 and own not in succ:
        succ[0] = own  # self-loops make end components and ties
    # weights from {1, 2}: repeated probabilities make exact ties between rows
    weights = rng.integers(1, 3, size=size).astype(float)
    return dict(zip(succ.tolist(), (weights / weights.sum()).tolist()))


def random_collapsible_game(rng: np.random.Generator, n_states: int, p2_share: float) -> SparseGame:
    """Return a random game in the collapsible form of `symbolic_from_sparse`.

    Player-1 rows go Dirac to a Player-2 state or to a distribution over Player-1 states;
    Player-2 rows go to Player-1 states. Goal and bad are Player-1 states (some absorbing,
    some not); state indices of both players are interleaved at random.
    """
    n2 = int(round(p2_share * n_states)) if n_states > 2 else 0
    n2 = min(n2, n_states - 2)
    players = np.array([PLAYER1] * (n_states - n2) + [PLAYER2] * n2)
    players = players[rng.permutation(n_states)]
    if players[0] != PLAYER1:  # the initial state 0 must be a Player-1 state
        first = int(np.flatnonzero(players == PLAYER1)[0])
        players[[0, first]] = players[[first, 0]]
    p1 = np.flatnonzero(players == PLAYER1)
    p2 = np.flatnonzero(players == PLAYER2)
    goal = p1[rng.random(p1.size) < 0.15].tolist()
    bad = p1[rng.random(p1.size) < 0.2].tolist()
    choices: list[list[dict[int, float]]] = []
    for s in range(n_states):
        rows: list[dict[int, float]] = []
        if players[s] == PLAYER1 and (s in goal or s in bad) and rng.random() < 0.7:
            rows.append({s: 1.0})
        else:
            count = int(rng.integers(1, 4))
            for _ in range(count):
                if players[s] == PLAYER1 and p2.size and rng.random() < 0.5:
                    rows.append({int(rng.choice(p2)): 1.0})
                else:
                    rows.append(_distribution(rng, p1, s if players[s] == PLAYER1 else -1))
            if rng.random() < 0.2:
                rows.append(dict(rows[0]))  # a duplicate row: an exact tie
        choices.append(rows)
    return make_game(players.tolist(), choices, goal, bad)


def random_general_game(rng: np.random.Generator, n_states: int) -> SparseGame:
    """Return a random game of any shape (Player-2 rows and labels anywhere)."""
    players = rng.choice([PLAYER1, PLAYER2], size=n_states).tolist()
    players[0] = PLAYER1
    states = np.arange(n_states)
    choices = [[_distribution(rng, states, s) for _ in range(int(rng.integers(1, 4)))]
               for s in range(n_states)]
    goal = np.flatnonzero(rng.random(n_states) < 0.15).tolist()
    bad = np.flatnonzero(rng.random(n_states) < 0.2).tolist()
    return make_game(players, choices, goal, bad)


def random_mdp(rng: np.random.Generator, n_states: int, max_rows: int = 3) -> SparseGame:
    """Return a random MDP (Player 1 only); ``max_rows = 1`` gives a Markov chain."""
    states = np.arange(n_states)
    choices = [[_distribution(rng, states, s) for _ in range(int(rng.integers(1, max_rows + 1)))]
               for s in range(n_states)]
    goal = np.flatnonzero(rng.random(n_states) < 0.15).tolist()
    bad = np.flatnonzero(rng.random(n_states) < 0.2).tolist()
    return make_game([PLAYER1] * n_states, choices, goal, bad)


# ---------------------------------------------------------------------------------------
# the comparison with the explicit engine


def check_against_explicit(game: SparseGame, *, collapse: bool = True) -> None:
    """Solve ``game`` both ways; compare values, sets and the attained strategy value."""
    explicit = solve_game(game, tolerance=TOL)
    model = symbolic_from_sparse(game, collapse=collapse)
    sol = solve_symbolic(model, tolerance=TOL)
    states = model.sparse_state
    values = dense_state_values(model, sol.values)
    np.testing.assert_allclose(values, explicit.values[states], atol=1e-6)
    assert sol.initial_value == pytest.approx(explicit.values[game.initial], abs=1e-6)
    assert np.array_equal(dense_state_set(model, sol.positive_states),
                          explicit.positive[states])
    assert np.array_equal(dense_state_set(model, sol.almost_sure_states),
                          explicit.almost_sure[states])
    # the strategy is a function on every encoded state (each has an action) ...
    relation = dense_relation(model, sol.strategy)
    assert relation.sum(axis=1).tolist() == [1] * len(states)
    # ... and attains the value against Player 2's best response
    sigma = decode_strategy(model, game, sol.strategy)
    is_p1 = np.asarray(game.player) == PLAYER1
    assert np.all(sigma[is_p1] >= 0)
    fixed = solve_game(fix_strategies(game, player1=sigma), tolerance=TOL)
    np.testing.assert_allclose(fixed.values[is_p1], explicit.values[is_p1], atol=1e-6)
    assert np.array_equal(fixed.almost_sure, explicit.almost_sure)
    # the symbolic evaluation of the fixed strategy agrees with the explicit one
    fixed_sym = solve_symbolic(fix_player1(model, sol.strategy), tolerance=TOL, strategy=False)
    np.testing.assert_allclose(dense_state_values(model, fixed_sym.values),
                               fixed.values[states], atol=1e-6)


@pytest.mark.parametrize("seed", range(40))
def test_random_collapsible_games_match_explicit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    game = random_collapsible_game(rng, int(rng.integers(2, 41)), p2_share=0.4)
    check_against_explicit(game)


@pytest.mark.parametrize("seed", range(15))
def test_random_general_games_match_explicit_uncollapsed(seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    game = random_general_game(rng, int(rng.integers(2, 41)))
    check_against_explicit(game, collapse=False)


@pytest.mark.parametrize("seed", range(15))
def test_random_mdps_match_explicit(seed: int) -> None:
    rng = np.random.default_rng(2000 + seed)
    game = random_mdp(rng, int(rng.integers(2, 41)))
    model = symbolic_from_sparse(game)
    assert model.kind in ("mdp", "chain") and model.c_bits == ()
    check_against_explicit(game)


@pytest.mark.parametrize("seed", range(10))
def test_random_chains_match_explicit(seed: int) -> None:
    rng = np.random.default_rng(3000 + seed)
    chain = random_mdp(rng, int(rng.integers(2, 41)), max_rows=1)
    model = symbolic_from_sparse(chain)
    assert model.kind == "chain" and model.a_bits == () and model.c_bits == ()
    sol = evaluate_chain(model, tolerance=TOL)
    explicit = solve_game(chain, tolerance=TOL)
    np.testing.assert_allclose(dense_state_values(model, sol.values), explicit.values, atol=1e-6)
    assert np.array_equal(dense_state_set(model, sol.almost_sure_states), explicit.almost_sure)


def test_fixed_mdp_strategy_is_a_chain() -> None:
    rng = np.random.default_rng(7)
    game = random_mdp(rng, 30)
    model = symbolic_from_sparse(game)
    sol = solve_symbolic(model, tolerance=TOL)
    with pytest.raises(SymbolicSolvingError, match="at most one"):
        evaluate_chain(model)
    chain = evaluate_chain(fix_player1(model, sol.strategy), tolerance=TOL)
    np.testing.assert_allclose(dense_state_values(model, chain.values),
                               dense_state_values(model, sol.values), atol=1e-6)


# ---------------------------------------------------------------------------------------
# ties and hand-made games


def test_value_one_tie_takes_the_goal_reaching_action() -> None:
    # state 0: action 0 loops on 0 (q = 1 = "optimal"), action 1 -> P2 state 2 -> goal 1.
    game = make_game(
        players=[PLAYER1, PLAYER1, PLAYER2],
        choices=[[{0: 1.0}, {2: 1.0}], [{1: 1.0}], [{1: 1.0}, {1: 1.0}]],
        goal=[1], bad=[],
    )
    model = symbolic_from_sparse(game)
    sol = solve_symbolic(model)
    assert dense_state_values(model, sol.values).tolist() == [1.0, 1.0]
    assert decode_strategy(model, game, sol.strategy)[0] == 1  # row 1 = action 1


def test_undecided_tie_takes_the_progress_action() -> None:
    # state 0: action 0 loops (q = v = 1/2), action 1 -> 1/2 goal, 1/2 bad.
    game = make_game(
        players=[PLAYER1, PLAYER1, PLAYER1],
        choices=[[{0: 1.0}, {1: 0.5, 2: 0.5}], [{1: 1.0}], [{2: 1.0}]],
        goal=[1], bad=[2],
    )
    model = symbolic_from_sparse(game)
    sol = solve_symbolic(model)
    assert dense_state_values(model, sol.values)[0] == pytest.approx(0.5, abs=1e-8)
    assert decode_strategy(model, game, sol.strategy)[0] == 1


def test_near_tie_takes_the_highest_value_among_progress_actions() -> None:
    # with tolerance 1e-3 both actions are "optimal" (slack 1e-2); the explicit rule, and
    # so the symbolic one, takes the one of highest Q (action 1), not the first
    game = make_game(
        players=[PLAYER1, PLAYER1, PLAYER1],
        choices=[[{1: 0.5, 2: 0.5}, {1: 0.505, 2: 0.495}], [{1: 1.0}], [{2: 1.0}]],
        goal=[1], bad=[2],
    )
    model = symbolic_from_sparse(game)
    sol = solve_symbolic(model, tolerance=1e-3)
    assert decode_strategy(model, game, sol.strategy)[0] == 1
    assert solve_game(game, tolerance=1e-3).player1_strategy[0] == 1


def test_stall_game_values() -> None:
    # State 0 (P1): "via" -> P2 state 1, or 0.3 goal / 0.7 bad. P2 at 1: 0.5 goal-and-bad
    # (counts as goal) / 0.5 bad, or back to 0. P2 stalls, so v0 = 0.3 (hand computed).
    game = make_game(
        players=[PLAYER1, PLAYER2, PLAYER1, PLAYER1, PLAYER1],
        choices=[[{1: 1.0}, {2: 0.3, 3: 0.7}], [{4: 0.5, 3: 0.5}, {0: 1.0}],
                 [{2: 1.0}], [{3: 1.0}], [{4: 1.0}]],
        goal=[2, 4], bad=[3, 4],
    )
    model = symbolic_from_sparse(game)
    sol = solve_symbolic(model)
    assert sol.initial_value == pytest.approx(0.3, abs=1e-12)
    assert dense_state_values(model, sol.values).tolist() == pytest.approx([0.3, 1, 0, 1])


def test_almost_sure_needs_several_rounds() -> None:
    # A line 0 <- 1 <- ... where each state may step right or fall back; only the
    # nested fixpoint removes the states that can be forced back into a trap.
    n = 12
    choices: list[list[dict[int, float]]] = []
    for i in range(n):
        if i == n - 1:
            choices.append([{i: 1.0}])  # goal
        elif i == 0:
            choices.append([{0: 1.0}])  # trap
        else:
            choices.append([{i + 1: 0.5, i - 1: 0.5}, {i: 1.0}])
    game = make_game([PLAYER1] * n, choices, goal=[n - 1], bad=[])
    check_against_explicit(game)


def test_unused_encodings_and_junk_are_masked() -> None:
    # 5 states (codes 5..7 unused), 3 actions (code 3 unused), 3 choices (code 3 unused).
    rng = np.random.default_rng(11)
    game = random_collapsible_game(rng, 9, p2_share=0.4)
    model = symbolic_from_sparse(game)
    n = model.n_states
    assert n < 2 ** len(model.x_bits)
    reference = dense_state_values(model, solve_symbolic(model, tolerance=TOL).values)
    # junk outside the reachable set: a goal code and valid triples at unused codes
    bdd = model.bdd
    junk = bdd_from_minterms(bdd, [(model.x_bits, np.arange(n, 2 ** len(model.x_bits)))])
    model.goal = model.goal | junk
    model.valid = model.valid | junk
    sol = solve_symbolic(model, tolerance=TOL)
    full = sol.values.to_dense(model.x_bits).reshape(-1)
    np.testing.assert_allclose(full[:n], reference, atol=1e-12)
    assert np.all(full[n:] == 0)
    assert bdd.exist(GameView.of(model).a, sol.strategy) & junk == bdd.false


def test_conversion_errors_name_the_problem() -> None:
    mixed = make_game([PLAYER1, PLAYER2, PLAYER1],
                      [[{1: 0.5, 2: 0.5}], [{2: 1.0}], [{2: 1.0}]], goal=[2], bad=[])
    with pytest.raises(SparseInputError, match="choice row 0 of Player-1 state 0"):
        symbolic_from_sparse(mixed)
    labelled = make_game([PLAYER1, PLAYER2, PLAYER1],
                         [[{1: 1.0}], [{2: 1.0}], [{2: 1.0}]], goal=[1], bad=[])
    with pytest.raises(SparseInputError, match="Player-2 state 1 is goal or bad"):
        symbolic_from_sparse(labelled)
    start_p2 = make_game([PLAYER2, PLAYER1], [[{1: 1.0}], [{1: 1.0}]], goal=[1], bad=[])
    with pytest.raises(SparseInputError, match="initial state 0 is a Player-2 state"):
        symbolic_from_sparse(start_p2)
    # all three convert without collapsing
    for game in (mixed, labelled, start_p2):
        check_against_explicit(game, collapse=False)


def test_mapping_of_states_actions_choices() -> None:
    game = make_game(
        players=[PLAYER2, PLAYER1, PLAYER1, PLAYER2],
        choices=[[{1: 1.0}, {2: 1.0}], [{0: 1.0}, {3: 1.0}, {2: 1.0}], [{2: 1.0}],
                 [{2: 0.25, 1: 0.75}]],
        goal=[2], bad=[], initial=1,
    )
    model = symbolic_from_sparse(game)
    assert model.sparse_state.tolist() == [1, 2]
    assert model.code_of_state.tolist() == [-1, 0, 1, -1]
    assert model.kind == "game" and len(model.a_bits) == 2 and len(model.c_bits) == 1
    # P(state 1 = code 0, a = 1, c = 0, y = code 1) = 0.25 (via P2 state 3's only row)
    p = model.transitions.to_dense(model.x_bits + model.a_bits + model.c_bits + model.y_bits)
    assert p[0, 0, 1, 0, 1] == 0.25 and p[0, 0, 1, 0, 0] == 0.75
    assert p[0, 0, 0, 1, 1] == 1.0  # a = 0 -> P2 state 0, its second row c = 1 -> state 2
    assert p[0, 1, 0, 0, 1] == 1.0  # a = 2: a direct row, c = 0
    assert dense_state_set(model, model.absorbing).tolist() == [False, True]


# ---------------------------------------------------------------------------------------
# building blocks


def test_minterm_builders_match_dense_tables() -> None:
    rng = np.random.default_rng(5)
    bdd = dd.cudd.BDD()
    bdd.configure(reordering=False)
    bdd.declare(*[f"v{i}" for i in range(7)])
    with AddManager(7) as mgr:
        groups = ((4, 0, 6), (1, 5), (2,))  # most significant first, levels mixed
        k = 60
        cols = [(bits, rng.integers(0, 2 ** len(bits), size=k)) for bits in groups]
        vals = rng.choice([0.0, 0.25, 0.5, 1.0], size=k)
        dense = np.zeros((2,) * 7)
        for j in range(k):
            index = [0] * 7
            for bits, values in cols:
                for pos, var in enumerate(bits):
                    index[var] = (int(values[j]) >> (len(bits) - 1 - pos)) & 1
            dense[tuple(index)] += vals[j]  # repeated minterms are summed
        dense[:, :, :, 1] = dense[:, :, :, 0]  # variable 3 is in no column: no dependence
        f = add_from_minterms(mgr, cols, vals)
        assert np.array_equal(f.to_dense(range(7)), dense)
        assert f == mgr.from_dense(dense, range(7))
        u = bdd_from_minterms(bdd, [(bits, values[vals != 0]) for bits, values in cols])
        assert np.array_equal(bdd_to_add(mgr, u).to_dense(range(7)), dense != 0)
        del f, u
    with pytest.raises(SparseInputError, match="allowed are 0..3"):
        bdd_from_minterms(bdd, [((0, 1), np.array([4]))])


def test_pick_one_action_takes_the_smallest_code() -> None:
    rng = np.random.default_rng(3)
    bdd = dd.cudd.BDD()
    bdd.configure(reordering=False)
    bdd.declare("a0", "a1", "a2", "x0", "x1", "x2")
    table = rng.random((8, 8)) < 0.3  # [x code, a code]
    xs, acts = np.nonzero(table)
    relation = bdd_from_minterms(bdd, [((3, 4, 5), xs), ((0, 1, 2), acts)])
    picked = pick_one_action(bdd, relation, ("a0", "a1", "a2"))
    with AddManager(6) as mgr:
        got = bdd_to_add(mgr, picked).to_dense(range(6)).reshape(8, 8).T != 0  # [x, a]
    expected = np.zeros_like(table)
    rows = np.flatnonzero(table.any(axis=1))
    expected[rows, table[rows].argmax(axis=1)] = True
    assert np.array_equal(got, expected)


def test_no_add_references_leak() -> None:
    rng = np.random.default_rng(21)
    game = random_collapsible_game(rng, 30, p2_share=0.4)
    model = symbolic_from_sparse(game)
    mgr = model.adds
    sol = solve_symbolic(model, tolerance=TOL)
    fixed = solve_symbolic(fix_player1(model, sol.strategy), strategy=False)
    assert mgr.live_adds > 0
    del model, sol, fixed
    gc.collect()
    assert mgr.live_adds == 0
    mgr.close()  # raises AddLeakError if any CUDD reference were left


def test_bad_options_are_refused() -> None:
    model = symbolic_from_sparse(random_mdp(np.random.default_rng(1), 5))
    with pytest.raises(SymbolicSolvingError, match="tolerance must be > 0, got 0"):
        solve_symbolic(model, tolerance=0)
    with pytest.raises(SymbolicSolvingError, match="max_iterations must be >= 0"):
        solve_symbolic(model, max_iterations=-1)
    with pytest.raises(SymbolicSolvingError, match="unknown stopping rule 'exact'"):
        solve_symbolic(model, stopping="exact")
    model.kind = "pomdp"
    with pytest.raises(SymbolicSolvingError, match="kind 'pomdp' is unknown"):
        solve_symbolic(model)


def test_iteration_limit_reports_not_converged() -> None:
    n = 30  # gambler's ruin: needs many sweeps
    inner = [[{i + 1: 0.5, i - 1: 0.5}] for i in range(1, n - 1)]
    choices = [[{0: 1.0}], *inner, [{n - 1: 1.0}]]
    game = make_game([PLAYER1] * n, choices, goal=[n - 1], bad=[0])
    sol = solve_symbolic(symbolic_from_sparse(game), max_iterations=5)
    assert not sol.converged and sol.iterations == 5
    assert sol.stopping_rule.startswith("not converged")


def test_extrapolated_stopping_goes_further_on_slow_loops() -> None:
    # v = 0.5 via a 0.999 self-loop: sweep k changes v by 0.0005 * 0.999^(k-1), so the
    # plain rule stops with v far below 0.5; the extrapolated rule continues
    game = make_game([PLAYER1] * 3, [[{0: 0.999, 1: 0.0005, 2: 0.0005}], [{1: 1.0}], [{2: 1.0}]],
                     goal=[1], bad=[2])
    model = symbolic_from_sparse(game)
    plain = solve_symbolic(model, tolerance=1e-4, stopping="sup-norm")
    extrapolated = solve_symbolic(model, tolerance=1e-4, stopping="extrapolated")
    assert extrapolated.converged and "extrapolated" in extrapolated.stopping_rule
    assert 0.5 - plain.initial_value > 0.05
    assert abs(0.5 - extrapolated.initial_value) < 2e-4


# ---------------------------------------------------------------------------------------
# the split Bellman operator against the one-ADD formula


def plain_sweep(model, view, undecided, one, v):
    """Return one Jacobi sweep by the unsplit formula (the operator before the split).

    ``max_a min_c (sum_y P V(y) + b)`` on one ADD over ``(x, a, c, y)``, with ``P`` on
    ``x, y in U``, ``b = sum_y P [y almost sure]``, ``+inf`` on invalid choices and
    ``-inf`` on disabled actions: what `SymbolicBellman` must reproduce bit for bit.
    """
    mgr, x, y = model.adds, model.x_bits, model.y_bits
    inside = bdd_to_add(mgr, undecided)
    p = model.transitions * bdd_to_add(mgr, view.valid)
    b = (p * one.swap(x, y)).exist(y)
    offset = bdd_to_add(mgr, view.valid & undecided).ite(
        b, bdd_to_add(mgr, view.enabled & undecided).ite(np.inf, inside.ite(-np.inf, 0.0)))
    q = (p * inside * inside.swap(x, y) * v.swap(x, y)).exist(y)
    return (q + offset).min_abstract(model.c_bits).max_abstract(model.a_bits)


def bellman_setup(model):
    """Return (view, undecided, one) of ``model``, as `solve_symbolic` computes them."""
    view = GameView.of(model)
    positive = positive_attractor(view)
    almost = almost_sure_attractor(view, positive.states)
    return view, positive.states & ~almost.states, bdd_to_add(model.adds, almost.states)


def sc1_game(width: int, height: int):
    """Return the symbolic one-step game of SC1 (examples/sc1_grid.sg) on a small grid."""
    import lang
    from symgame.model import Refinement
    from symgame.symbolic.construct import build_game, symbolic_world
    from symgame.world import build_world

    scenario = lang.load_file("examples/sc1_grid.sg", {"W": str(width), "H": str(height)})
    return build_game(symbolic_world(build_world(scenario)), Refinement.ONE_STEP)


def test_split_sweep_equals_the_plain_formula_on_sc1() -> None:
    model = sc1_game(5, 4)  # the smallest grid where Player 2 chooses a far mover's cell
    view, undecided, one = bellman_setup(model)
    system = SymbolicBellman.build(model, view, undecided, one)
    # every split is exercised: R's and the mover's parts, both groups, dropped choices
    assert system.info["relation_parts"] == 2
    assert system.info["multi_choice_pairs"] > 0 and system.info["dropped_choices"] > 0
    assert [len(g.c_bits) for g in system.groups] == [0, len(model.c_bits)]
    assert any(piece.fixed and len(piece.to_next) < 2 * len(model.x_bits)
               for g in system.groups for piece in g.pieces)
    v = model.adds.zero
    for _ in range(6):
        expected = plain_sweep(model, view, undecided, one, v)
        got = system.apply(v)
        assert got == expected  # the same ADD: every value bit for bit
        v = expected
    assert v.max_value() > 0


@pytest.mark.parametrize("seed", [10, 11, 14, 15, 16, 18])  # seeds with undecided states
def test_split_sweep_equals_the_plain_formula_on_random_games(seed: int) -> None:
    rng = np.random.default_rng(seed)
    model = symbolic_from_sparse(random_collapsible_game(rng, 30, p2_share=0.4))
    view, undecided, one = bellman_setup(model)
    assert undecided != model.bdd.false
    system = SymbolicBellman.build(model, view, undecided, one)
    v = model.adds.zero
    for _ in range(5):
        expected = plain_sweep(model, view, undecided, one, v)
        assert system.apply(v) == expected
        v = expected


def test_relation_parts_are_used_only_when_they_partition_the_relation() -> None:
    rng = np.random.default_rng(15)  # 12 undecided states
    model = symbolic_from_sparse(random_collapsible_game(rng, 30, p2_share=0.4))
    view, undecided, one = bellman_setup(model)
    bdd = model.bdd
    relation = view.edges
    bit = bdd.var(view.x[-1])
    reference = solve_symbolic(model, tolerance=TOL)
    for parts, used in (([(relation & bit, None), (relation & ~bit, None)], 2),
                        ([(relation, None), (relation & bit, None)], 1),  # overlap
                        ([(relation & bit, None)], 1)):  # does not cover
        model.parts = tuple(parts)
        system = SymbolicBellman.build(model, view, undecided, one)
        assert system.info["relation_parts"] == used
        sol = solve_symbolic(model, tolerance=TOL)
        assert sol.values == reference.values and sol.iterations == reference.iterations


@pytest.mark.parametrize("seed", [10, 14, 15, 21])  # seeds with undecided states
def test_lazy_extrapolated_stopping_matches_the_rule_on_every_sweep(seed: int) -> None:
    # the rule applied after every sweep, with the largest change computed every time
    rng = np.random.default_rng(seed)
    model = symbolic_from_sparse(random_collapsible_game(rng, 30, p2_share=0.4))
    view, undecided, one = bellman_setup(model)
    assert undecided != model.bdd.false
    system = SymbolicBellman.build(model, view, undecided, one)
    tolerance = 1e-9
    estimator = Extrapolation(tolerance)
    v, sweeps = model.adds.zero, 0
    while True:
        previous, v = v, system.apply(v)
        sweeps += 1
        if estimator.done((v - previous).abs().max_value()):
            break
    sol = solve_symbolic(model, tolerance=tolerance, stopping="extrapolated")
    assert sol.iterations == sweeps
    assert sol.values == one + v
    assert f"{float(estimator.estimate):.3g}" in sol.stopping_rule


# ---------------------------------------------------------------------------------------
# timings (run with -m slow)


def chain_game(n: int, forward: np.ndarray, to_goal: np.ndarray) -> SparseGame:
    """Return a chain over ``n`` states: ``n - 2`` is goal, ``n - 1`` bad (both absorbing).

    State ``i < n - 2`` moves to ``i + 1`` (the last one to goal) with ``forward[i]``, to
    goal with ``to_goal[i]`` and to bad with the rest.
    """
    m = n - 2
    i = np.arange(m)
    rows = np.concatenate([np.repeat(i, 3), [m, m + 1]])
    cols = np.concatenate([np.stack([i + 1, np.full(m, m), np.full(m, m + 1)], 1).reshape(-1),
                           [m, m + 1]])
    data = np.concatenate([np.stack([forward, to_goal, 1 - forward - to_goal], 1).reshape(-1),
                           [1.0, 1.0]])
    matrix = sp.csr_array((data, (rows, cols)), shape=(n, n))
    matrix.sum_duplicates()
    flags = np.zeros((2, n), dtype=bool)
    flags[0, m], flags[1, m + 1] = True, True
    return SparseGame(np.full(n, PLAYER1, dtype=np.int8), np.arange(n + 1), matrix,
                      flags[0], flags[1], 0)


def test_chain_game_values() -> None:
    n = 12  # v_i = 0.3 + 0.5 v_{i+1}, v_{n-3} = 0.3 + 0.5 (goal): checked by the recursion
    chain = chain_game(n, np.full(n - 2, 0.5), np.full(n - 2, 0.3))
    expected = [1.0, 0.0]
    for _ in range(n - 2):
        expected.insert(0, 0.3 + 0.5 * expected[0])
    expected[-3] = 0.8
    model = symbolic_from_sparse(chain)
    sol = evaluate_chain(model, tolerance=1e-12)
    np.testing.assert_allclose(dense_state_values(model, sol.values), expected, atol=1e-10)


def test_a_game_whose_undecided_pairs_all_have_several_choices() -> None:
    # s0 -> p surely; Player 2 at p picks {goal 0.5, s0 0.5} or {goal 0.4, s0 0.3, bad 0.3}:
    # no undecided (state, action) pair has a single choice, so only the multi-choice
    # group of the operator exists; goal and bad must keep their values 1 and 0
    game = make_game(
        players=[PLAYER1, PLAYER2, PLAYER1, PLAYER1],
        choices=[[{1: 1.0}], [{2: 0.5, 0: 0.5}, {2: 0.4, 0: 0.3, 3: 0.3}], [{2: 1.0}], [{3: 1.0}]],
        goal=[2], bad=[3],
    )
    model = symbolic_from_sparse(game)
    sol = solve_symbolic(model)
    want = solve_game(game, tolerance=1e-12).values[np.asarray(game.player) == PLAYER1]  # collapsed form
    got = dense_state_values(model, sol.values)
    assert np.all(np.isfinite(got))
    assert got == pytest.approx(want, abs=1e-7)
