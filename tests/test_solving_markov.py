"""Tests of `symgame.solving.markov` against dense numpy linear algebra on random chains."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import symgame.solving.markov as markov
from symgame.solving import SolvingError, markov_chain, reach_probabilities, solve_chain
from symgame.solving.sparse import SparseGame


def random_chain(rng: np.random.Generator, n: int) -> SparseGame:
    """Return a random sparse chain with random goal/bad sets and some absorbing states."""
    size = 3
    cols = rng.integers(0, n, size=(n, size))
    weights = rng.integers(1, 6, size=(n, size)).astype(float)
    absorbing = rng.random(n) < 0.05
    cols[absorbing] = np.arange(n)[absorbing, None]
    weights /= weights.sum(axis=1, keepdims=True)
    matrix = sp.csr_array((weights.ravel(), cols.ravel(), np.arange(0, n * size + 1, size)),
                          shape=(n, n))
    matrix.sum_duplicates()
    return markov_chain(matrix, rng.random(n) < 0.05, rng.random(n) < 0.05, 0)


def dense_reach(chain: SparseGame) -> np.ndarray:
    """Return reach-avoid probabilities by dense reachability and ``numpy.linalg.solve``."""
    p = chain.matrix.toarray()
    n = p.shape[0]
    goal = chain.goal
    fail = chain.bad & ~goal
    terminal = goal | fail
    p[terminal] = 0.0
    p[terminal, terminal] = 1.0
    reach = (p > 0) | np.eye(n, dtype=bool)
    for _ in range(int(np.ceil(np.log2(n))) + 1):
        reach = (reach.astype(np.int64) @ reach.astype(np.int64)) > 0
    positive = reach[:, goal].any(axis=1)
    one = ~reach[:, ~positive].any(axis=1)
    u = positive & ~one
    values = one.astype(float)
    if u.any():
        values[u] = np.linalg.solve(np.eye(u.sum()) - p[np.ix_(u, u)], p[np.ix_(u, one)].sum(1))
    return values


@pytest.mark.parametrize("seed", range(25))
def test_random_chain_matches_dense(seed: int) -> None:
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, int(rng.integers(2, 300)))
    expected = dense_reach(chain)
    direct = solve_chain(chain, method="direct")
    np.testing.assert_allclose(direct.values, expected, atol=1e-10)
    np.testing.assert_array_equal(direct.positive, expected > 0)
    iterative = solve_chain(chain, method="iterative")
    np.testing.assert_allclose(iterative.values, direct.values, atol=1e-8)
    jacobi = solve_chain(chain, method="jacobi", tolerance=1e-13)
    np.testing.assert_allclose(jacobi.values, direct.values, atol=1e-8)
    gauss_seidel = solve_chain(chain, method="gauss-seidel", tolerance=1e-13)
    np.testing.assert_allclose(gauss_seidel.values, expected, atol=1e-8)
    # iterated from 0: lower bounds (up to rounding)
    assert np.all(gauss_seidel.values <= expected + 1e-12)


def test_gauss_seidel_needs_fewer_sweeps_than_jacobi_on_a_long_walk() -> None:
    # 100 independent walks on a path 0 .. n-1, a step right w.p. 0.7, left 0.3 (gambler's
    # ruin: bad 0, goal n-1, value of position k is (1 - r^k) / (1 - r^(n-1)), r = 3/7); each
    # attractor layer holds one position of every walk, so Gauss-Seidel carries values along
    # the whole path in one sweep, Jacobi one step
    n, copies = 40, 100
    pos = np.repeat(np.arange(n), copies)
    state = np.arange(n * copies)
    left = np.maximum(pos - 1, 0) * copies + state % copies
    right = np.minimum(pos + 1, n - 1) * copies + state % copies
    matrix = sp.csr_array((np.r_[np.full(state.size, 0.3), np.full(state.size, 0.7)], (np.r_[state, state], np.r_[left, right])),
                          shape=(state.size, state.size))
    matrix.sum_duplicates()
    chain = markov_chain(matrix, pos == n - 1, pos == 0, 0)
    r = 3 / 7
    expected = (1 - r**pos) / (1 - r ** (n - 1))
    gs = solve_chain(chain, method="gauss-seidel", tolerance=1e-12)
    jac = solve_chain(chain, method="jacobi", tolerance=1e-12)
    np.testing.assert_allclose(gs.values, expected, atol=1e-9)
    assert gs.method == "gauss-seidel" and gs.residual < 1e-10
    assert gs.iterations < 0.75 * jac.iterations


def test_auto_switches_to_iterative_above_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    chain = random_chain(np.random.default_rng(4), 2000)
    small = solve_chain(chain)
    monkeypatch.setattr(markov, "DIRECT_LIMIT", 10)
    large = solve_chain(chain)
    assert small.method == "direct"
    assert large.method.startswith("bicgstab")
    assert large.residual < 1e-8
    np.testing.assert_allclose(large.values, small.values, atol=1e-8)


def test_hand_chain() -> None:
    # 0 -> 1 (1/2), 2 (1/2); 1 -> 0 (1/3), goal 3 (2/3); 2 bad; 3 goal and bad
    # x0 = x1 / 2, x1 = x0 / 3 + 2/3  =>  x0 = 2/5, x1 = 4/5
    matrix = sp.csr_array(np.array([
        [0, 0.5, 0.5, 0], [1 / 3, 0, 0, 2 / 3], [0, 0, 1, 0], [0, 0, 0, 1],
    ]))
    chain = markov_chain(matrix, np.array([0, 0, 0, 1], bool), np.array([0, 0, 1, 1], bool), 0)
    np.testing.assert_allclose(reach_probabilities(chain), [0.4, 0.8, 0.0, 1.0], atol=1e-12)


def test_rejects_games_and_bad_methods() -> None:
    matrix = sp.csr_array(np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]]))
    game = SparseGame(np.array([1, 1], np.int8), np.array([0, 2, 3]), matrix,
                      np.array([False, True]), np.array([False, False]), 0)
    with pytest.raises(SolvingError, match="state 0 has 2 choices"):
        reach_probabilities(game)
    chain = random_chain(np.random.default_rng(1), 5)
    with pytest.raises(SolvingError, match="unknown chain method 'lu'"):
        reach_probabilities(chain, method="lu")
