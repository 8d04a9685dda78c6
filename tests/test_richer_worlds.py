"""Every issue-14 parameter at once (docs/semantics.md section 10): engines, bounds and Storm.

The worlds come from the shared `strategies.worlds` with all of its issue-14 options on:
a movement model per mover (10.1), R's movement and slip (10.2), a view shape and a field
of view (10.3), so a compass robot with a field of view, a chaser seen through a forward
sensor or a slipping robot among staying movers are all drawn. On each:

* explicit == symbolic == hybrid: every count exactly, every value to 1e-6;
* the soundness chain game <= lifted <= MDP;
* Storm (an independent front end, model builder and solver) gives the explicit engine's MDP
  value on the exported MDP and POMDP (as an MDP) and its lifted value on the exported
  lifted chain.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import worlds

stormpy = pytest.importorskip("stormpy")

from test_storm_oracle import assert_storm_agrees

from symgame.engines import get_engine
from symgame.model import Refinement, Scenario
from symgame.progress import silent
from symgame.results import SolveOptions

TOL = 1e-6
ALL_NEW = {"mover_models": True, "robot_moves": True, "sensors": True}


def _solve(engine: str, scenario: Scenario, refinement: Refinement, history_cap: int | None = None):
    opts = SolveOptions(refinement=refinement, naive=False, precision=1e-9, history_cap=history_cap)
    return get_engine(engine).solve(scenario, opts, silent())


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(max_side=3, movers=2, several_movers_up_to=6, **ALL_NEW),
       st.sampled_from([r for r in Refinement if r is not Refinement.REGIONS]), st.integers(1, 3))
def test_three_engines_agree_with_every_new_parameter(scenario, refinement, cap):
    # Uncapped, the multi-step history of two movers multiplies the game by every last-seen
    # cell and age of each (hundreds of thousands of states on a 3x3 grid, minutes in the
    # symbolic engine); two movers get a small cap, as in test_certified.py.
    history_cap = cap if refinement is Refinement.MULTI_STEP and len(scenario.movers) > 1 else None
    ref = _solve("explicit", scenario, refinement, history_cap)
    for name in ("symbolic", "hybrid"):
        other = _solve(name, scenario, refinement, history_cap)
        for model in ("game", "lifted", "mdp"):
            a, b = getattr(ref, model), getattr(other, model)
            assert (a.states, a.transitions) == (b.states, b.transitions), (name, model)
            assert a.value == pytest.approx(b.value, abs=TOL), (name, model)
        assert ref.game.details["player1_states"] == other.game.details["player1_states"]
    assert ref.game.value <= ref.lifted.value + TOL
    assert ref.lifted.value <= ref.mdp.value + TOL


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(max_side=4, movers=1, **ALL_NEW),
       st.sampled_from([Refinement.NONE, Refinement.ONE_STEP, Refinement.MULTI_STEP, Refinement.COMPONENTS]))
def test_game_below_lifted_below_mdp_with_every_new_parameter(scenario, refinement):
    r = _solve("explicit", scenario, refinement)
    assert r.game.value <= r.lifted.value + TOL
    assert r.lifted.value <= r.mdp.value + TOL


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(max_side=4, ends="random", movers=1, **ALL_NEW))
def test_storm_agrees_with_every_new_parameter(scenario):
    assert_storm_agrees(scenario)
