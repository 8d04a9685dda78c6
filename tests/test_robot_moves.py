"""Robot movement and slip (docs/semantics.md section 10.2, issue 14 item 2).

* the language: ``moves heading | compass`` and ``slip q`` parse, print back and give
  file:line:col errors (exit 2) for a slip outside [0, 1) and a walled-in compass robot;
* the world table `symgame.world.graphs.RobotGraph` for both movements, with and without
  slip, and the compass layout with headings kept ready for fields of view;
* ``slip 0`` is the robot without slip, bit for bit (every count and value);
* hand-computed values as exact fractions (the issue's 2x2 ring);
* explicit == symbolic == hybrid (counts exactly, values to 1e-6) and
  game <= lifted <= MDP on hypothesis worlds drawing the movement and the slip.
"""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_engines_agree import _assert_same
from strategies import worlds

import lang
from lang.printer import format_scenario
from symgame.cli import main
from symgame.engines import get_engine
from symgame.model import Heading, Movement, Mover, Refinement, Robot, Scenario
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.world import build_world
from symgame.world.graphs import COMPASS_ACTIONS, HEADING_ACTIONS, robot_graph
from symgame.world.grid import grid_index

TOL = 1e-6

RING = """\
scenario "2x2 ring";
grid 2 x 2;
robot at (0, 0) facing E moves compass{slip};
goal (1, 1);
mover VC at (1, 1);
"""


def _solve(engine: str, scenario: Scenario, refinement: Refinement = Refinement.ONE_STEP, *, mdp: bool = True,
           naive: bool = True):
    opts = SolveOptions(refinement=refinement, mdp=mdp, naive=naive, tolerance=1e-10)
    return get_engine(engine).solve(scenario, opts, silent())


def _with_robot(scenario: Scenario, **changes) -> Scenario:
    return replace(scenario, robot=replace(scenario.robot, **changes))


# --- the language -----------------------------------------------------------------------------


def test_parse_moves_and_slip():
    s = lang.load_string(RING.format(slip=" slip 1/4"))
    assert s.robot.movement is Movement.COMPASS and s.robot.slip == Fraction(1, 4)
    d = lang.load_string(RING.format(slip=" slip 0.25"))
    assert d.robot.slip == Fraction(1, 4)  # a decimal denotes that decimal fraction exactly
    h = lang.load_string(RING.format(slip="").replace("moves compass", "moves heading slip 0.1"))
    assert h.robot.movement is Movement.HEADING and h.robot.slip == Fraction(1, 10)
    default = lang.load_string(RING.format(slip="").replace(" moves compass", ""))
    assert default.robot.movement is Movement.HEADING and default.robot.slip == 0


@pytest.mark.parametrize("text", [" slip 1/3", " slip 0.125", "", " slip 0"])
def test_printer_round_trips(text):
    s = lang.load_string(RING.format(slip=text))
    again = lang.load_string(format_scenario(s))
    assert again == s
    assert isinstance(again.robot.slip, Fraction)


def _check(capsys, path) -> tuple[int, str]:
    code = main(["check", str(path)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("slip", ["1", "1.5", "4/3"])
def test_slip_out_of_range_is_an_error(tmp_path, capsys, slip):
    path = tmp_path / "bad.sg"
    path.write_text(RING.format(slip=f" slip {slip}").replace("scenario \"2x2 ring\";\n", ""))
    code, err = _check(capsys, path)
    assert code == 2
    assert f"bad.sg:2:45: slip {slip} is outside [0, 1)" in err  # the column of the probability


def test_walled_in_compass_robot_is_an_error(tmp_path, capsys):
    path = tmp_path / "walled.sg"
    path.write_text("grid 3 x 3;\nobstacle (1, 0), (0, 1);\nrobot at (0, 0) facing E moves compass;\n"
                    "goal (0, 0);\nmover VC at (2, 2);\n")
    code, err = _check(capsys, path)
    assert code == 2
    assert "walled.sg:3:10: the compass robot can reach (0, 0), which has no free 4-neighbour" in err
    # the same robot with a heading can still turn: no error
    path.write_text(path.read_text().replace(" moves compass", ""))
    assert _check(capsys, path)[0] == 0


# --- the world table ------------------------------------------------------------------------------


def test_heading_table_is_the_section_2_table():
    s = lang.load_string(RING.format(slip="").replace(" moves compass", " slip 1/4"))
    r = build_world(s).robot
    assert r.actions == HEADING_ACTIONS and r.n_positions == 16 and r.has_heading
    assert r.moving.tolist() == [True, False, False] and r.slip == 0.25 and r.slip_exact == Fraction(1, 4)
    p = r.initial  # (0, 0) facing E: cell 0, heading 1
    assert (int(r.cell[p]), int(r.heading[p])) == (0, 1)
    assert r.succ[p].tolist() == [1 * 4 + 1, 0 * 4 + 0, 0 * 4 + 2]
    assert r.fail[p].tolist() == [p, 0, 2]  # a slip keeps cell and heading; turns never slip
    assert r.edge[p].tolist() == [p, -1, -1]
    rows, nxt, prob = r.outcomes(np.array([p, p, p]), np.array([0, 1, 2]))
    assert sorted(zip(rows.tolist(), nxt.tolist(), prob.tolist())) == sorted([(0, 5, 0.75), (0, p, 0.25), (1, 0, 1.0), (2, 2, 1.0)])


def test_compass_table_has_one_position_per_cell():
    s = lang.load_string(RING.format(slip=" slip 1/4"))
    r = build_world(s).robot
    assert r.actions == COMPASS_ACTIONS and r.n_positions == 4 and not r.has_heading
    assert r.heading.tolist() == [-1] * 4 and r.moving.all()
    # free cells in row order: 0 = (0,0), 1 = (1,0), 2 = (0,1), 3 = (1,1)
    assert r.succ[0].tolist() == [-1, 1, 2, -1]  # N off the grid, E to (1,0), S to (0,1), W off
    assert r.fail[0].tolist() == [-1, 0, 0, -1]
    assert r.edge[0].tolist() == [-1, 1, 2, -1]  # edge id cell * 4 + direction
    assert r.ahead.tolist()[:4] == [-1, 1, 2, -1]
    assert r.heading_name(0) == "-"


def test_compass_layout_with_headings_is_ready_for_fields_of_view():
    s = lang.load_string(RING.format(slip=" slip 1/4"))
    r = robot_graph(s, grid_index(s), compass_heading=True)
    assert r.n_positions == 16 and r.has_heading and r.initial == 0 * 4 + int(Heading.E)
    p = 0 * 4 + int(Heading.N)  # at (0, 0) facing N
    assert r.succ[p].tolist() == [-1, 1 * 4 + 1, 2 * 4 + 2, -1]  # a move takes its direction as heading
    assert r.fail[p].tolist() == [-1, 0 * 4 + 1, 0 * 4 + 2, -1]  # ... also when it slips
    assert r.edge[p].tolist() == [-1, 1, 2, -1]


# --- slip 0 is no slip, bit for bit -------------------------------------------------------------------


@pytest.mark.parametrize("engine", ["explicit", "hybrid"])
@pytest.mark.parametrize("movement", ["", " moves compass"])
def test_slip_zero_is_no_slip(engine, movement):
    text = ("grid 4 x 3;\nobstacle (1, 1);\nrobot at (0, 0) facing S{m}{s};\ngoal (3, 2);\n"
            "mover VC at (3, 0);\nview 1;\n")
    plain = lang.load_string(text.format(m=movement, s=""))
    zero = lang.load_string(text.format(m=movement, s=" slip 0"))
    a, b = _solve(engine, plain), _solve(engine, zero)
    for model in ("game", "lifted", "mdp", "naive"):
        x, y = getattr(a, model), getattr(b, model)
        assert (x.states, x.choices, x.transitions, x.lower, x.upper) == (y.states, y.choices, y.transitions,
                                                                          y.lower, y.upper), model
    # and a positive slip changes the model (the test can fail)
    slipping = _solve(engine, _with_robot(plain, slip=Fraction(1, 10)))
    assert slipping.mdp.transitions > a.mdp.transitions


# --- hand-computed values -------------------------------------------------------------------------------


def test_ring_by_hand():
    """The issue's 2x2 ring: R (compass) at A = (0,0), goal G = (1,1) and the mover on G.

    Cells A=(0,0), B=(1,0), C=(0,1), G=(1,1) form a ring A-B-G-C-A; the mover steps to
    each of its two neighbours with 1/2. View 3 sees the whole grid, so game, lifted chain
    and MDP coincide. R entering G is a success even when the mover is there (section 3).

    Without slip: R must move (every compass action moves), to B or C; the mover then steps
    onto R's cell with 1/2 (collision), else to the other cell, and R steps onto G: 1/2.

    With slip q = 1/4, values V(R, mover) at R's turn; by symmetry (B <-> C) let
    x = V(A, G), y = V(B, C), u = V(B, A), w = V(B, G), z = V(A, B).
      u: R steps to G (3/4 success); on a slip the mover moves from A: onto B (0) or C (y):
         u = 3/4 + 1/4 * 1/2 * y.  w: the same with the mover leaving G: w = 3/4 + y/8 = u.
      y: R steps to G (3/4); a slip lets the mover move from C to A (u) or G (w):
         y = 3/4 + 1/4 * (u + w) / 2 = 3/4 + 1/4 * (3/4 + y/8) => y * 31/32 = 15/16, y = 30/31,
         so u = w = 3/4 + 15/124 = 27/31.
      z: R steps to C (3/4): the mover leaves B for A (u, by symmetry) or G (w): 3/4 * u;
         a slip: the mover leaves B for A (collision) or G (x): z = 3/4 u + x/8.
      x: R steps to B (3/4): the mover leaves G for B (0) or C (y); a slip: the mover
         leaves G for B or C (z): x = 3/8 y + z/4 = 90/248 + 81/496 + x/32,
         x * 31/32 = 261/496, x = 522/961.
    (The other choices are worse: in y and u stepping back to A, in z stepping onto B.)
    So the value 522/961 is the fully observable MDP value, and here also the game value.
    """
    plain = lang.load_string(RING.format(slip=""))
    slipping = lang.load_string(RING.format(slip=" slip 1/4"))
    for engine in ("explicit", "hybrid"):
        r0, r1 = _solve(engine, plain), _solve(engine, slipping)
        for r, exact in ((r0, Fraction(1, 2)), (r1, Fraction(522, 961))):
            for model in ("game", "lifted", "mdp"):
                assert getattr(r, model).value == pytest.approx(float(exact), abs=TOL), (engine, model)
    # blind (view 0): R cannot see the mover, the game loses the guarantee but the MDP is the same
    blind = _solve("explicit", replace(slipping, view_range=0))
    assert blind.mdp.value == pytest.approx(522 / 961, abs=TOL)
    assert blind.game.value <= blind.lifted.value + TOL <= blind.mdp.value + 2 * TOL


# --- engines agree, bounds hold ------------------------------------------------------------------------------


@st.composite
def moving_worlds(draw):
    """Draw a small world (tests/test_explicit_engine.py) with a drawn movement and slip."""
    s = draw(worlds())
    movement = draw(st.sampled_from([Movement.HEADING, Movement.COMPASS]))
    slip = draw(st.sampled_from([Fraction(0), Fraction(1, 4), Fraction(1, 3), Fraction(9, 10)]))
    return _with_robot(s, movement=movement, slip=slip)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(moving_worlds(), st.sampled_from([Refinement.NONE, Refinement.ONE_STEP]))
def test_engines_agree_with_movement_and_slip(scenario, refinement):
    explicit = _solve("explicit", scenario, refinement)
    _assert_same(_solve("hybrid", scenario, refinement), explicit)
    if scenario.free_cell_count <= 9 and len(scenario.movers) == 1:
        _assert_same(_solve("symbolic", scenario, refinement, mdp=False), _solve("explicit", scenario, refinement,
                                                                                 mdp=False))
    assert explicit.game.value <= explicit.lifted.value + TOL
    assert explicit.lifted.value <= explicit.mdp.value + TOL
    assert explicit.naive.value <= explicit.mdp.value + TOL


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(moving_worlds(), st.sampled_from([Refinement.MULTI_STEP, Refinement.COMPONENTS, Refinement.REGIONS]))
def test_history_refinements_with_movement_and_slip(scenario, refinement):
    coarse = _solve("explicit", scenario, Refinement.ONE_STEP, mdp=False, naive=False)
    fine = _solve("explicit", scenario, refinement, naive=False)
    assert fine.game.value >= coarse.game.value - TOL
    assert fine.game.value <= fine.lifted.value + TOL <= fine.mdp.value + 2 * TOL
    _assert_same(_solve("hybrid", scenario, refinement, naive=False), fine)


def test_compass_robot_has_fewer_states():
    text = "grid 4 x 4;\nrobot at (0, 0) facing E{m};\ngoal (3, 3);\nmover VC at (3, 3);\nview 1;\n"
    heading = _solve("explicit", lang.load_string(text.format(m="")))
    compass = _solve("explicit", lang.load_string(text.format(m=" moves compass")))
    assert compass.mdp.states < heading.mdp.states
    assert compass.game.details["player1_states"] < heading.game.details["player1_states"]


@pytest.mark.parametrize(("name", "constants"), [("sc1_slip.sg", {"W": 4, "H": 4}),
                                                 ("warehouse_compass.sg", {"W": 6, "H": 5})])
def test_engines_agree_on_the_examples(name, constants):
    """explicit == hybrid (counts exactly, values to 1e-6) on the new examples, symbolic on the game."""
    from pathlib import Path

    s = lang.load_file(Path(__file__).resolve().parent.parent / "examples" / name, constants)
    explicit = _solve("explicit", s)
    _assert_same(_solve("hybrid", s), explicit)
    _assert_same(_solve("symbolic", s, mdp=False, naive=False), _solve("explicit", s, mdp=False, naive=False))
    assert explicit.game.value <= explicit.lifted.value + TOL <= explicit.mdp.value + 2 * TOL
