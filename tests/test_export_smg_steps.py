"""The prism-smg export of compass robots, slip, fields of view and graph worlds
(`symgame.export.game_steps`; docs/export.md, docs/semantics.md sections 10.2-10.4).

Oracles, as for the heading robot's file (tests/test_export_prism.py, tests/test_storm_oracle.py):

* the file's formulas, evaluated by the test's own PRISM expression evaluator, against
  visibility computed here position by position from the world's visibility relation and
  R's move table (``new_L_X_Y``, ``hides_L``, ``split_L``, ``quiet_L``, ``ahead_L1``, ``rim_X_Y``,
  ``see_X_Y``, ``deep``);
* Storm's build of the file: its states, choices, transitions, selectors and states per
  player equal `predicted_counts` (the explicit engine's solved game, plus the selector
  states of the slip encoding);
* the value of the SMG that Storm builds, solved by the test's value iteration, equals the
  explicit engine's game value (1e-6), on the new examples and on random worlds that draw
  the new parameters (movement, slip, view shape, field of view, movement models, graphs),
  a compass robot whose slip turns it included (`symgame.export.game_slip`).
"""

from __future__ import annotations

import re
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

import lang
from strategies import graph_worlds, worlds
from test_compass_fov_slip import turning_slip_worlds
from test_export_prism import evaluator, smg_formulas, storm_smg_counts
from test_storm_oracle import explicit, game_value

from symgame.export.game import predicted_counts
from symgame.export.prism import export
from symgame.export.world import WorldText
from symgame.model import Movement, Refinement, Scenario
from symgame.results import SolveOptions
from symgame.world import build_world

TOL = 1e-6
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
REFINEMENTS = (Refinement.NONE, Refinement.ONE_STEP)


def smg(scenario: Scenario, refinement: Refinement = Refinement.ONE_STEP) -> str:
    """Return the prism-smg export of ``scenario``."""
    return export(scenario, "prism-smg", SolveOptions(refinement=refinement))


def check_against_the_game(scenario: Scenario, refinements=REFINEMENTS) -> None:
    """Assert Storm's counts of the file == `predicted_counts` and its value == the game value."""
    for refinement in refinements:
        text = smg(scenario, refinement)
        assert storm_smg_counts(text) == predicted_counts(scenario, refinement), refinement
        assert game_value(text) == pytest.approx(explicit(scenario, refinement).game.value, abs=TOL), refinement


def check_formulas(scenario: Scenario) -> None:
    """Assert that the file's reveal formulas match visibility computed position by position.

    For R at position ``p`` (its cell, and its heading when it has one) in view row ``v``,
    and an enabled action ``L`` leading to view row ``v'``: ``new_L_X_Y`` = (X, Y) hidden
    from ``v`` and visible from ``v'``; ``hides_L`` = some cell hidden from both; ``split_L``
    = new cells + (hides) >= 2; ``quiet_L`` = no new cell; ``ahead_L1`` = mover 1's cell
    visible from ``v'``. In view row ``v``: ``rim_X_Y`` = hidden with a visible neighbour,
    ``deep`` = some hidden cell has none, ``see_X_Y`` = visible.
    """
    world = build_world(scenario)
    grid, robot = world.grid, world.robot
    labels = WorldText(world).action_labels()
    text = smg(scenario)
    formulas = {name: evaluator(expr) for name, expr in smg_formulas(text).items()}
    visible = world.visible.toarray() != 0
    cells = [grid.cell(i) for i in range(grid.n_free)]
    nb = world.mover.moves
    nbrs = [[int(n) for n in nb[c] if n >= 0] for c in range(grid.n_free)]
    slip = robot.slip_exact != 0
    turns = world.slip_turns  # symgame.export.game_slip: both outcomes of a move reveal cells

    def holds(prefix: str, c: int, **env) -> bool:
        name = f"{prefix}_{cells[c][0]}_{cells[c][1]}"
        return bool(formulas[name](**env)) if name in formulas else False

    for p in range(robot.n_positions):
        px, py = cells[int(robot.cell[p])]
        env = {"x": px, "y": py}
        if robot.has_heading:
            env["h"] = int(robot.heading[p])
        v = int(world.view_of[p])
        hidden = [c for c in range(grid.n_free) if not visible[v, c]]
        rim = [c for c in hidden if any(visible[v, n] for n in nbrs[c])]
        assert bool(formulas["deep"](**env)) == (len(rim) < len(hidden))
        for c in range(grid.n_free):
            assert holds("rim", c, **env) == (c in rim), (p, c)
            see = formulas.get(f"see_{cells[c][0]}_{cells[c][1]}")
            if see is not None:
                assert bool(see(**env)) == visible[v, c]
        for m, label in enumerate(labels):
            nxt = int(robot.succ[p, m])
            if nxt < 0 or f"en_{label}" not in formulas:
                continue  # disabled here: the formulas are don't-care
            assert formulas[f"en_{label}"](**env)
            v2 = int(world.view_of[nxt])
            new = [c for c in hidden if visible[v2, c]]
            for c in range(grid.n_free):
                assert holds(f"new_{label}", c, **env) == (c in new), (p, label, c)
                mx, my = cells[c]
                assert bool(formulas[f"ahead_{label}1"](mx1=mx, my1=my, **env)) == visible[v2, c]
            if turns:  # the slip leaves R on its cell facing the chosen direction
                v3 = int(world.view_of[robot.fail[p, m]])
                assert robot.cell[robot.fail[p, m]] == robot.cell[p] and robot.heading[robot.fail[p, m]] == m
                snew = [c for c in hidden if visible[v3, c]]
                for c in range(grid.n_free):
                    assert holds(f"snew_{label}", c, **env) == (c in snew), (p, label, c)
                    mx, my = cells[c]
                    assert bool(formulas[f"sahead_{label}1"](mx1=mx, my1=my, **env)) == visible[v3, c]
                either = set(new) | set(snew)
                both = len(hidden) > len(either)
                assert bool(formulas[f"both_{label}"](**env)) == both
                assert bool(formulas[f"quiet_{label}"](**env)) == (not either)
                assert bool(formulas[f"split_{label}"](**env)) == (len(either) + both >= 2)
                continue
            stays = len(hidden) > len(new)
            assert bool(formulas[f"hides_{label}"](**env)) == stays
            if slip and robot.moving[m]:
                assert bool(formulas[f"quiet_{label}"](**env)) == (not new)
            else:
                assert bool(formulas[f"split_{label}"](**env)) == (len(new) + stays >= 2)
        for m, label in enumerate(labels):
            if robot.succ[p, m] < 0 and f"en_{label}" in formulas:
                assert not formulas[f"en_{label}"](**env)


# --- fixed small worlds ---------------------------------------------------------------------------

SMALL = {
    "compass": "grid 4 x 3; obstacle (1, 1); robot at (0, 0) facing E moves compass; goal (3, 2); mover V at (3, 0); view 1;",
    "compass-fov": "grid 4 x 3; obstacle (1, 1); robot at (0, 0) facing S moves compass; goal (3, 2); "
                   "mover V at (2, 2); view 2 fov 90;",
    "heading-fov": "grid 4 x 3; obstacle (1, 1); robot at (0, 0) facing E; goal (3, 2); mover V at (3, 0); view 2 fov 180;",
    "two-movers-fov": "grid 3 x 3; robot at (0, 0) facing E; goal (2, 2); mover V at (2, 0); mover W at (0, 2); view 1 fov 90;",
    "dead-end": "grid 4 x 3; obstacle (1, 1), (1, 2); robot at (0, 2) facing N moves compass; goal (3, 0); "
                "mover V at (3, 2) stay 1/3; view 1;",
    "compass-slip": "grid 4 x 3; obstacle (1, 1); robot at (0, 0) facing E moves compass slip 1/4; goal (3, 2); "
                    "mover V at (3, 0); view 1;",
    "heading-slip-model": "grid 4 x 3; obstacle (1, 1); robot at (0, 0) facing E slip 1/3; goal (3, 2); "
                          "mover V at (3, 0) stay 1/4 chase 1/4; view 1;",
    "fov-slip": "grid 4 x 3; obstacle (1, 1); robot at (0, 0) facing E slip 1/3; goal (3, 2); mover V at (3, 0); "
                "view 2 diamond fov 180;",
    "two-movers-slip": "grid 3 x 3; robot at (0, 0) facing E slip 1/2; goal (2, 2); mover V at (2, 0); "
                       "mover W at (0, 2); view 1;",
    "turning-slip-two-movers": "grid 3 x 3; robot at (0, 0) facing E moves compass slip 1/3; goal (2, 2); "
                               "mover V at (2, 0); mover W at (0, 2); view 1 fov 90;",
    "turning-slip-models": "grid 4 x 3; obstacle (1, 1); robot at (0, 0) facing S moves compass slip 1/2; goal (3, 2); "
                           "mover V at (2, 2) stay 1/4 chase 1/2; mover W at (3, 0); view 2 fov 180;",
}


@pytest.mark.parametrize("name", list(SMALL))
def test_small_worlds_match_the_game(name: str) -> None:
    """Counts and values of the fixed small worlds, both refinements."""
    check_against_the_game(lang.load_string(SMALL[name]))


@pytest.mark.parametrize("name", ["compass", "compass-fov", "heading-fov", "compass-slip", "fov-slip"])
def test_small_worlds_formulas(name: str) -> None:
    """The reveal formulas are exact on the fixed small worlds."""
    check_formulas(lang.load_string(SMALL[name]))


def test_ring_with_slip_is_522_961() -> None:
    """The 2x2 ring of docs/semantics.md 10.2 (R sees the whole grid): the smg's value is 522/961."""
    s = lang.load_string("grid 2 x 2;\nrobot at (0, 0) facing E moves compass slip 1/4;\ngoal (1, 1);\nmover VC at (1, 1);\n")
    text = smg(s)
    assert "3/4:" in text and "1/4:(t'=1)" in text  # the slip as exact rationals
    assert game_value(text) == pytest.approx(522 / 961, abs=1e-9)


def test_slip_is_drawn_before_the_selector() -> None:
    """With slip a moving action whose success changes a status first draws the slip (R's
    module), then the selector resolves the success: so the file has a selector state for
    every such (block, action), more than the stored game's Player-2 states, and the same
    blocks and value."""
    s = lang.load_string(SMALL["compass-slip"])
    plain = replace(s, robot=replace(s.robot, slip=Fraction(0)))
    got, without = storm_smg_counts(smg(s)), storm_smg_counts(smg(plain))
    assert got.blocks == predicted_counts(s).blocks
    assert got.selectors > without.selectors  # the selectors of single-outcome reveals
    assert got == predicted_counts(s)


# --- a compass robot whose slip turns it (symgame.export.game_slip) --------------------------------

TURNING = ("grid 3 x 3; obstacle (1, 1); robot at (0, 0) facing S moves compass slip 1/4; goal (2, 2); "
           "mover V at (2, 0); camera (1, 2); view 2 diamond fov {fov};")
"""The small world of tests/test_compass_fov_slip.py, with a field of view of ``fov`` degrees."""


@pytest.mark.parametrize("fov", [90, 180, 270])
def test_turning_slip_matches_the_game(fov: int) -> None:
    """A compass robot with a field of view that slips faces the chosen direction in both
    outcomes (docs/semantics.md 10.2): Storm's counts of the file are `predicted_counts` (the
    stored game plus one state per recorded choice) and its value the explicit game's."""
    s = lang.load_string(TURNING.format(fov=fov))
    assert build_world(s).slip_turns
    check_against_the_game(s)


@pytest.mark.parametrize("fov", [90, 180, 270])
def test_turning_slip_formulas(fov: int) -> None:
    """The reveal formulas of both outcomes (``new_L``, ``snew_L``, ``ahead_L1``, ``sahead_L1``,
    ``both_L``, ``quiet_L``, ``split_L``) are exact, position by position."""
    check_formulas(lang.load_string(TURNING.format(fov=fov)))


def test_turning_slip_is_not_the_slip_first_game() -> None:
    """The file of `symgame.export.game_steps`, which draws the slip before the adversary's
    reveal and keeps every status on a slip, is another game on this world: its value differs
    from the game's, so the value test above can fail. The adversary's choice before the draw,
    recorded per branch, gives the stored game's Player-2 branches plus one state each."""
    from symgame.explicit.game import build_abstract_game
    from symgame.export.game import PROPERTY
    from symgame.export.game_steps import step_game
    from symgame.world.cells import cell_tables

    s = lang.load_string(TURNING.format(fov=270))
    world = build_world(s)
    value = explicit(s, Refinement.ONE_STEP).game.value  # 0.297358
    slip_first = game_value(step_game(s, world, Refinement.ONE_STEP, PROPERTY))  # 0.256734
    assert abs(slip_first - value) > 1e-2
    text = smg(s)
    assert game_value(text) == pytest.approx(value, abs=TOL)
    assert "3/4:" in text and "1/4:" in text and not re.search(r"\d\.\d", text)  # exact rationals
    game = build_abstract_game(world, cell_tables(world), Refinement.ONE_STEP)
    branches = game.game.n_choices - int(game.game.row_start[game.n_blocks])
    got = storm_smg_counts(text)
    assert got.states == game.game.n_states + branches
    assert got.transitions == game.game.n_transitions + branches
    assert got.blocks == game.n_blocks


def test_docs_excerpt_of_the_turning_slip_is_exported() -> None:
    """The excerpt in docs/export.md ("A compass robot whose slip turns it") is the one-step
    file of the small world with ``fov 90``, line by line."""
    doc = (EXAMPLES.parent / "docs" / "export.md").read_text()
    section = doc[doc.index("### A compass robot whose slip turns it"):]
    block = section[section.index("```\n") + 4:]
    block = block[:block.index("```")]
    exported = {line.strip() for line in smg(lang.load_string(TURNING.format(fov=90))).splitlines()}
    assert block.strip()
    for line in block.strip().splitlines():
        assert line in exported, line


def test_graph_world_numbering_and_labelled_edges() -> None:
    """office_graph.sg: R's node is x in declaration order, one command per labelled edge."""
    s = lang.load_file(EXAMPLES / "office_graph.sg")
    text = smg(s)
    graph = s.graph
    world = build_world(s)
    labels = WorldText(world).action_labels()
    for m, label in enumerate(labels):
        for a, b in WorldText(world).graph_steps(m):
            assert re.search(rf"\[{label}\] t=0 & !done & !pending & !sel_{label} & \(?x={a}\)? -> \(x'={b}\)&\(t'=1\);", text), \
                (graph.names[a], label, graph.names[b])
    assert "y : [0..0] init 0" in text


# --- the examples ---------------------------------------------------------------------------------

NEW_EXAMPLES = ["office_graph.sg", "warehouse_compass.sg", "sc1_forward_camera.sg", "sc1_slip.sg", "sc1_disc_lidar.sg",
                "warehouse_camera_slip.sg"]


@pytest.mark.parametrize("refinement", REFINEMENTS, ids=lambda r: r.value)
@pytest.mark.parametrize("name", NEW_EXAMPLES)
def test_examples_match_the_game(name: str, refinement: Refinement) -> None:
    """Storm's counts and the smg's value of each new example equal the explicit game's."""
    check_against_the_game(lang.load_file(EXAMPLES / name), (refinement,))


def test_office_graph_formulas() -> None:
    """The graph example's formulas, node by node."""
    check_formulas(lang.load_file(EXAMPLES / "office_graph.sg"))


# --- random worlds with the new parameters --------------------------------------------------------


def _new_parameters(scenario: Scenario) -> bool:
    """Return whether the scenario takes the step encoding (not a heading robot at 360 degrees without slip)."""
    r = scenario.robot
    return r.movement is not Movement.HEADING or r.slip != 0 or scenario.fov != 360


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(worlds(max_side=3, ends="random", movers=1, robot_moves=True, sensors=True, mover_models=True).filter(_new_parameters))
def test_random_worlds_match_the_game(scenario: Scenario) -> None:
    """Random worlds up to 3x3 drawing movement, slip, view shape, field of view and mover models."""
    check_against_the_game(scenario)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(worlds(max_side=4, ends="random", movers=2, several_movers_up_to=9, robot_moves=True, sensors=True,
              mover_models=True).filter(_new_parameters))
def test_random_larger_worlds_match_the_game(scenario: Scenario) -> None:
    """The same up to 4x4, with two movers on small grids (slow list)."""
    check_against_the_game(scenario)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(worlds(max_side=4, ends="random", movers=1, robot_moves=True, sensors=True).filter(_new_parameters))
def test_random_worlds_formulas(scenario: Scenario) -> None:
    """The reveal formulas are exact on random worlds with the new parameters."""
    check_formulas(scenario)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(turning_slip_worlds(max_side=3))
def test_random_turning_slip_worlds_match_the_game(scenario: Scenario) -> None:
    """Random worlds with a compass robot whose slip turns it (fov 90, 180 or 270, slip 1/4,
    1/3 or 9/10, view shapes, cameras, mover models): counts, value and formulas."""
    check_against_the_game(scenario)
    check_formulas(scenario)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(graph_worlds(movers=2))
def test_random_graph_worlds_match_the_game(scenario: Scenario) -> None:
    """Random graph worlds (explicit or derived visibility, slip 0 or 1/4, movement models)."""
    check_against_the_game(scenario)
    check_formulas(scenario)


@pytest.mark.parametrize("name", ["sc1_slip.sg", "sc1_forward_camera.sg", "warehouse_compass.sg",
                                  "warehouse_camera_slip.sg"])
def test_step_exports_stay_compact(name: str) -> None:
    """Compact like the heading robot's file (tests/test_export_prism.py::test_export_10x10_is_compact):
    a few commands per free cell and action, formulas per cell, no decimals; SC1 10x10's
    heading-robot file is 75 kB with 226 commands."""
    s = lang.load_file(EXAMPLES / name)
    text = smg(s)
    commands = [line for line in text.splitlines() if line.startswith("  [")]
    assert len(text) < 300_000
    # never one per state (thousands of states here); a robot whose slip turns it has per
    # action and cell a command of R and one of the adversary's chooser (docs/export.md)
    per_cell = 10 if build_world(s).slip_turns else 5
    assert len(commands) <= per_cell * s.free_cell_count
    assert not re.search(r"\d\.\d", text)  # exact rationals only
