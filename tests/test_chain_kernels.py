"""The compiled chain solver (`symgame.solving.chain_kernels`) gives the numpy blocks' doubles, bit for bit.

`solve_chain(method="interval")` runs the in-place kernels; ``"interval-blocks"`` the same
interval iteration with the numpy `BellmanSystem` blocks. Every bound, sweep count, residual
and qualitative set must agree exactly: on random chains (some of whose rows sum to a double
above 1, so that the upper iterate rises once and the least upper iterate is kept apart),
on a slowly mixing chain (the verified guesses of a slow upper iterate) and on the lifted
chains of examples.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from symgame.solving import chain_kernels, markov_chain, solve_chain
from symgame.solving.sparse import SparseGame

pytestmark = pytest.mark.skipif(not chain_kernels.AVAILABLE, reason="numba is not installed")


def _random_chain(seed: int, n: int = 300) -> SparseGame:
    rng = np.random.default_rng(seed)
    size = 4
    cols = rng.integers(0, n, size=(n, size))
    weights = rng.integers(1, 9, size=(n, size)).astype(float)
    absorbing = rng.random(n) < 0.03
    cols[absorbing] = np.arange(n)[absorbing, None]
    weights /= weights.sum(axis=1, keepdims=True)
    matrix = sp.csr_array((weights.ravel(), cols.ravel(), np.arange(0, n * size + 1, size)), shape=(n, n))
    matrix.sum_duplicates()
    return markov_chain(matrix, rng.random(n) < 0.03, rng.random(n) < 0.03, 0)


def _same(chain: SparseGame, tolerance: float, at_initial: bool) -> None:
    a = solve_chain(chain, tolerance=tolerance, method="interval", at_initial=at_initial)
    b = solve_chain(chain, tolerance=tolerance, method="interval-blocks", at_initial=at_initial)
    assert a.method == b.method
    assert (a.iterations, a.upper_iterations) == (b.iterations, b.upper_iterations)
    assert np.array_equal(a.positive, b.positive) and np.array_equal(a.almost_sure, b.almost_sure)
    assert np.array_equal(a.values, b.values)
    assert np.array_equal(a.upper, b.upper)
    assert a.residual == b.residual


def _rises(chain: SparseGame) -> bool:
    """Whether some row's probabilities, summed in storage order, exceed 1 as a double."""
    m = chain.matrix
    for i in range(chain.n_states):  # a test helper on a small chain
        total = 0.0
        for p in m.data[m.indptr[i]:m.indptr[i + 1]]:
            total += p
        if total > 1.0:
            return True
    return False


@pytest.mark.parametrize("seed", range(12))
def test_random_chains_bit_for_bit(seed):
    chain = _random_chain(seed)
    _same(chain, 1e-6, True)
    _same(chain, 1e-10, False)


def test_some_random_chain_has_a_row_above_one():
    # the rising upper iterate (best kept apart) is exercised by the seeds above
    assert any(_rises(_random_chain(seed)) for seed in range(12))


def test_slow_chain_uses_verified_guesses_bit_for_bit():
    # a long ladder with heavy self-loops: the upper iterate from 1 is slow, guesses close the gap
    n = 60
    rows, cols, vals = [], [], []
    for i in range(n):
        if i in (0, 1):
            rows.append(i), cols.append(i), vals.append(1.0)
            continue
        rows += [i, i, i]
        cols += [i, i - 1, 0 if i % 7 else 1]
        vals += [0.995, 0.004, 0.001]
    matrix = sp.csr_array((vals, (rows, cols)), shape=(n, n))
    goal = np.zeros(n, bool)
    goal[1] = True
    bad = np.zeros(n, bool)
    bad[0] = True
    chain = markov_chain(matrix, goal, bad, n - 1)
    a = solve_chain(chain, tolerance=1e-6, method="interval", at_initial=True)
    assert a.iterations > a.upper_iterations  # guessing: the lower iterate ran on alone
    _same(chain, 1e-6, True)


@pytest.mark.parametrize("example", ["tiny_3x3.sg", "sc1_grid.sg", "sc5_corridor.sg"])
def test_lifted_chains_of_examples_bit_for_bit(example):
    from pathlib import Path

    from lang import load_file
    from symgame.explicit.engine import ExplicitEngine
    from symgame.progress import Progress
    from symgame.results import SolveOptions

    scenario = load_file(Path(__file__).parent.parent / "examples" / example, {})
    result = ExplicitEngine().solve(scenario, SolveOptions(mdp=False, naive=False), Progress(stream=None))
    _same(result.strategy.lifted.chain, 1e-6, True)


def test_coded_chain_is_solved_from_its_codes_bit_for_bit():
    # the lifted chain keeps uint16 codes; the kernels read them through the small table
    # without decoding, and give the doubles of the same chain with float64 data
    from pathlib import Path

    from lang import load_file
    from symgame.explicit.engine import ExplicitEngine
    from symgame.progress import Progress
    from symgame.results import SolveOptions
    from symgame.solving.markov import CodedChain

    # (a small example: the lifted chains of larger ones are compared with the numpy blocks above)
    scenario = load_file(Path(__file__).parent.parent / "examples" / "tiny_3x3.sg", {})
    result = ExplicitEngine().solve(scenario, SolveOptions(mdp=False, naive=False), Progress(stream=None))
    chain = result.strategy.lifted.chain
    assert isinstance(chain, CodedChain) and chain.coded.data.dtype == np.uint16
    assert result.lifted.transitions == chain.n_transitions == chain.coded.nnz
    assert not chain.decoded  # building, counting and solving never decoded it
    c = chain.coded
    plain = SparseGame(chain.player, chain.row_start, sp.csr_array((chain.table[c.data], c.indices, c.indptr),
                       shape=c.shape), chain.goal, chain.bad, chain.initial, chain.choice_label)
    a = solve_chain(chain, tolerance=1e-6, method="interval", at_initial=True)
    assert not chain.decoded
    b = solve_chain(plain, tolerance=1e-6, method="interval", at_initial=True)
    assert (a.iterations, a.upper_iterations, a.residual) == (b.iterations, b.upper_iterations, b.residual)
    assert np.array_equal(a.values, b.values) and np.array_equal(a.upper, b.upper)
    # everything else reads the decoded matrix: the same doubles as the plain chain's, kept
    m = chain.matrix
    assert chain.decoded and chain.matrix is m
    assert m.data.tobytes() == plain.matrix.data.tobytes() and np.array_equal(m.indices, plain.matrix.indices)
    assert chain.n_choices == chain.n_states
