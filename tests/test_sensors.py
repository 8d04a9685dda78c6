"""Sensor models: view shapes and fields of view (docs/semantics.md section 10.3).

The language (``view r square | diamond | disc [fov A]``), the vectorised visibility relation
against the scalar definition, the equivalences that must hold bit for bit (``fov 360`` = no
fov, ``square`` = no shape, ``disc 1`` = ``diamond 1``), the explicit game against the
literal per-state reference `oracle_game` with a heading-dependent view (turns change what R
sees), the soundness chain game <= lifted <= MDP, monotonicity in the field of view and the
view shape, a hand-computed value, and the engines and exports that refuse a heading view.
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import grids

import lang
from explicit_checks import assert_matches_oracle, explicit_bounds as _bounds
from oracle_game import build_oracle
from symgame.engines import get_engine
from symgame.explicit.game import build_abstract_game
from symgame.model import FIELDS_OF_VIEW, Heading, Mover, Refinement, Robot, Scenario, ViewShape
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.solving import solve_game
from symgame.world import build_world, in_field_of_view, is_visible
from symgame.world.cells import cell_tables

ROOT = Path(__file__).resolve().parents[1]
BASE = "grid 4 x 3;\nrobot at (0, 0) facing E;\ngoal (3, 2);\nmover V at (3, 0);\n"
SHAPES = tuple(ViewShape)
WIDER_SHAPE = {ViewShape.DIAMOND: ViewShape.DISC, ViewShape.DISC: ViewShape.SQUARE}


def _with(scenario: Scenario, **changes) -> Scenario:
    return dataclasses.replace(scenario, **changes)


def _game_value(scenario: Scenario, refinement: Refinement) -> float:
    w = build_world(scenario)
    a = build_abstract_game(w, cell_tables(w), refinement)
    return float(solve_game(a.game, tolerance=1e-12, method="gauss-seidel").values[a.game.initial])


@st.composite
def sensor_worlds(draw, max_side: int = 4, fovs=FIELDS_OF_VIEW):
    """Draw a small world (the shared grid strategy) with a view range, shape and field of view."""
    g = draw(grids(max_side))
    w, h, obstacles, free = g.width, g.height, g.obstacles, g.free
    goal = (w - 1, h - 1)
    movers = [c for c in free if c != (0, 0)]
    mover = draw(st.sampled_from(movers))
    cameras = frozenset(c for c in free if c not in ((0, 0),) and draw(st.integers(0, 9)) == 0)
    return Scenario(width=w, height=h, obstacles=obstacles,
                    robot=Robot((0, 0), draw(st.sampled_from(list(Heading))), frozenset({goal})),
                    movers=(Mover("VC", mover),), view_range=draw(st.integers(0, 3)), cameras=cameras,
                    view_shape=draw(st.sampled_from(SHAPES)), fov=draw(st.sampled_from(fovs)))


# -- language -----------------------------------------------------------------------------

@pytest.mark.parametrize("text, shape, fov", [
    ("view 2;", ViewShape.SQUARE, 360),
    ("view 2 square;", ViewShape.SQUARE, 360),
    ("view 2 diamond;", ViewShape.DIAMOND, 360),
    ("view 2 disc fov 90;", ViewShape.DISC, 90),
    ("const A = 180; view 1 fov A;", ViewShape.SQUARE, 180),
    ("view 3 diamond fov 270;", ViewShape.DIAMOND, 270),
])
def test_view_statement_reads_shape_and_fov_and_round_trips(text, shape, fov):
    s = lang.load_string(BASE + text)
    assert (s.view_shape, s.fov) == (shape, fov)
    again = lang.load_string(lang.format_scenario(s))
    assert again == s


@pytest.mark.parametrize("text, where, words", [
    ("view 2 fov 45;", "x.sg:5:12", "field of view must be one of 90, 180, 270, 360 degrees, got 45"),
    ("view 2 disc fov 0;", "x.sg:5:17", "got 0"),
    ("view 2 circle;", "x.sg:5:8", "'diamond', 'disc'"),
    ("view 2 fov 90 disc;", "x.sg:5:15", "expected"),
])
def test_bad_sensor_statements_name_file_line_and_column(text, where, words):
    with pytest.raises(lang.LanguageError) as err:
        lang.load_string(BASE + text, "x.sg")
    assert str(err.value).startswith(where), str(err.value)
    assert words in str(err.value)


def test_check_exits_2_on_a_bad_field_of_view(tmp_path, capsys):
    from symgame.cli import main

    f = tmp_path / "bad.sg"
    f.write_text(BASE + "view 2 fov 100;\n")
    code = main(["check", str(f)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"{f}:5:12" in err and "field of view" in err


# -- visibility ---------------------------------------------------------------------------

def test_shape_formulas_on_their_boundaries():
    # exact integer tests, on the boundary of each shape
    assert ViewShape.SQUARE.contains(2, -2, 2) and not ViewShape.SQUARE.contains(3, 0, 2)
    assert ViewShape.DIAMOND.contains(1, -1, 2) and not ViewShape.DIAMOND.contains(2, 1, 2)
    assert ViewShape.DISC.contains(3, 4, 5) and not ViewShape.DISC.contains(4, 4, 5)
    assert ViewShape.DISC.contains(1, 1, 2) and not ViewShape.DISC.contains(2, 1, 2)


def test_field_of_view_formulas_on_their_boundaries():
    E, N = Heading.E, Heading.N
    assert in_field_of_view(90, 2, 2, E) and in_field_of_view(90, 2, -2, E) and not in_field_of_view(90, 1, 2, E)
    assert in_field_of_view(180, 0, 3, E) and not in_field_of_view(180, -1, 3, E)
    assert in_field_of_view(270, -1, 1, E) and not in_field_of_view(270, -2, 1, E)
    assert in_field_of_view(90, 0, -1, N) and not in_field_of_view(90, 0, 1, N)
    for fov in FIELDS_OF_VIEW:  # R's own cell is always in view
        assert all(in_field_of_view(fov, 0, 0, h) for h in Heading)
    assert all(in_field_of_view(360, dx, dy, h) for dx in range(-2, 3) for dy in range(-2, 3) for h in Heading)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sensor_worlds(max_side=5))
def test_vectorised_relation_is_the_scalar_definition(scenario):
    w = build_world(scenario)
    free = [tuple(int(v) for v in xy) for xy in w.grid.free_cells]
    vis = w.visible.toarray()
    assert vis.shape == ((1 if scenario.fov == 360 else 4) * len(free), len(free))
    for pi, p in enumerate(free):
        for h in Heading:
            row = w.view_of[pi * 4 + int(h)]
            for ci, c in enumerate(free):
                assert vis[row, ci] == is_visible(scenario, p, c, h), (p, h, c)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sensor_worlds(max_side=5))
def test_narrower_views_see_subsets(scenario):
    # diamond within disc within square (same r), 90 within 180 within 270 within 360
    w = build_world(_with(scenario, fov=90)).visible.toarray()
    for fov in (180, 270):
        wider = build_world(_with(scenario, fov=fov)).visible.toarray()
        assert not np.any(w & ~wider)
        w = wider
    cell_rows = build_world(_with(scenario, fov=360)).visible.toarray()
    assert not np.any(w & ~np.repeat(cell_rows, 4, axis=0))
    s360 = _with(scenario, fov=360)
    for narrow, wide in WIDER_SHAPE.items():
        a = build_world(_with(s360, view_shape=narrow)).visible.toarray()
        b = build_world(_with(s360, view_shape=wide)).visible.toarray()
        assert not np.any(a & ~b)


def test_default_view_is_square_fov_360_bit_for_bit():
    for name in ("sc1_grid.sg", "sc4_rooms.sg", "sc5_corridor.sg"):
        s = lang.load_file(ROOT / "examples" / name)
        assert (s.view_shape, s.fov) == (ViewShape.SQUARE, 360)
        ref = build_world(s)
        for other in (_with(s, view_shape=ViewShape.SQUARE), _with(s, fov=360)):
            w = build_world(other)
            assert (w.visible != ref.visible).nnz == 0 and w.visible.shape == (w.grid.n_free, w.grid.n_free)
            assert np.array_equal(w.view_of, np.arange(ref.robot.n_positions) // 4)


def test_disc_of_radius_1_is_the_diamond_of_radius_1():
    s = lang.load_file(ROOT / "examples" / "sc4_rooms.sg")
    for fov in (360, 180):
        disc = _with(s, view_range=1, view_shape=ViewShape.DISC, fov=fov)
        diamond = _with(s, view_range=1, view_shape=ViewShape.DIAMOND, fov=fov)
        assert (build_world(disc).visible != build_world(diamond).visible).nnz == 0
    tiny = lang.load_string("grid 3 x 3; robot at (0, 0) facing E; goal (2, 2); mover V at (2, 0); view 1 disc;")
    for ref in (Refinement.NONE, Refinement.ONE_STEP):
        a = _game_value(tiny, ref)
        b = _game_value(_with(tiny, view_shape=ViewShape.DIAMOND), ref)
        c = _game_value(_with(tiny, view_shape=ViewShape.SQUARE), ref)
        assert a == b and a != c  # the square of radius 1 sees the diagonal neighbours: another game


# -- the explicit game with a heading-dependent view ---------------------------------------

_explicit_matches_oracle = assert_matches_oracle


@pytest.mark.parametrize("fov", [90, 180, 270])
def test_explicit_game_is_the_literal_game_on_a_ring(fov):
    # 2 x 2 ring: with fov < 360 turns reveal and hide the mover (values differ from fov 360)
    s = lang.load_string(f"grid 2 x 2; robot at (0, 0) facing E; goal (1, 1); mover V at (1, 1); view 1 fov {fov};")
    _explicit_matches_oracle(s, tuple(Refinement))


def test_explicit_game_is_the_literal_game_with_obstacles_and_a_camera():
    s = lang.load_string("grid 3 x 3; obstacle (1, 1); robot at (0, 0) facing S; goal (2, 2); mover V at (2, 0);"
                         "camera (1, 2); view 2 diamond fov 90; region A = rect (0, 0) to (2, 0);")
    _explicit_matches_oracle(s, tuple(Refinement))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sensor_worlds(max_side=3, fovs=(90, 180, 270)))
def test_explicit_game_is_the_literal_game_on_random_sensor_worlds(scenario):
    _explicit_matches_oracle(scenario, (Refinement.NONE, Refinement.ONE_STEP, Refinement.COMPONENTS))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sensor_worlds(max_side=4, fovs=(90, 180, 270)), st.sampled_from(tuple(Refinement)))
def test_game_below_lifted_below_mdp_with_a_field_of_view(scenario, refinement):
    g, lv, mv = _bounds(scenario, refinement)
    assert g <= lv + 1e-9 and lv <= mv + 1e-9, (g, lv, mv)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sensor_worlds(max_side=4), st.sampled_from((Refinement.NONE, Refinement.ONE_STEP)))
def test_a_wider_view_never_lowers_the_none_or_one_step_value(scenario, refinement):
    # a wider field of view (same shape) and a wider shape (same fov) see supersets
    value = {fov: _game_value(_with(scenario, fov=fov), refinement) for fov in FIELDS_OF_VIEW}
    for narrow, wide in zip(FIELDS_OF_VIEW, FIELDS_OF_VIEW[1:]):
        assert value[narrow] <= value[wide] + 1e-9, (narrow, wide, value)
    shaped = {shape: _game_value(_with(scenario, view_shape=shape), refinement) for shape in SHAPES}
    for narrow, wide in WIDER_SHAPE.items():
        assert shaped[narrow] <= shaped[wide] + 1e-9, (narrow, wide, shaped)


def test_hand_computed_ring_with_a_forward_sensor():
    """2 x 2 ring A=(0,0) B=(1,0) D=(0,1) C=(1,1); R at A facing E, goal C, mover at C, view 1.

    The mover moves to one of its two ring neighbours with probability 1/2 each; R moves first.

    fov 360 (everything visible, the game is the MDP): R steps to B; the mover goes from C to
    B (collision) or D, 1/2 each; from D it can only go to A or C, never B, so R turns right
    and steps to the goal C: 1/2. No strategy does better: R needs two steps forward, and
    the mover's first move ends next to C whichever way it goes, so in every plan one of the
    mover's moves has a 1/2 chance of hitting R (a waiting R at A meets it at B or D).

    fov 90, refinement none: from A facing E R sees B and C (C at 45 degrees: f = 1 = l), from
    B facing E only B. After R's step to B the mover is lost (far): Player 2 puts it on A or C,
    from where it moves onto B with probability 1/2. R turns right (facing S it sees C and D);
    Player 2 lets the far mover appear on C (or keeps it hidden on A): again 1/2 onto B before
    R steps to C. 1/2 * 1/2 = 1/4; the literal reference (`oracle_game`) gives the same.
    """
    text = "grid 2 x 2; robot at (0, 0) facing E; goal (1, 1); mover V at (1, 1); view 1{};"
    full = lang.load_string(text.format(""))
    forward = lang.load_string(text.format(" fov 90"))
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        assert Fraction(_game_value(full, refinement)).limit_denominator(100) == Fraction(1, 2)
    assert Fraction(_game_value(forward, Refinement.NONE)).limit_denominator(100) == Fraction(1, 4)
    assert build_oracle(forward, refinement="none").value == pytest.approx(0.25, abs=1e-9)
    # and a wider field of view never lowers it (the random-world test is in the slow run)
    values = [_game_value(_with(forward, fov=fov), Refinement.NONE) for fov in FIELDS_OF_VIEW]
    assert values == sorted(values) and values[0] < values[-1]


# -- engines and exports ------------------------------------------------------------------

def _solve(engine: str, scenario: Scenario, refinement: Refinement):
    return get_engine(engine).solve(scenario, SolveOptions(refinement=refinement, naive=False), silent())


def _assert_engines_agree(scenario: Scenario, refinements) -> None:
    for refinement in refinements:
        ref = _solve("explicit", scenario, refinement)
        for name in ("symbolic", "hybrid"):
            r = _solve(name, scenario, refinement)
            for model in ("game", "lifted", "mdp"):
                a, b = getattr(ref, model), getattr(r, model)
                assert (a.states, a.transitions) == (b.states, b.transitions), (name, refinement, model)
                assert a.value == pytest.approx(b.value, abs=1e-6), (name, refinement, model)


def test_three_engines_agree_on_the_ring_with_a_forward_sensor():
    s = lang.load_string("grid 2 x 2; robot at (0, 0) facing E; goal (1, 1); mover V at (1, 1); view 1 fov 90;")
    _assert_engines_agree(s, (Refinement.ONE_STEP,))


def test_three_engines_agree_with_a_forward_sensor():
    s = lang.load_string("grid 4 x 3; robot at (0, 0) facing E; goal (3, 2); mover V at (3, 0); view 2 disc fov 180;")
    _assert_engines_agree(s, (Refinement.NONE, Refinement.ONE_STEP, Refinement.COMPONENTS))


@pytest.mark.parametrize("name", ["sc1_forward_camera.sg", "sc1_disc_lidar.sg"])
def test_three_engines_agree_on_the_sensor_examples(name):
    s = lang.load_file(ROOT / "examples" / name, {"W": "4", "H": "4"})
    _assert_engines_agree(s, (Refinement.NONE, Refinement.ONE_STEP))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sensor_worlds(max_side=3), st.sampled_from(tuple(r for r in Refinement if r is not Refinement.REGIONS)))
def test_three_engines_agree_on_random_sensor_worlds(scenario, refinement):
    _assert_engines_agree(scenario, (refinement,))


def test_the_game_export_takes_a_field_of_view():
    # formerly refused; tests/test_export_smg_steps.py checks the file against Storm and the game
    from symgame.export.prism import export

    s = lang.load_string(BASE + "view 2 fov 90;")
    text = export(s, "prism-smg", SolveOptions(refinement=Refinement.ONE_STEP))
    assert "formula new_left_" in text or "formula hides_left" in text  # a turn changes R's view


STORM_SENSOR_WORLDS = {
    "ring-fov90": "grid 2 x 2; robot at (0, 0) facing E; goal (1, 1); mover V at (1, 1); view 1 fov 90;",
    "3x3-diamond-fov180": "grid 3 x 3; obstacle (1, 1); robot at (0, 0) facing S; goal (2, 2); mover V at (2, 0);"
                          "camera (1, 2); view 2 diamond fov 180;",
    "4x3-disc-fov270": "grid 4 x 3; robot at (0, 0) facing E; goal (3, 2); mover V at (3, 0); view 2 disc fov 270;",
}


@pytest.mark.parametrize("name", list(STORM_SENSOR_WORLDS))
def test_storm_agrees_on_exports_with_a_field_of_view(name):
    """Storm's exact values of the exported MDP and lifted chains, and its POMDP's observations.

    The lifted DTMC's strategy is a lookup on R's observation, which with a field of view
    depends on R's heading; the POMDP's observables read visibility from R's position.
    """
    stormpy = pytest.importorskip("stormpy")
    from test_export_prism import storm_model
    from test_storm_oracle import CHAIN_PROPERTY, MDP_PROPERTY, explicit, lifted_text, storm_value

    from symgame.explicit.mdp import build_world_mdp
    from symgame.export.prism import export

    s = lang.load_string(STORM_SENSOR_WORLDS[name])
    one = explicit(s, Refinement.ONE_STEP)
    assert storm_value(export(s, "prism-mdp", SolveOptions()), MDP_PROPERTY, exact=True) == pytest.approx(
        one.mdp.value, abs=1e-6)
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        result = explicit(s, refinement)
        value = storm_value(lifted_text(s, result), CHAIN_PROPERTY, exact=True)
        assert value == pytest.approx(result.lifted.value, abs=1e-6), refinement
    model, _ = storm_model(export(s, "prism-pomdp", SolveOptions()))
    assert model.model_type == stormpy.models.ModelType.POMDP
    world = build_world(s)
    mdp = build_world_mdp(world)
    assert model.nr_states == mdp.game.n_states
    assert model.nr_observations == len(np.unique(mdp.observations(world, cell_tables(world))))
    # the heading matters: the same world with fov 360 has other observations
    wide = build_world(_with(s, fov=360))
    assert len(np.unique(build_world_mdp(wide).observations(wide, cell_tables(wide)))) != model.nr_observations


# -- a compass robot with a field of view (docs/semantics.md sections 10.2 and 10.3) ---------

COMPASS_FOV = ("grid 3 x 3; obstacle (1, 1); robot at (0, 0) facing S moves compass; goal (2, 2); "
               "mover V at (2, 0){model}; camera (1, 2); view 2 diamond fov {fov};")


def test_a_compass_robot_with_a_field_of_view_looks_along_its_last_move():
    s = lang.load_string(COMPASS_FOV.format(model="", fov=90))
    w = build_world(s)
    r = w.robot
    assert r.has_heading and r.n_positions == 4 * w.grid.n_free and r.actions == ("N", "E", "S", "W")
    assert r.initial == w.grid.index((0, 0)) * 4 + int(Heading.S)  # starts with its `facing`
    east = r.succ[r.initial, int(Heading.E)]
    assert w.grid.free_cells[r.cell[east]].tolist() == [1, 0] and r.heading[east] == int(Heading.E)
    # looking east from (1, 0) it sees (2, 0) and not (0, 0) behind it
    assert w.visible[[w.view_of[east]], [w.grid.index((2, 0))]].item()
    assert not w.visible[[w.view_of[east]], [w.grid.index((0, 0))]].item() or (0, 0) in s.cameras


@pytest.mark.parametrize("fov", [90, 180, 270])
def test_explicit_game_is_the_literal_game_for_a_compass_robot_with_a_field_of_view(fov):
    _explicit_matches_oracle(lang.load_string(COMPASS_FOV.format(model="", fov=fov)), tuple(Refinement))


def test_a_compass_robot_with_fov_360_is_the_compass_robot_without_fov():
    a = _solve("explicit", lang.load_string(COMPASS_FOV.format(model="", fov=360).replace(" fov 360", "")),
               Refinement.ONE_STEP)
    b = _solve("explicit", lang.load_string(COMPASS_FOV.format(model="", fov=360)), Refinement.ONE_STEP)
    assert (a.game.states, a.game.transitions, a.game.value) == (b.game.states, b.game.transitions, b.game.value)


@pytest.mark.slow  # 2.9-3.6 s each
@pytest.mark.parametrize("model", ["", " stay 1/3 chase 1/3", " toward (0, 2) 1/2"])
def test_three_engines_agree_for_a_compass_robot_with_a_field_of_view(model):
    s = lang.load_string(COMPASS_FOV.format(model=model, fov=180))
    _assert_engines_agree(s, (Refinement.NONE, Refinement.ONE_STEP))
    g, lv, mv = _bounds(s, Refinement.COMPONENTS)
    assert g <= lv + 1e-9 and lv <= mv + 1e-9
