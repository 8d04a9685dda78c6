"""The compiled graph searches of the game solver against their numpy versions.

* `symgame.solving.graph_kernels.attractor_layers` gives the ranks of the numpy
  `attractor` to the last entry (with ``blocked``, ``allowed`` and Player 2's attractor);
* `strong_components` gives scipy's partition, and `end_components` the same MECs and
  staying rows either way;
* `compact_codes` decodes every double bit for bit (also -0.0, and more than 256 values);
* the graph analysis handed from `solve_game` to `guaranteeing_strategy` and the lazily read
  strategies give what recomputing them gives;
* the searches are chosen by ``SYMGAME_GRAPH``; an unknown name is an error.

numba is the optional ``fast`` extra (also in the ``test`` extra); without it the compiled
cases skip.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from test_solving_games import random_game

from symgame.solving import solve_game
from symgame.solving.bellman import BellmanSystem
from symgame.solving.interval import closed_rows, end_components, strong_components
from symgame.solving.kernels import compact_codes
from symgame.solving.qualitative import (
    GRAPH_ENV,
    ChoiceGraph,
    almost_sure_attractor,
    attractor,
    compiled_graph_kernels,
    positive_attractor,
)
from symgame.solving.strategy import guaranteeing_strategy, optimal_strategies

numba = pytest.importorskip("numba")


def _both(monkeypatch: pytest.MonkeyPatch, run):
    monkeypatch.setenv(GRAPH_ENV, "numpy")
    a = run()
    monkeypatch.setenv(GRAPH_ENV, "numba")
    b = run()
    return a, b


@pytest.mark.parametrize("seed", range(30))
def test_compiled_attractor_gives_the_numpy_ranks(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(seed)
    game = random_game(rng, max_states=40, max_pairs=10**6)
    graph = ChoiceGraph.of(game)
    n = game.n_states
    target = rng.random(n) < 0.2
    blocked = rng.random(n) < 0.2
    allowed = rng.random(graph.n_choices) < 0.7
    for kwargs in ({}, {"blocked": blocked}, {"allowed": allowed}, {"blocked": blocked, "allowed": allowed},
                   {"existential": ~graph.existential}):
        a, b = _both(monkeypatch, lambda: attractor(graph, target, **kwargs))
        np.testing.assert_array_equal(a, b)
        assert b.dtype == np.int64
    a, b = _both(monkeypatch, lambda: almost_sure_attractor(game, graph).ranks)
    np.testing.assert_array_equal(a, b)


def _canonical(label: np.ndarray) -> np.ndarray:
    """Return component labels renumbered by first appearance (equal partitions give equal arrays)."""
    _, first, inverse = np.unique(label, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))
    return order[inverse]


@pytest.mark.parametrize("seed", range(20))
def test_compiled_components_are_scipys(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 300))
    m = int(rng.integers(0, 3 * n))
    source = np.sort(rng.integers(0, n, size=m)).astype(np.int32)
    target = rng.integers(0, n, size=m).astype(np.int32)
    graph = sp.csr_array((np.ones(m, dtype=np.int8), (source, target)), shape=(n, n))
    expected = connected_components(graph, directed=True, connection="strong")[1]
    monkeypatch.setenv(GRAPH_ENV, "numba")
    got = strong_components(n, source, target)
    np.testing.assert_array_equal(_canonical(got), _canonical(expected))


def test_a_long_cycle_and_a_long_path_need_no_recursion(monkeypatch: pytest.MonkeyPatch) -> None:
    n = 200_000
    monkeypatch.setenv(GRAPH_ENV, "numba")
    source = np.arange(n, dtype=np.int32)
    cycle = strong_components(n, source, np.roll(source, -1))
    assert np.unique(cycle).size == 1
    path = strong_components(n, source[:-1], source[1:])
    assert np.unique(path).size == n


@pytest.mark.parametrize("seed", range(20))
def test_end_components_are_the_same_either_way(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    game = random_game(np.random.default_rng(200 + seed), max_states=40, max_pairs=10**6)
    graph = ChoiceGraph.of(game)
    positive = positive_attractor(game, graph)
    one = almost_sure_attractor(game, graph, positive.states).states
    undecided = positive.states & ~one
    states = np.flatnonzero(undecided)
    if states.size == 0:
        return
    system = BellmanSystem.build(game, states, one, graph)
    closed = closed_rows(graph, states, undecided)
    (mec_a, stay_a), (mec_b, stay_b) = _both(monkeypatch, lambda: end_components(system, closed))
    np.testing.assert_array_equal(stay_a, stay_b)
    np.testing.assert_array_equal(mec_a >= 0, mec_b >= 0)
    inside = mec_a >= 0
    np.testing.assert_array_equal(_canonical(mec_a[inside]), _canonical(mec_b[inside]))


def test_compact_codes_decode_every_double_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    few = rng.choice(np.array([0.0, -0.0, 0.25, 1 / 3, 2 / 3, 1.0]), size=100_000)
    few[12345] = 0.1  # a value the sample may not see
    for values in (few, rng.random(5_000), np.zeros(0), np.array([-0.0])):
        codes, table = compact_codes(values)
        np.testing.assert_array_equal(table[codes].view(np.uint64), values.view(np.uint64))
    assert compact_codes(few)[0].dtype == np.uint8
    assert compact_codes(rng.random(5_000))[0].dtype == np.uint16


@pytest.mark.parametrize("seed", range(15))
def test_reused_analysis_gives_the_recomputed_strategies(seed: int) -> None:
    game = random_game(np.random.default_rng(300 + seed))
    sol = solve_game(game, precision=1e-6, method="gauss-seidel")
    p1, p2 = optimal_strategies(game, sol.values, sol.positive, sol.almost_sure, 1e-6)
    np.testing.assert_array_equal(sol.player1_strategy, p1)
    np.testing.assert_array_equal(sol.player2_strategy, p2)
    a = sol.analysis
    fresh = guaranteeing_strategy(game, sol.values, sol.positive, sol.almost_sure, 1e-6)
    reused = guaranteeing_strategy(game, sol.values, sol.positive, sol.almost_sure, 1e-6,
                                   almost_sure_ranks=a.almost_sure_ranks, graph=a.graph)
    assert (fresh is None) == (reused is None)
    if fresh is not None:
        np.testing.assert_array_equal(fresh, reused)


def test_the_searches_come_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(GRAPH_ENV, raising=False)
    assert compiled_graph_kernels(10) is None  # auto: small graphs keep numpy (no numba import)
    assert compiled_graph_kernels(10**7) is not None
    monkeypatch.setenv(GRAPH_ENV, "numpy")
    assert compiled_graph_kernels(10**7) is None
    monkeypatch.setenv(GRAPH_ENV, "numba")
    assert compiled_graph_kernels(10) is not None
    monkeypatch.setenv(GRAPH_ENV, "fortran")
    with pytest.raises(ValueError, match="auto, numba, numpy"):
        compiled_graph_kernels(10)
