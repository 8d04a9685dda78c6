"""Tests of `symgame.solving` on games: hand-computed values and an exhaustive brute force.

The brute force enumerates every memoryless deterministic strategy pair (they suffice for
reach-avoid games, paper section 2), solves each induced chain with dense numpy, and takes
``max_sigma1 min_sigma2`` per state. Deciding "value 1" / "value > 0" needs no tolerance:
a chain's qualitative status comes from exact graph reachability, and in a turn-based game
``v(s) = 1`` iff some memoryless Player-1 strategy wins almost surely against every
memoryless Player-2 strategy (optimal memoryless strategies exist and attain the value), so
the brute-force sets are ``any_sigma1 all_sigma2`` of the chains' exact sets.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.sparse as sp

from symgame.solving import (
    PLAYER1,
    PLAYER2,
    SolvingError,
    SparseGame,
    fix_strategies,
    mdp_max_reach,
    optimal_strategies,
    solve_game,
    strategy_value,
)

# ---------------------------------------------------------------------------------------
# construction helpers


def make_game(
    players: list[int],
    choices: list[list[dict[int, float]]],
    goal: list[int],
    bad: list[int],
    initial: int = 0,
) -> SparseGame:
    """Return a game from per-state lists of choices ``{successor: probability}``."""
    n = len(players)
    rows, cols, data, row_start = [], [], [], [0]
    row = 0
    for state_choices in choices:
        for dist in state_choices:
            for succ, prob in dist.items():
                rows.append(row)
                cols.append(succ)
                data.append(prob)
            row += 1
        row_start.append(row)
    matrix = sp.csr_array((data, (rows, cols)), shape=(row, n))
    goal_mask = np.zeros(n, dtype=bool)
    goal_mask[goal] = True
    bad_mask = np.zeros(n, dtype=bool)
    bad_mask[bad] = True
    game = SparseGame(
        player=np.array(players, dtype=np.int8),
        row_start=np.array(row_start, dtype=np.int64),
        matrix=matrix,
        goal=goal_mask,
        bad=bad_mask,
        initial=initial,
    )
    game.check()
    return game


def random_game(rng: np.random.Generator, max_states: int = 30, max_pairs: int = 300) -> SparseGame:
    """Return a random game with at most ``max_pairs`` memoryless strategy pairs."""
    n = int(rng.integers(2, max_states + 1))
    players = rng.choice([PLAYER1, PLAYER2], size=n).tolist()
    counts = rng.integers(1, 4, size=n)
    while np.prod(counts.astype(float)) > max_pairs:
        many = np.flatnonzero(counts > 1)
        counts[rng.choice(many)] -= 1
    choices = []
    for s in range(n):
        state_choices = []
        for _ in range(counts[s]):
            size = int(rng.integers(1, min(3, n) + 1))
            succ = rng.choice(n, size=size, replace=False)
            if rng.random() < 0.2 and s not in succ:
                succ[0] = s  # self-loops make end components and ties
            weights = rng.integers(1, 5, size=size).astype(float)
            state_choices.append(dict(zip(succ.tolist(), (weights / weights.sum()).tolist())))
        choices.append(state_choices)
    goal = np.flatnonzero(rng.random(n) < 0.15).tolist()
    bad = np.flatnonzero(rng.random(n) < 0.2).tolist()
    return make_game(players, choices, goal, bad)


# ---------------------------------------------------------------------------------------
# independent brute force


def dense_chain_solution(p: np.ndarray, goal: np.ndarray, bad: np.ndarray):
    """Return ``(values, positive, one)`` of a dense chain by graph closure and dense solve."""
    n = p.shape[0]
    fail = bad & ~goal
    p = p.copy()
    terminal = goal | fail
    p[terminal] = 0.0
    p[terminal, terminal] = 1.0  # absorbing: paths cannot pass through goal or bad
    reach = (p > 0) | np.eye(n, dtype=bool)
    while True:
        nxt = (reach.astype(np.int64) @ reach.astype(np.int64)) > 0
        if np.array_equal(nxt, reach):
            break
        reach = nxt
    positive = reach[:, goal].any(axis=1)
    one = ~reach[:, ~positive].any(axis=1)
    undecided = positive & ~one
    values = one.astype(float)
    if undecided.any():
        a = np.eye(int(undecided.sum())) - p[np.ix_(undecided, undecided)]
        b = p[np.ix_(undecided, one)].sum(axis=1)
        values[undecided] = np.linalg.solve(a, b)
    return values, positive, one


def choice_lists(game: SparseGame, player: int) -> tuple[np.ndarray, list[range]]:
    """Return the states of ``player`` and, per state, its global choice rows."""
    states = np.flatnonzero(game.player == player)
    return states, [range(game.row_start[s], game.row_start[s + 1]) for s in states]


def all_strategies(game: SparseGame, player: int) -> list[np.ndarray]:
    """Return every memoryless deterministic strategy of ``player`` as a row array."""
    states, options = choice_lists(game, player)
    result = []
    for combo in itertools.product(*options):
        sigma = np.full(game.n_states, -1, dtype=np.int64)
        sigma[states] = combo
        result.append(sigma)
    return result


def pair_solution(game: SparseGame, sigma1: np.ndarray, sigma2: np.ndarray):
    """Return the dense chain solution for one strategy pair."""
    dense = game.matrix.toarray()
    rows = np.where(game.player == PLAYER1, sigma1, sigma2)
    return dense_chain_solution(dense[rows], game.goal, game.bad)


def brute_force(game: SparseGame):
    """Return ``(values, positive, one)`` of the game by enumerating all strategy pairs."""
    sigmas1 = all_strategies(game, PLAYER1)
    sigmas2 = all_strategies(game, PLAYER2)
    values = np.full(game.n_states, -np.inf)
    positive = np.zeros(game.n_states, dtype=bool)
    one = np.zeros(game.n_states, dtype=bool)
    for sigma1 in sigmas1:
        worst, pos_all, one_all = fixed_player1(game, sigma1, sigmas2)
        values = np.maximum(values, worst)
        positive |= pos_all
        one |= one_all
    return values, positive, one


def fixed_player1(game: SparseGame, sigma1: np.ndarray, sigmas2: list[np.ndarray] | None = None):
    """Return Player 2's best response values (and exact sets) against ``sigma1``."""
    sigmas2 = all_strategies(game, PLAYER2) if sigmas2 is None else sigmas2
    worst = np.full(game.n_states, np.inf)
    pos_all = np.ones(game.n_states, dtype=bool)
    one_all = np.ones(game.n_states, dtype=bool)
    for sigma2 in sigmas2:
        v, pos, one = pair_solution(game, sigma1, sigma2)
        worst = np.minimum(worst, v)
        pos_all &= pos
        one_all &= one
    return worst, pos_all, one_all


def fixed_player2(game: SparseGame, sigma2: np.ndarray) -> np.ndarray:
    """Return Player 1's best response values against ``sigma2``."""
    best = np.full(game.n_states, -np.inf)
    for sigma1 in all_strategies(game, PLAYER1):
        best = np.maximum(best, pair_solution(game, sigma1, sigma2)[0])
    return best


# ---------------------------------------------------------------------------------------
# hand-built games

# State 0 (P1): "via" -> state 1, or "gamble" -> 0.3 goal / 0.7 bad.
# State 1 (P2): "risky" -> 0.5 goal-and-bad (counts as goal) / 0.5 bad, or "stall" -> 0.
# State 2 goal, 3 bad, 4 goal and bad.  If P1 takes "via", P2 stalls forever (reach 0),
# so P1 gambles: v0 = 0.3, v1 = min(0.5, v0) = 0.3.  A tie at state 0: q(via) = v1 = 0.3.
STALL_GAME = dict(
    players=[PLAYER1, PLAYER2, PLAYER1, PLAYER1, PLAYER1],
    choices=[
        [{1: 1.0}, {2: 0.3, 3: 0.7}],
        [{4: 0.5, 3: 0.5}, {0: 1.0}],
        [{2: 1.0}], [{3: 1.0}], [{4: 1.0}],
    ],
    goal=[2, 4],
    bad=[3, 4],
)

# The same, but P2's "safe" choice goes 0.1 to goal and 0.9 back to 0: repeating it reaches
# goal surely, so P2 must take "risky" and v0 = v1 = 0.5 (P1 goes "via").
SAFE_GAME = dict(
    players=[PLAYER1, PLAYER2, PLAYER1, PLAYER1, PLAYER1],
    choices=[
        [{1: 1.0}, {2: 0.3, 3: 0.7}],
        [{4: 0.5, 3: 0.5}, {2: 0.1, 0: 0.9}],
        [{2: 1.0}], [{3: 1.0}], [{4: 1.0}],
    ],
    goal=[2, 4],
    bad=[3, 4],
)


@pytest.mark.parametrize("method", ["jacobi", "gauss-seidel"])
def test_stall_game_values_and_tie(method: str) -> None:
    game = make_game(**STALL_GAME)
    sol = solve_game(game, tolerance=1e-12, method=method)
    np.testing.assert_allclose(sol.values, [0.3, 0.3, 1.0, 0.0, 1.0], atol=1e-9)
    assert sol.positive.tolist() == [True, True, True, False, True]
    assert sol.almost_sure.tolist() == [False, False, True, False, True]
    assert sol.player1_strategy[0] == 1  # "gamble"; "via" ties but loops with P2's stall
    assert sol.player2_strategy[1] == 3  # "stall" (global row 3)
    assert sol.player1_strategy[1] == -1 and sol.player2_strategy[0] == -1


@pytest.mark.parametrize("method", ["jacobi", "gauss-seidel"])
def test_safe_game_values(method: str) -> None:
    game = make_game(**SAFE_GAME)
    sol = solve_game(game, tolerance=1e-12, method=method)
    np.testing.assert_allclose(sol.values, [0.5, 0.5, 1.0, 0.0, 1.0], atol=1e-9)
    assert sol.player1_strategy[0] == 0  # "via"
    assert sol.player2_strategy[1] == 2  # "risky"
    assert sol.converged


def test_goal_and_bad_counts_as_goal() -> None:
    game = make_game([PLAYER1, PLAYER1], [[{1: 1.0}], [{1: 1.0}]], goal=[1], bad=[0, 1])
    sol = solve_game(game)
    # state 0 is bad and not goal: value 0 although its successor is goal
    assert sol.values.tolist() == [0.0, 1.0]


def test_self_loop_tie_at_value_one() -> None:
    # state 0 (P1): a self-loop (Bellman-optimal, reaches nothing) or straight to goal
    game = make_game([PLAYER1, PLAYER1], [[{0: 1.0}, {1: 1.0}], [{1: 1.0}]], goal=[1], bad=[])
    sol = solve_game(game)
    assert sol.values.tolist() == [1.0, 1.0]
    assert sol.player1_strategy[0] == 1
    assert strategy_value(game, sol.player1_strategy, sol.player2_strategy)[0] == 1.0


def test_self_loop_tie_at_value_half() -> None:
    # state 0: self-loop or 0.5 goal / 0.5 bad; both have q = 0.5 at the fixpoint
    game = make_game(
        [PLAYER1] * 3,
        [[{0: 1.0}, {1: 0.5, 2: 0.5}], [{1: 1.0}], [{2: 1.0}]],
        goal=[1], bad=[2],
    )
    sol = solve_game(game)
    np.testing.assert_allclose(sol.values, [0.5, 1.0, 0.0])
    assert sol.player1_strategy[0] == 1
    np.testing.assert_allclose(strategy_value(game, sol.player1_strategy, sol.player2_strategy),
                               [0.5, 1.0, 0.0])


def test_two_state_cycle_tie() -> None:
    # 0 <-> 1 is an optimal-looking cycle at value 0.5; each state may also gamble 0.5/0.5
    game = make_game(
        [PLAYER1] * 4,
        [[{1: 1.0}, {2: 0.5, 3: 0.5}], [{0: 1.0}, {2: 0.5, 3: 0.5}], [{2: 1.0}], [{3: 1.0}]],
        goal=[2], bad=[3],
    )
    sol = solve_game(game)
    achieved = strategy_value(game, sol.player1_strategy, sol.player2_strategy)
    np.testing.assert_allclose(achieved, [0.5, 0.5, 1.0, 0.0], atol=1e-12)


def test_approximate_tie_picks_progress() -> None:
    # state 0: self-loop, or to state 1 (0.5 self, 0.25 goal, 0.25 bad), both of value 0.5.
    # Rounding makes the self-loop look better by 1e-12; within tolerance it is a tie and
    # the strategy must take the choice that makes progress.
    game = make_game(
        [PLAYER1] * 4,
        [[{0: 1.0}, {1: 1.0}], [{1: 0.5, 2: 0.25, 3: 0.25}], [{2: 1.0}], [{3: 1.0}]],
        goal=[2], bad=[3],
    )
    values = np.array([0.5 + 1e-12, 0.5, 1.0, 0.0])
    positive = np.array([True, True, True, False])
    almost = np.array([False, False, True, False])
    p1, _ = optimal_strategies(game, values, positive, almost, 1e-8)
    assert p1[0] == 1
    p1, _ = optimal_strategies(game, values, positive, almost, 1e-8, relative=True)
    assert p1[0] == 1
    sol = solve_game(game, tolerance=1e-6, method="gauss-seidel")
    assert abs(sol.values[0] - 0.5) < 1e-5
    assert sol.player1_strategy[0] == 1


def test_value_one_cycle_needs_ranks() -> None:
    # 0: -> 1 or -> goal; 1: -> 0 or 0.5 goal / 0.5 back to 1; every state has value 1
    game = make_game(
        [PLAYER1, PLAYER1, PLAYER1],
        [[{1: 1.0}, {2: 1.0}], [{0: 1.0}, {2: 0.5, 1: 0.5}], [{2: 1.0}]],
        goal=[2], bad=[],
    )
    sol = solve_game(game)
    assert sol.almost_sure.all()
    assert strategy_value(game, sol.player1_strategy, sol.player2_strategy).tolist() == [1.0] * 3


def test_player2_breaks_almost_sure() -> None:
    # 0 (P2): -> 1 or -> 2; 1 (P1) -> goal; 2 (P1): 0.5 goal / 0.5 bad. Value of 0 is 0.5
    game = make_game(
        [PLAYER2, PLAYER1, PLAYER1, PLAYER1, PLAYER1],
        [[{1: 1.0}, {2: 1.0}], [{3: 1.0}], [{3: 0.5, 4: 0.5}], [{3: 1.0}], [{4: 1.0}]],
        goal=[3], bad=[4],
    )
    sol = solve_game(game)
    np.testing.assert_allclose(sol.values, [0.5, 1.0, 0.5, 1.0, 0.0])
    assert sol.player2_strategy[0] == 1


# ---------------------------------------------------------------------------------------
# random games against the brute force

SEEDS = range(120)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_game_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    game = random_game(rng)
    values, positive, one = brute_force(game)
    method = "jacobi" if seed % 2 else "gauss-seidel"
    blocks = None if seed % 4 < 2 else int(rng.integers(1, game.n_states + 1))
    sol = solve_game(game, tolerance=1e-12, method=method, blocks=blocks)
    assert sol.converged
    np.testing.assert_array_equal(sol.positive, positive)
    np.testing.assert_array_equal(sol.almost_sure, one)
    np.testing.assert_allclose(sol.values, values, atol=1e-6)
    # both strategies attain the value against every memoryless opponent
    np.testing.assert_allclose(fixed_player1(game, sol.player1_strategy)[0], values, atol=1e-6)
    np.testing.assert_allclose(fixed_player2(game, sol.player2_strategy), values, atol=1e-6)
    np.testing.assert_allclose(
        strategy_value(game, sol.player1_strategy, sol.player2_strategy), values, atol=1e-6
    )


@pytest.mark.parametrize("seed", range(40))
def test_fixed_player1_game_solved_by_solve_game(seed: int) -> None:
    # the Player-1 strategy, fixed, leaves a game in which Player 2 alone minimises
    rng = np.random.default_rng(1000 + seed)
    game = random_game(rng, max_states=60, max_pairs=10**9)
    sol = solve_game(game, tolerance=1e-12)
    restricted = fix_strategies(game, player1=sol.player1_strategy)
    assert np.all(np.diff(restricted.row_start)[restricted.player == PLAYER1] == 1)
    against = solve_game(restricted, tolerance=1e-12)
    np.testing.assert_allclose(against.values, sol.values, atol=1e-6)
    # sanity: a worse Player-1 strategy (first choice everywhere) is never better
    first = np.where(game.player == PLAYER1, game.row_start[:-1], -1)
    naive = solve_game(fix_strategies(game, player1=first), tolerance=1e-12)
    assert np.all(naive.values <= sol.values + 1e-9)


@pytest.mark.parametrize("seed", range(20))
def test_mdp_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(5000 + seed)
    game = random_game(rng)
    mdp = SparseGame(np.full(game.n_states, PLAYER1, dtype=np.int8), game.row_start,
                     game.matrix, game.goal, game.bad, game.initial)
    values, positive, one = brute_force(mdp)
    sol = mdp_max_reach(mdp, tolerance=1e-12)
    np.testing.assert_allclose(sol.values, values, atol=1e-6)
    np.testing.assert_array_equal(sol.almost_sure, one)
    np.testing.assert_allclose(fixed_player1(mdp, sol.player1_strategy)[0], values, atol=1e-6)


def test_methods_agree_and_relative_rule() -> None:
    rng = np.random.default_rng(77)
    game = random_game(rng, max_states=200, max_pairs=10**9)
    jac = solve_game(game, tolerance=1e-12, method="jacobi")
    gs = solve_game(game, tolerance=1e-12, method="gauss-seidel", blocks=17)
    rel = solve_game(game, tolerance=1e-10, relative=True)
    np.testing.assert_allclose(jac.values, gs.values, atol=1e-9)
    np.testing.assert_allclose(jac.values, rel.values, atol=1e-7)
    assert gs.iterations <= jac.iterations
    assert "interval iteration" in rel.stopping_rule and "interval iteration" in jac.stopping_rule


def test_iterates_are_lower_bounds_and_limit_reported() -> None:
    game = make_game(**SAFE_GAME)
    sol = solve_game(game, tolerance=1e-12, max_iterations=3)
    assert not sol.converged and sol.iterations == 3
    assert "not converged" in sol.stopping_rule
    assert np.all(sol.values <= np.array([0.5, 0.5, 1.0, 0.0, 1.0]) + 1e-15)


def test_bad_options_are_rejected() -> None:
    game = make_game(**SAFE_GAME)
    with pytest.raises(SolvingError, match="unknown method 'newton'"):
        solve_game(game, method="newton")
    with pytest.raises(SolvingError, match="precision must be > 0"):
        solve_game(game, tolerance=0.0)
    with pytest.raises(SolvingError, match="belongs to Player 2"):
        mdp_max_reach(game)
    with pytest.raises(SolvingError, match="strategy picks row 3 at state 0"):
        fix_strategies(game, player1=np.array([3, -1, 5, 6, 7]))


def test_invalid_player_is_rejected() -> None:
    game = make_game(**SAFE_GAME)
    broken = SparseGame(np.array([1, 3, 1, 1, 1], dtype=np.int8), game.row_start, game.matrix,
                        game.goal, game.bad, 0)
    with pytest.raises(SolvingError, match="state 1 has player 3"):
        solve_game(broken)


@pytest.mark.parametrize("seed", range(6))
def test_gauss_seidel_blocks_compute_the_bellman_operator(seed: int) -> None:
    # states with up to 8 choices (some reduced slot by slot, some by reduceat), both
    # players, blocks in any state order: every block computes its part of one Jacobi step
    from symgame.solving.bellman import BellmanSystem, extended_zeros
    from symgame.solving.qualitative import ChoiceGraph

    rng = np.random.default_rng(seed)
    n = 200
    counts = rng.integers(1, 9, size=n)
    rows = int(counts.sum())
    width = 4
    cols = rng.integers(0, n, size=(rows, width))
    weights = rng.random((rows, width))
    weights /= weights.sum(axis=1, keepdims=True)
    matrix = sp.csr_array((weights.ravel(), cols.ravel(), np.arange(0, rows * width + 1, width)), shape=(rows, n))
    matrix.sum_duplicates()
    game = SparseGame(rng.choice([PLAYER1, PLAYER2], size=n).astype(np.int8),
                      np.concatenate([[0], np.cumsum(counts)]), matrix, np.zeros(n, bool), np.zeros(n, bool), 0)
    one = rng.random(n) < 0.1
    states = rng.permutation(np.flatnonzero(~one))
    system = BellmanSystem.build(game, states, one, ChoiceGraph.of(game))
    x = rng.random(states.size)
    expected = system.apply(x)
    bounds = np.unique(np.r_[0, rng.integers(0, states.size, size=7), states.size])
    ext = extended_zeros(states.size)
    ext[:-1] = x
    got = np.full(states.size, np.nan)
    for block in system.blocks_at(bounds):
        where = np.arange(block.first, block.stop) if block.order is None else block.first + block.order
        got[where] = block.apply(ext)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14)
