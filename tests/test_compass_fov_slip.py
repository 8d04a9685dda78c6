"""A compass robot with a field of view below 360 degrees that slips (docs/semantics.md 10.2, 10.3).

Such a robot turns to the chosen direction in both outcomes of a move, so its slip changes
what it sees: a far mover may appear, or a visible one be lost, in the slip outcome too. In
the abstract game Player 2's choice of a far mover's cell decides what both outcomes
reveal. The tests:

* the explicit game against the literal per-state reference `oracle_game` (which applies
  each action's distribution, slip included, to each concrete state), counts and values;
* explicit == symbolic == hybrid (counts exactly, values to 1e-6), on a small fixed world
  and on random worlds: the game, the MDP and the lifted chain in all three (the symbolic
  engine breaks ties between equally good actions as the explicit one does: its strategy
  fixpoints are layered by the explicit engine's Player-2 states, docs/symbolic.md "Ties";
  tests/test_strategy_tie_layers.py);
* the soundness chain game <= lifted <= MDP;
* Storm on the exported MDP and on the exported lifted chains;
* ``slip 0`` is the robot without slip, bit for bit, in every engine;
* the example ``examples/warehouse_camera_slip.sg`` and its values in examples/README.md.
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from strategies import worlds

import lang
from explicit_checks import assert_matches_oracle, explicit_bounds as _bounds
from oracle_game import build_oracle
from symgame.engines import get_engine
from symgame.explicit.game import build_abstract_game
from symgame.model import Movement, Refinement, Scenario
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.solving import solve_game
from symgame.world import build_world
from symgame.world.cells import cell_tables

ROOT = Path(__file__).resolve().parents[1]
TOL = 1e-6
SMALL = ("grid 3 x 3; obstacle (1, 1); robot at (0, 0) facing S moves compass{slip}; goal (2, 2); "
         "mover V at (2, 0); camera (1, 2); view 2 diamond fov {fov};")


def _small(fov: int, slip: str = " slip 1/4") -> Scenario:
    return lang.load_string(SMALL.format(slip=slip, fov=fov))


def _solve(engine: str, scenario: Scenario, refinement: Refinement):
    opts = SolveOptions(refinement=refinement, naive=False, precision=1e-9)
    return get_engine(engine).solve(scenario, opts, silent())


def test_the_slip_turns_the_robot_and_is_a_step_of_its_view():
    w = build_world(_small(90))
    r = w.robot
    assert w.slip_turns and r.has_heading
    east = int(r.actions.index("E"))
    p0 = r.initial  # (0, 0) facing S
    assert r.fail[p0, east] == r.cell[p0] * 4 + 1  # slipped: same cell, facing E
    src, dst = w.view_steps()
    e = int(w.slip_edge(p0, east))
    assert src[e] == w.view_of[p0] and dst[e] == w.view_of[r.fail[p0, east]]
    # a heading robot's slip keeps its pose: no slip steps
    heading = build_world(lang.load_string(SMALL.format(slip=" slip 1/4", fov=90).replace(" moves compass", "")))
    assert not heading.slip_turns


@pytest.mark.parametrize("fov", [90, 180, 270])
def test_explicit_game_is_the_literal_game(fov):
    # The reference applies (1 - q, moved) and (q, slipped and turned) to each concrete state
    # Player 2 picks; the engine's merged branches must give its counts and value. Keeping
    # every status on a slip (the heading robot's rule) fails this test.
    assert_matches_oracle(_small(fov), Refinement)


@pytest.mark.parametrize("fov", [90, 180, 270])
def test_three_engines_agree(fov):
    s = _small(fov)
    for refinement in (Refinement.NONE, Refinement.ONE_STEP, Refinement.COMPONENTS):
        ref = _solve("explicit", s, refinement)
        for name in ("symbolic", "hybrid"):
            other = _solve(name, s, refinement)
            # both break ties the explicit engine's way: the same strategy and lifted chain
            for model in ("game", "mdp", "lifted"):
                a, b = getattr(ref, model), getattr(other, model)
                assert (a.states, a.transitions) == (b.states, b.transitions), (name, refinement, model)
                assert a.value == pytest.approx(b.value, abs=TOL), (name, refinement, model)
            assert ref.game.details["player1_states"] == other.game.details["player1_states"]
            assert other.game.value <= other.lifted.value + TOL <= other.mdp.value + 2 * TOL


@pytest.mark.parametrize("fov", [90, 180, 270])
def test_game_below_lifted_below_mdp(fov):
    for refinement in Refinement:
        g, lv, mv = _bounds(_small(fov), refinement)
        assert g <= lv + 1e-9 and lv <= mv + 1e-9, (refinement, g, lv, mv)


@pytest.mark.parametrize("fov", [90, 270])
def test_slip_0_is_no_slip(fov):
    plain, zero = _small(fov, slip=""), _small(fov, slip=" slip 0")
    assert zero.robot.slip == 0
    for engine in ("explicit", "symbolic", "hybrid"):
        a, b = _solve(engine, plain, Refinement.ONE_STEP), _solve(engine, zero, Refinement.ONE_STEP)
        for model in ("game", "lifted", "mdp"):
            x, y = getattr(a, model), getattr(b, model)
            assert (x.states, x.transitions, x.value) == (y.states, y.transitions, y.value), (engine, model)
    # and the slip does change this world
    assert _solve("explicit", _small(fov), Refinement.ONE_STEP).game.value != a.game.value


@pytest.mark.parametrize("fov", [90, 180, 270])
def test_storm_agrees_on_the_exported_mdp_and_lifted_chains(fov):
    pytest.importorskip("stormpy")
    from test_storm_oracle import CHAIN_PROPERTY, MDP_PROPERTY, explicit, lifted_text, storm_value

    from symgame.export.prism import export

    s = _small(fov)
    one = explicit(s, Refinement.ONE_STEP)
    mdp = storm_value(export(s, "prism-mdp", SolveOptions()), MDP_PROPERTY, exact=True)
    assert mdp == pytest.approx(one.mdp.value, abs=TOL)
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        result = explicit(s, refinement)
        value = storm_value(lifted_text(s, result), CHAIN_PROPERTY, exact=True)
        assert value == pytest.approx(result.lifted.value, abs=TOL), refinement


@st.composite
def turning_slip_worlds(draw, max_side: int = 3):
    """Draw a shared random world and make R a slipping compass robot with a field of view."""
    s = draw(worlds(max_side=max_side, movers=1, sensors=True, mover_models=True))
    sx, sy = s.robot.start
    assume(any(s.is_free(n) for n in ((sx + 1, sy), (sx - 1, sy), (sx, sy + 1), (sx, sy - 1))))
    slip = draw(st.sampled_from([Fraction(1, 4), Fraction(1, 3), Fraction(9, 10)]))
    robot = dataclasses.replace(s.robot, movement=Movement.COMPASS, slip=slip)
    return dataclasses.replace(s, robot=robot, fov=draw(st.sampled_from([90, 180, 270])))


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(turning_slip_worlds(), st.sampled_from([Refinement.NONE, Refinement.ONE_STEP, Refinement.COMPONENTS]))
def test_random_worlds_engines_agree_and_bounds_hold(scenario, refinement):
    ref = _solve("explicit", scenario, refinement)
    for name in ("symbolic", "hybrid"):
        other = _solve(name, scenario, refinement)
        # the same strategy as the explicit engine's (ties broken alike), so the same chain
        for model in ("game", "mdp", "lifted"):
            a, b = getattr(ref, model), getattr(other, model)
            assert (a.states, a.transitions) == (b.states, b.transitions), (name, model)
            assert a.value == pytest.approx(b.value, abs=TOL), (name, model)
    assert ref.game.value <= ref.lifted.value + TOL
    assert ref.lifted.value <= ref.mdp.value + TOL


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(turning_slip_worlds(max_side=3))
def test_random_worlds_are_the_literal_game(scenario):
    assume(all(m.stay == 0 and m.rule is None for m in scenario.movers))  # the reference's uniform movers
    w = build_world(scenario)
    a = build_abstract_game(w, cell_tables(w), Refinement.ONE_STEP)
    ref = build_oracle(scenario, refinement="one-step")
    c = a.counts
    assert (c.player1_states, c.player2_states, c.choices, c.transitions) == (
        ref.player1_states, ref.player2_states, ref.choices, ref.transitions)
    assert solve_game(a.game, tolerance=1e-12, method="gauss-seidel").values[0] == pytest.approx(ref.value, abs=1e-7)


# -- the example ---------------------------------------------------------------------------

EXAMPLE = ROOT / "examples" / "warehouse_camera_slip.sg"


def test_the_example_values_of_the_readme():
    s = lang.load_file(EXAMPLE)
    assert s.robot.movement is Movement.COMPASS and s.robot.slip == Fraction(1, 10) and s.fov == 270
    r = _solve("explicit", s, Refinement.ONE_STEP)
    h = _solve("hybrid", s, Refinement.ONE_STEP)
    # examples/README.md: one-step game 0.102617 (5,774 states), lifted 0.708826, MDP 1.000000
    assert r.game.states == 5774
    assert (r.game.value, r.lifted.value, r.mdp.value) == pytest.approx((0.102617, 0.708826, 1.0), abs=2e-6)
    for model in ("game", "lifted", "mdp"):
        a, b = getattr(r, model), getattr(h, model)
        assert (a.states, a.transitions) == (b.states, b.transitions) and a.value == pytest.approx(b.value, abs=TOL)
    assert r.game.value <= r.lifted.value <= r.mdp.value + TOL
    # without the slip the same cart has other values (README: game 0.122599)
    plain = _solve("explicit", dataclasses.replace(s, robot=dataclasses.replace(s.robot, slip=Fraction(0))),
                   Refinement.ONE_STEP)
    assert plain.game.value == pytest.approx(0.122599, abs=2e-6)


def test_the_example_in_the_symbolic_engine():
    s = lang.load_file(EXAMPLE)
    r = _solve("explicit", s, Refinement.ONE_STEP)
    opts = SolveOptions(refinement=Refinement.ONE_STEP, naive=False, precision=1e-9, mdp=False)
    sym = get_engine("symbolic").solve(s, opts, silent())
    assert (r.game.states, r.game.transitions) == (sym.game.states, sym.game.transitions)
    assert r.game.value == pytest.approx(sym.game.value, abs=TOL)
    assert (r.lifted.states, r.lifted.transitions) == (sym.lifted.states, sym.lifted.transitions)
    assert r.lifted.value == pytest.approx(sym.lifted.value, abs=TOL)
    assert sym.game.value <= sym.lifted.value + TOL
