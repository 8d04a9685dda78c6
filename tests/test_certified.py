"""Certified intervals (issue 11): every reported value is ``[lower, upper]`` with the true value inside.

* a game with end components, where the upper iterate from 1 without deflation never moves;
* exact rational values (`fractions.Fraction`, brute force over memoryless strategies, or a
  rational linear solve of a chain) inside the intervals of random games, MDPs and chains,
  and of the explicit engine's lifted chains;
* Storm's exact result on the exported MDP inside the MDP interval;
* the explicit and hybrid engines' intervals overlapping, each at most ``precision`` wide,
  on random worlds (2 by default, 100 more with every refinement in the slow run);
* the CLI: ``--precision``, the deprecated ``--tolerance``, intervals in text and JSON.
"""

from __future__ import annotations

import itertools
import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import worlds
from test_solving_games import make_game, random_game

from symgame.engines import get_engine
from symgame.explicit.engine import ExplicitEngine
from symgame.model import Refinement
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.solving import PLAYER1, PLAYER2, SparseGame, fix_strategies, solve_chain, solve_game
from symgame.solving.bellman import BellmanSystem
from symgame.solving.numeric import certified_game
from symgame.solving.qualitative import ChoiceGraph, almost_sure_attractor, positive_attractor

ROOT = Path(__file__).resolve().parent.parent


# ---------------------------------------------------------------------------------------
# exact rational values


def exact_chain_values(chain: SparseGame) -> list[Fraction]:
    """Return ``P [ !bad U goal ]`` of every state of a chain, in exact rationals of its float entries."""
    n = chain.n_states
    m = sp.csr_array(chain.matrix)
    graph = ChoiceGraph.of(chain)
    positive = positive_attractor(chain, graph).states
    one = almost_sure_attractor(chain, graph, positive).states
    undecided = [s for s in range(n) if positive[s] and not one[s]]
    index = {s: k for k, s in enumerate(undecided)}
    k = len(undecided)
    # (I - P_UU) x = b, Gauss-Jordan elimination over the rationals
    a = [[Fraction(int(i == j)) for j in range(k)] + [Fraction(0)] for i in range(k)]
    for i, s in enumerate(undecided):
        for e in range(m.indptr[s], m.indptr[s + 1]):
            t, p = int(m.indices[e]), Fraction(float(m.data[e]))
            if t in index:
                a[i][index[t]] -= p
            elif one[t]:
                a[i][k] += p
    for c in range(k):
        pivot = next(r for r in range(c, k) if a[r][c] != 0)
        a[c], a[pivot] = a[pivot], a[c]
        inv = 1 / a[c][c]
        a[c] = [v * inv for v in a[c]]
        for r in range(k):
            if r != c and a[r][c] != 0:
                f = a[r][c]
                a[r] = [x - f * y for x, y in zip(a[r], a[c])]
    values = [Fraction(int(one[s])) for s in range(n)]
    for s, i in index.items():
        values[s] = a[i][k]
    return values


def exact_game_values(game: SparseGame) -> list[Fraction]:
    """Return the exact value of every state: max over Player-1, min over Player-2 memoryless strategies."""
    starts = game.row_start
    options = [range(starts[s], starts[s + 1]) for s in range(game.n_states)]
    p1 = [s for s in range(game.n_states) if game.player[s] == PLAYER1]
    p2 = [s for s in range(game.n_states) if game.player[s] == PLAYER2]

    def strategies(states):
        for rows in itertools.product(*(options[s] for s in states)):
            sigma = np.full(game.n_states, -1, dtype=np.int64)
            sigma[states] = rows
            yield sigma

    best = None
    for s1 in strategies(p1):
        worst = None
        for s2 in strategies(p2):
            v = exact_chain_values(fix_strategies(game, s1, s2))
            worst = v if worst is None else [min(x, y) for x, y in zip(worst, v)]
        best = worst if best is None else [max(x, y) for x, y in zip(best, worst)]
    return best


def inside(value: Fraction, lower: float, upper: float) -> bool:
    """Return whether the exact ``value`` lies in ``[lower, upper]`` (compared exactly)."""
    return Fraction(lower) <= value <= Fraction(upper)


# ---------------------------------------------------------------------------------------
# end components


LOOP_GAME = dict(
    # 0 and 1: Player 1, can pass the play to each other forever, or leave (0.5 / 0.3 to goal);
    # 2: Player 2 at the entry: into the loop or to goal; 3 goal, 4 bad
    players=[PLAYER1, PLAYER1, PLAYER2, PLAYER1, PLAYER1],
    choices=[[{1: 1.0}, {3: 0.5, 4: 0.5}], [{0: 1.0}, {3: 0.3, 4: 0.7}], [{0: 1.0}, {3: 1.0}],
             [{3: 1.0}], [{4: 1.0}]],
    goal=[3], bad=[4], initial=2,
)


def test_upper_bound_converges_on_end_components() -> None:
    game = make_game(**LOOP_GAME)
    graph = ChoiceGraph.of(game)
    positive = positive_attractor(game, graph)
    one = almost_sure_attractor(game, graph, positive.states)
    states = np.flatnonzero(positive.states & ~one.states)
    system = BellmanSystem.build(game, states, one.states, graph)
    x = np.ones(states.size)
    for _ in range(1000):  # the plain operator from 1: the loop keeps 1 for ever
        x = system.apply(x)
    assert np.all(x == 1.0)
    for method in ("jacobi", "gauss-seidel"):
        sol = solve_game(game, precision=1e-9, method=method)
        assert sol.converged
        for s, exact in enumerate([0.5, 0.5, 0.5]):
            lo, hi = sol.interval(s)
            assert lo <= exact <= hi and hi - lo <= 1e-9
        assert sol.upper_iterations < 100


def test_mdp_end_component_without_exit_has_upper_zero() -> None:
    # state 0 (Player 1) loops with 1 or goes to 1, which loops for ever; value 0 is found by the
    # graph analysis, so the EC sits inside the undecided states only with an exit: 2 -> goal/0
    game = make_game(players=[PLAYER1] * 5,
                     choices=[[{1: 1.0}, {2: 1.0}], [{0: 1.0}], [{3: 0.25, 4: 0.75}, {0: 1.0}], [{3: 1.0}],
                              [{4: 1.0}]], goal=[3], bad=[4])
    sol = solve_game(game, precision=1e-12)
    assert sol.interval(0)[1] - 0.25 <= 1e-12 and sol.interval(0)[0] >= 0.25 - 1e-12


# ---------------------------------------------------------------------------------------
# exact values inside the intervals


@pytest.mark.parametrize("seed", range(12))
def test_random_game_intervals_contain_exact_value(seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    game = random_game(rng, max_states=7, max_pairs=24)
    exact = exact_game_values(game)
    precision = [1e-3, 1e-6, 1e-9][seed % 3]
    sol = solve_game(game, precision=precision, method="gauss-seidel" if seed % 2 else "jacobi")
    assert sol.converged
    for s in range(game.n_states):
        lo, hi = sol.interval(s)
        assert inside(exact[s], lo, hi), (s, exact[s], lo, hi)
        assert hi - lo <= precision
    certified = certified_game(game, precision=precision)
    assert inside(exact[game.initial], certified.lower, certified.upper)
    assert certified.upper - certified.lower <= precision
    # the lower end is what the strategy guarantees: its exact value against every reply
    fixed = exact_game_values(fix_strategies(game, player1=certified.strategy))
    assert fixed[game.initial] >= Fraction(certified.lower)
    if certified.evaluation is None:  # a guaranteeing strategy: the lower iterate everywhere
        assert all(fixed[s] >= Fraction(float(certified.run.values[s])) for s in range(game.n_states))


@pytest.mark.parametrize("seed", range(8))
def test_random_chain_intervals_contain_exact_value(seed: int) -> None:
    rng = np.random.default_rng(2000 + seed)
    game = random_game(rng, max_states=25)
    first = game.row_start[:-1].copy()
    chain = fix_strategies(game, first, first)
    exact = exact_chain_values(chain)
    sol = solve_chain(chain, tolerance=1e-8, method="interval")
    for s in range(chain.n_states):
        lo, hi = sol.interval(s)
        assert inside(exact[s], lo, hi) and hi - lo <= 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tiny_3x3.sg"])
def test_lifted_and_naive_intervals_contain_exact_value(name: str) -> None:
    import lang

    path = ROOT / "examples" / name
    if not path.exists():
        pytest.fail(f"example {name} missing")
    scenario = lang.load_file(str(path), {})
    r = ExplicitEngine().solve(scenario, SolveOptions(precision=1e-6), silent())
    lifted = r.strategy.lifted.chain
    assert inside(exact_chain_values(lifted)[lifted.initial], r.lifted.lower, r.lifted.upper)
    assert r.lifted.upper - r.lifted.lower <= 1e-6
    assert r.game.upper - r.game.lower <= 1e-6
    assert r.game.lower <= r.lifted.upper and r.lifted.lower <= r.mdp.upper


@pytest.mark.parametrize("name", ["sc1-3x3", pytest.param("obstacle-camera-4x4", marks=pytest.mark.slow)])
def test_mdp_interval_contains_storm_exact(name: str) -> None:
    from test_export_prism import SCENARIOS
    from test_storm_oracle import MDP_PROPERTY, storm_model

    import stormpy
    from symgame.export.prism import export

    scenario = SCENARIOS[name]
    r = ExplicitEngine().solve(scenario, SolveOptions(precision=1e-7, naive=False), silent())
    model, props = storm_model(export(scenario, "prism-mdp", SolveOptions()), MDP_PROPERTY, exact=True)
    result = stormpy.model_checking(model, props[0], environment=stormpy.environments.exact(),
                                    only_initial_states=True)
    exact = Fraction(str(result.get_value(model.initial_states[0])))
    assert inside(exact, r.mdp.lower, r.mdp.upper), (name, exact, r.mdp.lower, r.mdp.upper)
    assert r.mdp.upper - r.mdp.lower <= 1e-7


# ---------------------------------------------------------------------------------------
# engines


def _overlap(a, b, precision: float) -> None:
    for model in ("game", "lifted", "mdp", "naive"):
        x, y = getattr(a, model), getattr(b, model)
        assert x.upper - x.lower <= precision and y.upper - y.lower <= precision, model
        if model != "lifted":  # each engine lifts its own strategy
            assert x.lower <= y.upper + 1e-12 and y.lower <= x.upper + 1e-12, model
    for r in (a, b):  # a lifted interval lies between the game's lower and the MDP's upper bound
        assert r.game.lower <= r.lifted.upper + 1e-12 and r.lifted.lower <= r.mdp.upper + 1e-12


def _engines_overlap(scenario, refinement: Refinement, precision: float = 1e-6, history_cap: int | None = None) -> None:
    opts = SolveOptions(refinement=refinement, precision=precision, history_cap=history_cap)
    _overlap(get_engine("explicit").solve(scenario, opts, silent()), get_engine("hybrid").solve(scenario, opts, silent()),
             precision)


@settings(max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_engine_intervals_overlap_on_random_worlds(scenario) -> None:
    _engines_overlap(scenario, Refinement.ONE_STEP)


@pytest.mark.slow
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.sampled_from([Refinement.NONE, Refinement.ONE_STEP, Refinement.COMPONENTS,
                                  Refinement.MULTI_STEP]), st.integers(1, 3))
def test_engine_intervals_overlap_on_many_random_worlds(scenario, refinement, cap) -> None:
    # Uncapped, the multi-step history of two movers (last-seen cell and age of each) makes
    # games of hundreds of thousands of states even on these small grids: on an empty 3 x 4
    # grid with view 1, 402,949 game states, 20 s in the explicit engine and 377 s in the
    # hybrid one (2026-12-18, loaded machine), so the test ran for over half an hour and, as
    # Hypothesis replays a failing example, outlived pytest-timeout. Two movers get a cap of
    # 1-3, as in the refinement tests.
    history_cap = cap if refinement is Refinement.MULTI_STEP and len(scenario.movers) > 1 else None
    _engines_overlap(scenario, refinement, history_cap=history_cap)


# ---------------------------------------------------------------------------------------
# command line


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    from symgame.cli import main

    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


TINY = str(ROOT / "examples" / "tiny_3x3.sg")


def test_cli_precision_text_and_json(capsys) -> None:
    # the command of docs/certified.md
    code, out, err = _cli(capsys, "solve", TINY, "--precision", "1e-4", "-q")
    assert code == 0, err
    game = next(line for line in out.splitlines() if line.startswith("game "))
    lo, hi = (float(v) for v in game.split("[")[1].split("]")[0].split(","))
    assert 0 < hi - lo <= 1e-4 + 2e-7
    assert "interval iteration" in out and "game.lower <= lifted.upper" in out
    code, out, _ = _cli(capsys, "solve", TINY, "--precision", "1e-4", "--json", "-q")
    doc = json.loads(out)
    for model in ("game", "lifted", "mdp", "naive"):
        m = doc[model]
        assert m["lower"] <= m["upper"] <= m["lower"] + 1e-4
    assert doc["game"]["value"] == doc["game"]["lower"] and doc["lifted"]["value"] == doc["lifted"]["lower"]
    assert doc["mdp"]["value"] == doc["mdp"]["upper"]
    code, old, err = _cli(capsys, "solve", TINY, "--tolerance", "1e-4", "--json", "-q")
    assert code == 0 and "deprecated" in err
    assert json.loads(old)["game"]["lower"] == doc["game"]["lower"]


@pytest.mark.parametrize("args", [("--precision", "0"), ("--precision", "nan"), ("--precision", "2"),
                                  ("--precision", "1e-3", "--tolerance", "1e-3")])
def test_cli_bad_precision_exits_2(args, capsys) -> None:
    code, _, err = _cli(capsys, "solve", TINY, *args, "-q")
    assert code == 2
    assert "Traceback" not in err and ("precision" in err or "tolerance" in err)


def test_symbolic_models_are_certified() -> None:
    from test_export_prism import make

    from symgame.explicit.mdp import build_fixed_policy_chain
    from symgame.world import build_world
    from symgame.world.routes import naive_actions

    scenario = make(3, 2, view_range=1)
    opts = SolveOptions(precision=1e-7)
    sym = get_engine("symbolic").solve(scenario, opts, silent())
    world = build_world(scenario)
    naive = build_fixed_policy_chain(world, naive_actions(world)).game
    exact = exact_chain_values(naive)[naive.initial]
    assert inside(exact, sym.naive.lower, sym.naive.upper) and sym.naive.upper - sym.naive.lower <= 1e-7
    assert sym.lifted.upper - sym.lifted.lower <= 1e-7
    # the game and the MDP too, by a lower and an upper ADD (issue 11 item 5)
    exp = ExplicitEngine().solve(scenario, opts, silent())
    for name in ("game", "mdp"):
        s, e = getattr(sym, name), getattr(exp, name)
        assert s.upper is not None and s.upper - s.lower <= 1e-7, name
        assert s.lower <= e.upper + 1e-12 and e.lower <= s.upper + 1e-12, name
    assert sym.game.lower <= sym.lifted.upper + 1e-12 and sym.lifted.lower <= sym.mdp.upper + 1e-12
    assert not any("not certified" in c for c in sym.checks)


def test_bench_table_shows_widths_and_sweeps(capsys) -> None:
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location("bench_run", ROOT / "bench" / "run.py")
    bench = importlib.util.module_from_spec(spec)
    sys.modules["bench_run"] = bench  # its dataclasses look their module up
    spec.loader.exec_module(bench)
    code, out, err = _cli(capsys, "solve", TINY, "--precision", "1e-4", "--json", "-q", "--no-naive", "--no-mdp")
    doc = json.loads(out)
    text = bench.table([bench.Run("explicit", 3, True, 1.0, 10.0, doc)], [])
    row = next(line for line in text.splitlines() if line.startswith("| 3 |")).split("|")
    header = [c.strip() for c in text.splitlines()[0].split("|")]
    g = doc["game"]
    assert row[header.index("game width")].strip() == f"{g['upper'] - g['lower']:.1e}"
    assert row[header.index("game sweeps L / U")].strip() == f"{g['iterations']} / {g['upper_iterations']}"
    assert row[header.index("lifted sweeps L / U")].strip() == (f"{doc['lifted']['iterations']} / "
                                                                 f"{doc['lifted']['upper_iterations']}")
