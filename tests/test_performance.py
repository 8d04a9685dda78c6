"""The memory- and time-saving paths of the numeric kernels change no result (docs/performance.md).

* `Sweeper.sweep` without measuring the change leaves exactly the iterate of a measured sweep;
* `explore_chain` fills its CSR arrays layer by layer with the same entries as `explore`;
* the lifted-chain solve drops the graph before iterating and still gives intervals that
  contain the exact value;
* bench/phases.py (the command of docs/performance.md) reports every phase with its memory.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_certified import exact_game_values, inside
from test_solving_games import random_game

from symgame.explicit.explore import explore, explore_chain
from symgame.explicit.explore import Entries
from symgame.solving import fix_strategies, solve_game
from symgame.solving.bellman import BellmanSystem, layer_bounds
from symgame.solving.interval import Sweeper
from symgame.solving.markov import certify_chain
from symgame.solving.qualitative import ChoiceGraph, attractor, failing_states

ROOT = Path(__file__).resolve().parent.parent


def _system(seed: int) -> tuple[BellmanSystem, np.ndarray]:
    """A Bellman system on the undecided states of a random game, with attractor-layer blocks."""
    rng = np.random.default_rng(seed)
    game = random_game(rng, max_states=30)
    graph = ChoiceGraph.of(game)
    ranks = attractor(graph, np.asarray(game.goal, bool), blocked=failing_states(game))
    states = np.flatnonzero(ranks > 0)
    states = states[np.argsort(ranks[states], kind="stable")]
    one = np.asarray(game.goal, bool)
    return BellmanSystem.build(game, states, one, graph), layer_bounds(ranks[states])


@pytest.mark.parametrize("seed", range(6))
def test_unmeasured_sweep_gives_the_same_iterate(seed: int) -> None:
    system, bounds = _system(seed)
    assert system.states.size > 0  # every seed of this range has undecided states
    for blocks in (bounds, None):
        measured = Sweeper.start(system, blocks, 1.0)
        quiet = Sweeper.start(system, blocks, 1.0)
        for _ in range(5):
            change = measured.sweep()
            assert quiet.sweep(measure=False) == 0.0
            np.testing.assert_array_equal(measured.x, quiet.x)
        assert change >= 0.0


def _walk(keys: np.ndarray) -> Entries:
    """A chain on 0..39: k -> (k+1) % 40 w.p. 1/3, (3k) % 40 w.p. 2/3 (split over layers)."""
    src = np.concatenate([np.arange(keys.size)] * 2)
    dst = np.concatenate([(keys + 1) % 40, (3 * keys) % 40])
    prob = np.concatenate([np.full(keys.size, 1 / 3), np.full(keys.size, 2 / 3)])
    return Entries(src, np.zeros(src.size, np.int64), np.zeros(src.size, np.int64), dst, prob)


def test_explore_chain_matches_explore() -> None:
    init = np.array([5])
    ch = explore_chain(init, _walk, 40)
    ex = explore(init, _walk, 40)
    np.testing.assert_array_equal(ch.keys, ex.keys)
    assert ch.indices.dtype == np.int32 and ch.indptr[-1] == ch.indices.size == ex.entries.dst.size
    for s in range(ch.keys.size):
        row = slice(ch.indptr[s], ch.indptr[s + 1])
        mine = sorted(zip(ch.indices[row].tolist(), ch.data[row].tolist()))
        pick = ex.entries.src == s
        theirs = sorted(zip(ex.entries.dst[pick].tolist(), ex.entries.prob[pick].tolist()))
        assert mine == theirs


@pytest.mark.parametrize("seed", range(4))
def test_certified_chain_still_contains_the_exact_value(seed: int) -> None:
    rng = np.random.default_rng(3000 + seed)
    game = random_game(rng, max_states=25)
    first = game.row_start[:-1].copy()
    chain = fix_strategies(game, first, first)
    exact = exact_game_values(chain)
    sol = certify_chain(chain, 1e-7)
    lo, hi = sol.interval(chain.initial)
    assert inside(exact[chain.initial], lo, hi) and hi - lo <= 1e-7


@pytest.mark.parametrize("seed", range(4))
def test_game_with_sparse_measuring_stays_sound(seed: int) -> None:
    rng = np.random.default_rng(4000 + seed)
    game = random_game(rng, max_states=7, max_pairs=24)
    exact = exact_game_values(game)
    sol = solve_game(game, precision=1e-9, method="gauss-seidel")
    for s in range(game.n_states):
        lo, hi = sol.interval(s)
        assert inside(exact[s], lo, hi) and hi - lo <= 1e-9


def test_phases_bench_reports_every_phase() -> None:
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "phases.py"), "--size", "6", "--json"],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert set(doc["phases"]) == {"world", "build game", "solve game", "build lifted", "solve lifted"}
    assert doc["game_states"] > 0 and doc["lifted_states"] > 0
    for phase in doc["phases"].values():
        assert phase["seconds"] >= 0 and phase["peak_mb"] >= phase["end_mb"] > 0
    assert doc["peak_mb"] == max(p["peak_mb"] for p in doc["phases"].values())
    table = subprocess.run([sys.executable, str(ROOT / "bench" / "phases.py"), "--size", "5", "--profile", "3"],
                           capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert table.returncode == 0, table.stderr
    assert "bytes per game state" in table.stdout
    for name in doc["phases"]:
        assert f"--- {name} ---" in table.stdout and "tottime" in table.stdout
