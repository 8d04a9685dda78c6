"""The three engines agree: symbolic == hybrid == explicit (issue "symbolic engine", part 6).

Counts exactly (states, Player-1/Player-2 states, choices, transitions of every model),
values to 1e-6: game, lifted (each engine lifts its own strategy), MDP and naive. The
pure MTBDD engine is slow when values do not compress, so it runs without the MDP here;
the engine contract (tests/engine_contract.py) runs it with every model on the smallest
worlds.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

import lang
from symgame.engines import get_engine
from symgame.model import Heading, Mover, Refinement, Robot, Scenario
from symgame.progress import silent
from symgame.results import SolveOptions
from strategies import worlds

ROOT = Path(__file__).resolve().parent.parent
TOL = 1e-6
TINY = {"W": 4, "H": 4, "N": 6, "L": 5}


def _solve(name: str, scenario: Scenario, refinement: Refinement, mdp: bool = True):
    opts = SolveOptions(refinement=refinement, mdp=mdp, tolerance=1e-9)
    return get_engine(name).solve(scenario, opts, silent())


def _assert_same(a, b) -> None:
    for model in ("game", "lifted", "mdp", "naive"):
        x, y = getattr(a, model), getattr(b, model)
        if x is None or y is None:
            assert x is None and y is None, model
            continue
        assert x.value == pytest.approx(y.value, abs=TOL), model
        if model != "lifted":  # each engine lifts its own (equally optimal) strategy
            assert (x.states, x.choices, x.transitions) == (y.states, y.choices, y.transitions), model
    for key in ("player1_states", "player2_states"):
        assert a.game.details[key] == b.game.details[key]


def _example(name: str) -> Scenario:
    path = ROOT / "examples" / name
    names = {n for n, _ in lang.load_file(path).constants}
    return lang.load_file(path, {k: v for k, v in TINY.items() if k in names})


SMALL_EXAMPLES = ["tiny_3x3.sg", "sc1_grid.sg", "sc2_cross.sg", "sc5_corridor.sg"]


@pytest.mark.parametrize("name", SMALL_EXAMPLES)
@pytest.mark.parametrize("refinement", [Refinement.NONE, Refinement.ONE_STEP])
def test_hybrid_equals_explicit_on_examples(name, refinement):
    s = _example(name)
    _assert_same(_solve("hybrid", s, refinement), _solve("explicit", s, refinement))


@pytest.mark.parametrize("name", ["sc4_rooms.sg", "sc4_rooms_cameras.sg"])
def test_hybrid_equals_explicit_on_the_two_rooms(name):
    s = lang.load_file(ROOT / "examples" / name)
    _assert_same(_solve("hybrid", s, Refinement.ONE_STEP, mdp=False), _solve("explicit", s, Refinement.ONE_STEP, mdp=False))


@pytest.mark.parametrize("name", ["sc1_grid.sg", "sc5_corridor.sg"])
def test_symbolic_equals_explicit_game_and_lifting(name):
    s = _example(name)
    _assert_same(_solve("symbolic", s, Refinement.ONE_STEP, mdp=False),
                 _solve("explicit", s, Refinement.ONE_STEP, mdp=False))


def test_symbolic_with_two_movers_and_a_camera():
    s = Scenario(width=3, height=3, obstacles=frozenset({(1, 1)}), robot=Robot((0, 0), Heading.E, frozenset({(2, 2)})),
                 movers=(Mover("A", (2, 2)), Mover("B", (2, 0))), view_range=1, cameras=frozenset({(0, 2)}))
    _assert_same(_solve("symbolic", s, Refinement.ONE_STEP, mdp=False),
                 _solve("explicit", s, Refinement.ONE_STEP, mdp=False))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_three_engines_agree_on_random_worlds(scenario):
    explicit = _solve("explicit", scenario, Refinement.ONE_STEP, mdp=False)
    _assert_same(_solve("hybrid", scenario, Refinement.ONE_STEP, mdp=False), explicit)
    if scenario.free_cell_count <= 9 and len(scenario.movers) == 1:
        _assert_same(_solve("symbolic", scenario, Refinement.ONE_STEP, mdp=False), explicit)
