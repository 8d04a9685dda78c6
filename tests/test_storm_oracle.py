"""Storm as an independent oracle for symgame's values (SEMANTICS.md sections 5, 6 and 8).

symgame exports its models in PRISM syntax (`symgame.export.prism`); Storm (stormpy 2.0)
parses and builds them with its own front end and model builder, and checks them with its
own solvers:

* world MDP: ``Pmax=? [ !"collision" U "goal" ]`` equals the explicit engine's MDP value and,
  for SC1 3x3 / 4x4, SEMANTICS.md's 0.832264 / 0.955596;
* lifted chain: ``P=? [ !"collision" U "goal" ]`` of the exported DTMC equals the explicit
  engine's lifted value (`ExplicitEngine().solve(...).lifted.value`);
* abstract game: Storm 2.0 builds PRISM-games SMGs but cannot model-check them (its rPATL
  checker accepts no probability operator; reward/LRA queries raise "Not implemented"), so
  the SMG that Storm builds is solved here by a small value iteration written for this test,
  and compared with the explicit game value, SEMANTICS.md's numbers and a hand-computed case.

Storm settings: small models are built with exact rational numbers
(``stormpy.build_model[stormpy.Rational]``) and checked in exact mode
(``stormpy.environments.exact()``); random and example worlds use the sound environment
(``stormpy.environments.sound()``, sound value iteration whose result is within the
precision of the true value) with an absolute precision of 1e-10, because exact mode takes
seconds per thousand states. Tolerance of every comparison: 1e-6.
"""

from __future__ import annotations

import glob
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import stormpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import worlds
from test_export_prism import SC1_3, SC1_4, SCENARIOS, make, storm_model, storm_smg_counts

from symgame.explicit.engine import ExplicitEngine
from symgame.export.game import predicted_counts
from symgame.export.prism import export, lifted_dtmc
from symgame.model import Heading, Movement, Refinement, Scenario
from symgame.progress import Progress
from symgame.results import SolveOptions, SolveResult

TOL = 1e-6
MDP_PROPERTY = 'Pmax=? [ !"collision" U "goal" ]'
CHAIN_PROPERTY = 'P=? [ !"collision" U "goal" ]'
KNOWN_VALUES = {"sc1-3x3": 0.832264, "sc1-4x4": 0.955596}  # SEMANTICS.md section 5


def sound_environment():
    """Return Storm's sound environment with an absolute precision of 1e-10."""
    env = stormpy.environments.sound()
    minmax = env.solver().min_max()
    minmax.precision = stormpy.Rational("1/10000000000")
    minmax.relative_termination_criterion = False
    native = env.solver().native()
    native.precision = stormpy.Rational("1/10000000000")
    native.relative_termination_criterion = False
    return env


def storm_value(text: str, prop: str, *, exact: bool) -> float:
    """Return Storm's value of ``prop`` in the initial state of the PRISM model ``text``."""
    model, props = storm_model(text, prop, exact=exact)
    env = stormpy.environments.exact() if exact else sound_environment()
    result = stormpy.model_checking(model, props[0], environment=env, only_initial_states=True)
    return float(result.get_value(model.initial_states[0]))


def explicit(scenario: Scenario, refinement: Refinement = Refinement.ONE_STEP) -> SolveResult:
    """Return the explicit engine's results (game, lifted chain, MDP) for ``scenario``."""
    options = SolveOptions(refinement=refinement, naive=False, tolerance=1e-10)
    return ExplicitEngine().solve(scenario, options, Progress(stream=None))


def lifted_text(scenario: Scenario, result: SolveResult) -> str:
    """Return the exported lifted chain of the strategy in ``result``."""
    return lifted_dtmc(scenario, result.strategy.observation_table())


# --- the abstract game: Storm builds, this test solves ---------------------------------------


def storm_game(text: str):
    """Return ``(player, row_start, matrix, goal, bad, initial)`` of the SMG Storm builds.

    ``player`` is 0 for Storm's first player (``p1``, the maximiser), 1 for ``p2``.
    """
    model, _ = storm_model(text)
    mat = model.transition_matrix
    n = model.nr_states
    row_start = np.array([mat.get_row_group_start(s) for s in range(n)] + [mat.nr_rows], dtype=np.int64)
    rows, cols, vals = [], [], []
    for r in range(mat.nr_rows):  # test-side conversion of a small game
        for entry in mat.get_row(r):
            rows.append(r)
            cols.append(entry.column)
            vals.append(float(entry.value))
    matrix = sp.csr_array((vals, (rows, cols)), shape=(mat.nr_rows, n))
    player = np.array([model.get_player_of_state(s) for s in range(n)], dtype=np.int64)
    goal = np.zeros(n, dtype=bool)
    goal[list(model.labeling.get_states("goal"))] = True
    bad = np.zeros(n, dtype=bool)
    bad[list(model.labeling.get_states("collision"))] = True
    return player, row_start, matrix, goal, bad & ~goal, int(model.initial_states[0])


def game_value(text: str, max_iterations: int = 200_000) -> float:
    """Return the value of ``<<p1>> Pmax=? [ !"collision" U "goal" ]`` of the SMG ``text``.

    Plain value iteration from 0 (it increases to the least fixpoint, which is the value of
    the reach-avoid game): ``V(s) = max / min over choices of sum P(s, c, s') V(s')``, with
    goal states 1 and collision states 0, until no value moves by more than 1e-14.
    """
    player, row_start, matrix, goal, bad, initial = storm_game(text)
    v = goal.astype(float)
    starts = row_start[:-1]
    for _ in range(max_iterations):
        q = matrix @ v
        new = np.where(player == 0, np.maximum.reduceat(q, starts), np.minimum.reduceat(q, starts))
        new[goal], new[bad] = 1.0, 0.0
        if np.max(np.abs(new - v)) < 1e-14:
            return float(new[initial])
        v = new
    raise AssertionError("value iteration did not converge")


# --- the world MDP -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_mdp_value(name: str) -> None:
    """Storm's exact Pmax of the exported world MDP equals the explicit MDP value."""
    scenario = SCENARIOS[name]
    value = storm_value(export(scenario, "prism-mdp", SolveOptions()), MDP_PROPERTY, exact=True)
    assert value == pytest.approx(explicit(scenario).mdp.value, abs=TOL)
    if name in KNOWN_VALUES:
        assert value == pytest.approx(KNOWN_VALUES[name], abs=TOL)


def test_pomdp_as_mdp_value() -> None:
    """The POMDP export, checked fully observably, has the MDP's value."""
    text = export(SC1_3, "prism-pomdp", SolveOptions())
    model, props = storm_model(text, MDP_PROPERTY)
    result = stormpy.model_checking(model, props[0], force_fully_observable=True, environment=sound_environment())
    assert result.get_value(model.initial_states[0]) == pytest.approx(KNOWN_VALUES["sc1-3x3"], abs=TOL)


# --- the lifted chain ----------------------------------------------------------------------------


@pytest.mark.parametrize("refinement", [Refinement.NONE, Refinement.ONE_STEP])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_lifted_value(name: str, refinement: Refinement) -> None:
    """Storm's exact P of the exported lifted chain equals the explicit lifted value."""
    scenario = SCENARIOS[name]
    result = explicit(scenario, refinement)
    value = storm_value(lifted_text(scenario, result), CHAIN_PROPERTY, exact=True)
    assert value == pytest.approx(result.lifted.value, abs=TOL)
    if name in KNOWN_VALUES:  # fully observable with r = 3: lifted = MDP value
        assert value == pytest.approx(KNOWN_VALUES[name], abs=TOL)


# --- the abstract game ---------------------------------------------------------------------------


@pytest.mark.parametrize("refinement", [Refinement.NONE, Refinement.ONE_STEP])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_game_value(name: str, refinement: Refinement) -> None:
    """The value of the SMG that Storm builds equals the explicit game value."""
    scenario = SCENARIOS[name]
    value = game_value(export(scenario, "prism-smg", SolveOptions(refinement=refinement)))
    assert value == pytest.approx(explicit(scenario, refinement).game.value, abs=TOL)
    if name in KNOWN_VALUES:  # fully observable with r = 3: game = MDP value
        assert value == pytest.approx(KNOWN_VALUES[name], abs=TOL)


def test_game_value_by_hand() -> None:
    """A case small enough to solve by hand: the game value is exactly 1/4.

    3x3 grid, obstacles (0, 0) and (0, 2), R at (2, 2) facing E, goal (1, 2) (west of R),
    VC at (2, 1), view range 0 (R sees only its own cell). R needs two turns and one step.
    After each of R's turns the adversary puts the hidden VC on (1, 2), whose free
    neighbours are (1, 1) and R's cell: it hits R with probability 1/2, twice. The step onto
    the goal counts before the VC moves (and a VC appearing there would count as goal). Any
    other route needs a step onto a non-goal cell, where the adversary lets the VC appear.
    """
    scenario = make(3, 3, obstacles={(0, 0), (0, 2)}, start=(2, 2), goal=(1, 2), movers=((2, 1),),
                    view_range=0)
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        assert game_value(export(scenario, "prism-smg", SolveOptions(refinement=refinement))) == pytest.approx(0.25, abs=1e-12)
        assert explicit(scenario, refinement).game.value == pytest.approx(0.25, abs=TOL)


def test_storm_cannot_check_smg() -> None:
    """Document the limitation: Storm 2.0's SMG checker does not answer probability queries.

    If this test starts failing, Storm has learnt to check SMGs: compare its value directly.
    """
    model, props = storm_model(export(SC1_3, "prism-smg", SolveOptions()), '<<p1>> Pmax=? [ !"collision" U "goal" ]')
    assert stormpy.model_checking(model, props[0]) is None


# --- random small worlds -------------------------------------------------------------------------


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(ends="random", movers=1))
def test_random_worlds(scenario: Scenario) -> None:
    """On random worlds up to 5x5, Storm's MDP and lifted values equal the explicit ones."""
    result = explicit(scenario)
    mdp = storm_value(export(scenario, "prism-mdp", SolveOptions()), MDP_PROPERTY, exact=False)
    assert mdp == pytest.approx(result.mdp.value, abs=TOL)
    lifted = storm_value(lifted_text(scenario, result), CHAIN_PROPERTY, exact=False)
    assert lifted == pytest.approx(result.lifted.value, abs=TOL)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(max_side=4, ends="random", movers=1))
def test_random_worlds_game(scenario: Scenario) -> None:
    """On random worlds up to 4x4, the SMG's value equals the explicit game value."""
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        value = game_value(export(scenario, "prism-smg", SolveOptions(refinement=refinement)))
        assert value == pytest.approx(explicit(scenario, refinement).game.value, abs=TOL)


# --- the example scenario files ------------------------------------------------------------------

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
MAX_FREE_CELLS = 200
FAST_FREE_CELLS = 60


def _example_params() -> list:
    """Return one parameter per example file with at most `MAX_FREE_CELLS` free cells.

    Files of more than `FAST_FREE_CELLS` free cells are marked slow (seconds each).
    """
    try:
        import lang
    except ImportError:  # no language front end: the fixed scenarios above cover the export
        return []
    params = []
    for path in sorted(glob.glob(str(EXAMPLES / "*.sg"))):
        scenario = lang.load_file(path)
        if scenario.free_cell_count > MAX_FREE_CELLS:
            continue
        marks = [pytest.mark.slow] if scenario.free_cell_count > FAST_FREE_CELLS else []
        params.append(pytest.param(path, id=Path(path).stem, marks=marks))
    return params


@pytest.mark.parametrize("path", _example_params())
def test_examples(path: str) -> None:
    """Storm's MDP and lifted values of each small example equal the explicit engine's.

    The explicit engine builds the none and one-step games only, so a file asking for
    another refinement is checked with the one-step strategy.
    """
    import lang

    scenario = lang.load_file(path)
    refinement = scenario.refinement if scenario.refinement in (Refinement.NONE, Refinement.ONE_STEP) else Refinement.ONE_STEP
    result = explicit(scenario, refinement)
    mdp = storm_value(export(scenario, "prism-mdp", SolveOptions()), MDP_PROPERTY, exact=False)
    assert mdp == pytest.approx(result.mdp.value, abs=TOL)
    lifted = storm_value(lifted_text(scenario, result), CHAIN_PROPERTY, exact=False)
    assert lifted == pytest.approx(result.lifted.value, abs=TOL)


def test_sc1_4x4_game_matches_semantics() -> None:
    """SC1 4x4 end to end through the CLI-facing `export`: all three exported values agree."""
    result = explicit(SC1_4)
    assert game_value(export(SC1_4, "prism-smg", SolveOptions())) == pytest.approx(0.955596, abs=TOL)
    assert storm_value(export(SC1_4, "prism-dtmc", SolveOptions(), result.strategy), CHAIN_PROPERTY,
                       exact=True) == pytest.approx(
        result.lifted.value, abs=TOL)


# --- model sizes: the compact smg and the lifted chain (issue: compact exports) -----------------


def test_game_forced_reveal() -> None:
    """A step whose only outcome reveals the far mover needs no selector state.

    4x1 corridor, view range 2: from (0, 0) only (3, 0) is hidden, and the step to (1, 0)
    makes it visible, so the far mover must appear there.
    """
    scenario = make(4, 1, start=(0, 0), heading=Heading.E, goal=(3, 0), movers=((3, 0),), view_range=2)
    text = export(scenario, "prism-smg", SolveOptions())
    assert "[fwd] !sel & k1=2 & new_3_0 ->" in text
    assert storm_smg_counts(text) == predicted_counts(scenario)
    assert game_value(text) == pytest.approx(explicit(scenario).game.value, abs=TOL)


@pytest.mark.slow
def test_game_sc1_10x10() -> None:
    """SC1 10x10: the export has the solved game's size, far below the paper's game
    (Player-1 plus Player-2 states), and the game value."""
    scenario = make(10, 10)
    text = export(scenario, "prism-smg", SolveOptions())
    got = storm_smg_counts(text)
    assert got == predicted_counts(scenario)
    result = explicit(scenario)
    paper_states = result.game.details["player1_states"] + result.game.details["player2_states"]
    assert got.states <= paper_states
    assert got.states < 1.02 * got.blocks  # selector states are few
    assert game_value(text) == pytest.approx(result.game.value, abs=TOL)


def concrete_counts(result: SolveResult) -> tuple[int, int]:
    """Return the states and transitions of symgame's lifted chain with its memory left out.

    A lifted state is ``(concrete state, memory)``, the memory the least significant
    digits of its key (`symgame.explicit.lifting`); the exported chain has concrete states.
    """
    from symgame.explicit.lifting import FAR

    lifted = result.strategy.lifted
    space = result.strategy.abstract.space
    concrete = lifted.keys // (FAR + space.n_info) ** space.n_movers
    _, ids = np.unique(concrete, return_inverse=True)
    matrix = lifted.chain.matrix.tocoo()
    src = lifted.chain.row_start.searchsorted(matrix.row, side="right") - 1
    pairs = np.unique(ids[src].astype(np.int64) * ids.size + ids[matrix.col])
    return int(ids.max()) + 1, int(pairs.size)


@pytest.mark.parametrize(("name", "refinement"), [
    ("two-movers-3x3", Refinement.NONE), ("obstacle-camera-4x4", Refinement.ONE_STEP),
    ("corridor-4x6", Refinement.ONE_STEP)])
def test_lifted_dtmc_counts(name: str, refinement: Refinement) -> None:
    """The exported chain is never larger than symgame's lifted chain: its states are the
    lifted states without the one-step memory (fewer where the memory differs)."""
    scenario = SCENARIOS.get(name) or make(4, 6, start=(0, 0), heading=Heading.S, view_range=3)
    result = explicit(scenario, refinement)
    model, _ = storm_model(lifted_text(scenario, result))
    assert (model.nr_states, model.nr_transitions) == concrete_counts(result)
    assert model.nr_states <= result.lifted.states
    assert model.nr_transitions <= result.lifted.transitions
    if name == "corridor-4x6" and refinement is Refinement.ONE_STEP:
        assert model.nr_states < result.lifted.states  # states that differ only in the memory


def test_game_two_movers_with_selectors() -> None:
    """Two movers hidden at once: the selectors' composed choices (one per combination of
    the movers' outcomes) give the predicted size and the game value."""
    scenario = make(4, 4, movers=((3, 3), (0, 3)), view_range=1)
    text = export(scenario, "prism-smg", SolveOptions())
    counts = storm_smg_counts(text)
    assert counts.selectors > 0
    assert counts == predicted_counts(scenario)
    assert game_value(text) == pytest.approx(explicit(scenario).game.value, abs=TOL)


# --- robot movement and slip (docs/semantics.md section 10.2) ---------------------------------


@st.composite
def moving_worlds(draw):
    """Draw a small world with a drawn movement (heading or compass) and an exact slip."""
    scenario = draw(worlds(max_side=4, ends="random", movers=1))
    movement = draw(st.sampled_from([Movement.HEADING, Movement.COMPASS]))
    slip = draw(st.sampled_from([Fraction(0), Fraction(1, 4), Fraction(2, 3)]))
    return replace(scenario, robot=replace(scenario.robot, movement=movement, slip=slip))


def test_ring_with_slip_is_522_961_in_storm() -> None:
    """Storm's exact values of the 2x2 ring (tests/test_robot_moves.py derives 522/961 by hand)."""
    import lang

    scenario = lang.load_string("grid 2 x 2;\nrobot at (0, 0) facing E moves compass slip 1/4;\n"
                                "goal (1, 1);\nmover VC at (1, 1);\n")
    text = export(scenario, "prism-mdp", SolveOptions())
    assert "3/4:(x'=x+1) + 1/4:true" in text  # the slip is written as an exact rational
    model, props = storm_model(text, MDP_PROPERTY, exact=True)
    result = stormpy.model_checking(model, props[0], environment=stormpy.environments.exact(),
                                    only_initial_states=True)
    assert str(result.get_value(model.initial_states[0])) == "522/961"
    result = explicit(scenario)
    assert storm_value(lifted_text(scenario, result), CHAIN_PROPERTY, exact=True) == pytest.approx(522 / 961, abs=TOL)


def assert_storm_agrees(scenario: Scenario) -> None:
    """Assert Storm's MDP, POMDP-as-MDP and lifted-chain values of ``scenario``'s exports equal
    the explicit engine's, and the soundness chain game <= lifted <= MDP."""
    result = explicit(scenario)
    mdp = storm_value(export(scenario, "prism-mdp", SolveOptions()), MDP_PROPERTY, exact=False)
    assert mdp == pytest.approx(result.mdp.value, abs=TOL)
    model, props = storm_model(export(scenario, "prism-pomdp", SolveOptions()), MDP_PROPERTY)
    pomdp = stormpy.model_checking(model, props[0], force_fully_observable=True, environment=sound_environment())
    assert pomdp.get_value(model.initial_states[0]) == pytest.approx(result.mdp.value, abs=TOL)
    lifted = storm_value(lifted_text(scenario, result), CHAIN_PROPERTY, exact=False)
    assert lifted == pytest.approx(result.lifted.value, abs=TOL)
    assert result.game.value <= result.lifted.value + TOL <= result.mdp.value + 2 * TOL


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(moving_worlds())
def test_random_worlds_with_movement_and_slip(scenario: Scenario) -> None:
    """Storm's MDP, POMDP-as-MDP and lifted-chain values equal the explicit ones (compass, slip)."""
    assert_storm_agrees(scenario)


def test_smg_export_takes_compass_and_slip() -> None:
    """The SMG encodes a compass robot and slip (symgame.export.game_steps): Storm's build has
    the predicted size and the explicit game value (tests/test_export_smg_steps.py has more)."""
    scenario = SCENARIOS["sc1-3x3"]
    for robot in (replace(scenario.robot, movement=Movement.COMPASS), replace(scenario.robot, slip=Fraction(1, 2))):
        s = replace(scenario, robot=robot)
        text = export(s, "prism-smg", SolveOptions())
        assert storm_smg_counts(text) == predicted_counts(s)
        assert game_value(text) == pytest.approx(explicit(s).game.value, abs=TOL)
