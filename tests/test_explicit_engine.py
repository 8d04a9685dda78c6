"""The explicit engine end to end: bound relations, refinement, ties.

The relations are those of SEMANTICS.md section 8 (game <= lifted <= MDP) and section 7 (a
refinement never lowers the game value; a camera never lowers it). The known values of
section 5 and the literal reference game are checked for every engine by the engine
contract (tests/engine_contract.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import worlds

from symgame.explicit.engine import ExplicitEngine
from symgame.world.routes import naive_actions
from symgame.explicit.mdp import build_world_mdp
from symgame.model import Heading, Mover, Refinement, Robot, Scenario
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.world import build_world

TOL = 1e-6


def sc1(width: int, height: int, view: int = 3, cameras=frozenset(), movers=None) -> Scenario:
    """Return SC1 of SEMANTICS.md section 5 on a ``width`` x ``height`` grid."""
    goal = (width - 1, height - 1)
    return Scenario(width=width, height=height, obstacles=frozenset(),
                    robot=Robot((0, 0), Heading.E, frozenset({goal})),
                    movers=movers or (Mover("VC", goal),), view_range=view, cameras=frozenset(cameras))


def solve(scenario: Scenario, refinement=Refinement.ONE_STEP, **kw):
    # values are compared to 1e-6 with numbers rounded to 6 decimals: certify them tighter
    kw.setdefault("precision", 1e-8)
    return ExplicitEngine().solve(scenario, SolveOptions(refinement=refinement, **kw), silent())


def test_mdp_rows_are_distributions_and_absorbing_states_loop():
    w = build_world(sc1(4, 4))
    m = build_world_mdp(w).game
    m.check()
    stop = np.flatnonzero(m.goal | m.bad)
    assert np.all(np.diff(m.row_start)[stop] == 1)
    rows = m.row_start[stop]
    assert np.all(m.matrix[rows, stop] == 1.0)


def test_partial_observability_separates_the_bounds():
    r = solve(sc1(6, 6, view=1))
    assert r.game.value < r.mdp.value - 1e-3  # the abstraction loses information here
    assert r.game.value <= r.lifted.value + TOL <= r.mdp.value + 2 * TOL
    assert r.naive.value <= r.mdp.value + TOL


def test_one_step_refinement_never_lowers_the_value_and_can_raise_it():
    s = sc1(6, 6, view=1)
    coarse, fine = solve(s, Refinement.NONE), solve(s, Refinement.ONE_STEP)
    assert fine.game.value >= coarse.game.value - TOL
    assert fine.game.value > coarse.game.value + 1e-4
    assert fine.lifted.value >= fine.game.value - TOL


def test_two_movers_bounds_hold():
    s = sc1(4, 4, view=1, movers=(Mover("A", (3, 3)), Mover("B", (0, 3))))
    r = solve(s)
    assert 0 < r.game.value <= r.lifted.value + TOL <= r.mdp.value + 2 * TOL
    assert r.mdp.value < solve(sc1(4, 4, view=1)).mdp.value  # a second mover makes it harder


def test_goal_reachable_with_certainty_yields_a_strategy_that_reaches_it():
    # The mover sits in a walled pocket with a camera on it: it never moves and is always
    # seen, so every state has value 1, including states where turning in place forever
    # would keep the (fixpoint) value 1 but never reach the goal. The strategy must progress.
    obstacles = frozenset({(4, 0), (5, 1)})
    s = Scenario(width=6, height=6, obstacles=obstacles,
                 robot=Robot((0, 0), Heading.N, frozenset({(5, 5)})),
                 movers=(Mover("VC", (5, 0)),), view_range=1, cameras=frozenset({(5, 0)}))
    r = solve(s)
    assert r.game.value == pytest.approx(1.0, abs=1e-12)
    assert r.lifted.value == pytest.approx(1.0, abs=1e-9)


def test_naive_route_is_a_shortest_route():
    w = build_world(sc1(5, 4))
    act = naive_actions(w)
    # follow the naive actions from the start: reaches the goal in the BFS distance (7 moves:
    # 4 east, 1 turn, 3 south... from facing E: 4 fwd + right + 3 fwd = 8 movements)
    p, steps = w.robot.initial, 0
    while not w.robot.goal[p]:
        p = w.robot.succ[p, act[p]]
        steps += 1
        assert steps < 100
    assert steps == 8


def test_observation_strategy_covers_reachable_decisions():
    s = sc1(5, 5, view=1)
    r = solve(s, lift=False, mdp=False, naive=False)
    table = r.strategy.observation_table().table
    assert table  # decisions exist
    robot0 = (0, 0, "E")
    assert (robot0, ("far",)) in table  # the mover starts out of view
    assert set(table.values()) <= {"fwd", "left", "right"}


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.data())
def test_bounds_refinement_and_cameras_on_random_worlds(scenario, data):
    coarse = solve(scenario, Refinement.NONE)
    fine = solve(scenario, Refinement.ONE_STEP)
    for r in (coarse, fine):
        assert r.game.value <= r.lifted.value + TOL
        assert r.lifted.value <= r.mdp.value + TOL
        assert r.naive.value <= r.mdp.value + TOL
    assert fine.game.value >= coarse.game.value - TOL
    assert fine.mdp.value == pytest.approx(coarse.mdp.value, abs=1e-9)
    # adding a camera never lowers the game value (SEMANTICS.md section 7, graph refinement)
    free = [(x, y) for y in range(scenario.height) for x in range(scenario.width) if scenario.is_free((x, y))]
    extra = data.draw(st.sampled_from(free))
    with_camera = Scenario(**{**scenario.__dict__, "cameras": scenario.cameras | {extra}})
    assert solve(with_camera, Refinement.ONE_STEP, lift=False, mdp=False, naive=False).game.value >= fine.game.value - TOL
