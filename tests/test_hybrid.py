"""The hybrid engine (symbolic construction, sparse solving) against the explicit engine.

Game, MDP and naive values and every count must agree with the explicit engine. The
lifted chain depends on the strategy, and two engines may break ties between equally good
actions differently, so the hybrid's lifted chain is compared with the explicit lifting
of the hybrid's own strategy (converted block by block).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import lang
from symgame.world.cells import cell_tables
from symgame.explicit.engine import ExplicitEngine
from symgame.explicit.explore import index_of_keys
from symgame.explicit.game import build_abstract_game
from symgame.explicit.lifting import build_lifted_chain
from symgame.model import Mover, Refinement, Region, Scenario
from symgame.progress import silent
from symgame.results import ModelTooLarge, SolveOptions, UnsupportedError
from symgame.solving import reach_probabilities, solve_game
from symgame.solving.sparse import PLAYER1
from symgame.symbolic.construct import build_game, build_world_mdp, model_counts, symbolic_world
from symgame.symbolic.encoding import KNOWN, VISIBLE
from symgame.sizes import resident_memory
from symgame.symbolic.hybrid import HybridEngine, conversion_bytes
from symgame.symbolic.sparse_convert import game_to_sparse
from symgame.world import build_world
from strategies import worlds
from test_symbolic_construct import WORLDS, scenario

TOL = 1e-6
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
# small sizes for the examples' constants (W x H grids, N x N crosses, 4 x L corridors)
OVERRIDES = {"W": 5, "H": 4, "N": 6, "L": 6}
# files too large for the quick run (25 x 25 maps without constants to shrink them)
TOO_LARGE = {"sc3_random_s1.sg", "sc3_random_s2.sg", "sc3_random_s3.sg"}


def both(s: Scenario, refinement: Refinement, **kw):
    o = SolveOptions(refinement=refinement, **kw)
    return ExplicitEngine().solve(s, o, silent()), HybridEngine().solve(s, o, silent())


def explicit_lifting_of(hybrid_result, refinement: Refinement):
    """Return the explicit lifted chain of the hybrid's strategy."""
    strat = hybrid_result.strategy
    world, st = strat.world, strat.states
    tables = cell_tables(world)
    ab = build_abstract_game(world, tables, refinement)
    F = world.grid.n_free
    p = world.robot.position_of(world.grid.index_of[st.decode("ry"), st.decode("rx")], st.decode("rh"))
    status = []
    for j in range(strat.sw.n_movers):
        k = st.decode(f"k{j}")
        c = world.grid.index_of[st.decode(f"my{j}"), st.decode(f"mx{j}")]
        status.append(np.where(k == VISIBLE, c, np.where(k == KNOWN, F + c, 2 * F)))
    idx = index_of_keys(ab.block_keys, ab.space.encode(p, st.decode("t"), np.stack(status, axis=1)))
    assert np.all(idx >= 0) and np.unique(idx).size == ab.n_blocks == st.n  # the same blocks
    actions = np.empty(ab.n_blocks, dtype=np.int64)
    actions[idx] = strat.actions
    return build_lifted_chain(world, tables, ab, actions).chain


def assert_same(e, h, refinement: Refinement) -> None:
    """Assert equal values and counts; the lifted chain via the hybrid's strategy."""
    for name in ("game", "mdp", "naive"):
        a, b = getattr(e, name), getattr(h, name)
        if a is None:
            assert b is None
            continue
        assert b.value == pytest.approx(a.value, abs=TOL), name
        assert (b.states, b.choices, b.transitions) == (a.states, a.choices, a.transitions), name
    for key in ("player1_states", "player2_states", "stored_choices", "stored_transitions"):
        assert h.game.details[key] == e.game.details[key], key
    if h.lifted is not None:
        chain = explicit_lifting_of(h, refinement)
        assert (h.lifted.states, h.lifted.transitions) == (chain.n_states, chain.n_transitions)
        assert h.lifted.value == pytest.approx(reach_probabilities(chain)[chain.initial], abs=TOL)
        # the hybrid's and the explicit engine's strategies are both optimal in the game
        assert h.game.value <= h.lifted.value + TOL and e.game.value <= e.lifted.value + TOL


@pytest.mark.parametrize("name", sorted(WORLDS))
@pytest.mark.parametrize("refinement", [Refinement.NONE, Refinement.ONE_STEP])
def test_hybrid_equals_explicit(name, refinement):
    e, h = both(WORLDS[name], refinement)
    assert_same(e, h, refinement)
    assert h.game.details["bdd_nodes"] > 0 and h.game.details["add_nodes"] > 0


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(worlds(ends="random", several_movers_up_to=16, mover_on_start=True))
def test_hybrid_equals_explicit_on_random_worlds(s):
    e, h = both(s, Refinement.ONE_STEP)
    assert_same(e, h, Refinement.ONE_STEP)


def example_files() -> list:
    """Return every example file; the large ones only run with ``-m slow``."""
    return [pytest.param(p, marks=pytest.mark.slow) if p.name in TOO_LARGE else p
            for p in sorted(EXAMPLES.glob("*.sg"))]


@pytest.mark.parametrize("path", example_files(), ids=lambda p: p.name)
def test_hybrid_equals_explicit_on_example_files(path):
    text = path.read_text()
    overrides = {k: v for k, v in OVERRIDES.items() if f"const {k} " in text}
    s = lang.load_file(path, overrides)
    refinement = s.refinement if s.refinement in (Refinement.NONE, Refinement.ONE_STEP) else Refinement.ONE_STEP
    e, h = both(s, refinement, mdp=s.width * s.height <= 30)
    assert_same(e, h, refinement)


def test_merged_choices_do_not_change_the_game_value():
    sw = symbolic_world(build_world(WORLDS["5x5-obstacles-camera"]))
    g = build_game(sw, Refinement.ONE_STEP)
    full, merged = game_to_sparse(g, merged=False), game_to_sparse(g, merged=True)
    assert merged.game.n_choices < full.game.n_choices
    v_full = solve_game(full.game).values[full.game.initial]
    v_merged = solve_game(merged.game).values[merged.game.initial]
    assert v_merged == pytest.approx(v_full, abs=1e-9)


def test_observation_strategy_covers_the_same_observations():
    s = WORLDS["5x5-obstacles-camera"]
    e, h = both(s, Refinement.ONE_STEP, lift=False, mdp=False, naive=False)
    mine = h.strategy.observation_table("x")
    theirs = e.strategy.observation_table("x")
    assert mine.table.keys() == theirs.table.keys()
    assert set(mine.table.values()) <= {"fwd", "left", "right"}


def test_a_model_over_the_memory_limit_is_refused_with_its_exact_counts():
    # the state limit, a history cap of 0 and the history strategy's table: tests/engine_contract.py
    s = WORLDS["sc1-4x4"]
    limit = resident_memory() + 1000  # any model needs more than 1000 bytes on top of what is in use
    with pytest.raises(ModelTooLarge, match=r"the game has 2,662 states and [\d,]+ sparse transition entries "
                                            r"\(exact counts.*--max-memory\); use a smaller grid"):
        HybridEngine(max_memory=limit).solve(s, SolveOptions(), silent())


def test_a_lifted_chain_over_the_memory_limit_is_refused_after_the_game():
    s = scenario(10, 10, view=1)
    engine = HybridEngine()
    conversion = engine.checker.converter
    kinds: list[str] = []
    original = conversion.convert

    def convert(kind, built):  # the game within the limit, the lifted chain over it
        kinds.append(kind)
        conversion.max_memory = 2**62 if kind == "game" else 1
        return original(kind, built)

    conversion.convert = convert
    with pytest.raises(ModelTooLarge, match="the lifted chain has .* use --no-lift"):
        engine.solve(s, SolveOptions(naive=False, mdp=False), silent())
    assert kinds == ["game", "lifted"]


def test_an_mdp_over_the_memory_limit_is_skipped_with_a_note():
    s = scenario(10, 10, view=1)
    sw = symbolic_world(build_world(s))
    game = conversion_bytes("game", model_counts(build_game(sw, Refinement.ONE_STEP)))
    mdp = conversion_bytes("mdp", model_counts(build_world_mdp(sw)))
    lifted_bound = 2 * game  # the lifted chain of this world is far smaller than the MDP
    assert max(game, lifted_bound) < mdp  # hidden movers: the MDP is the larger model here
    engine = HybridEngine()
    conversion = engine.checker.converter
    original = conversion.convert

    def convert(kind, built):  # what is in use changes from run to run: limit the MDP only
        conversion.max_memory = resident_memory() + (mdp + lifted_bound) // 2 if kind == "mdp" else 2**62
        return original(kind, built)

    conversion.convert = convert
    r = engine.solve(s, SolveOptions(naive=False), silent())
    assert r.game is not None and r.lifted is not None and r.mdp is None
    assert any(note.startswith("mdp not solved") and "--max-memory" in note for note in r.checks)


def test_a_state_wider_than_one_key_is_refused_before_building():
    # 17 regions for each of two movers: 34 history bits on top of the cells
    s = scenario(10, 10, view=1)
    cells = [(x, y) for y in range(10) for x in range(10)]
    regions = tuple(Region(f"r{k}", frozenset(cells[k::17])) for k in range(17))
    s = dataclasses.replace(s, movers=(Mover("A", (9, 9)), Mover("B", (0, 9))), regions=regions)
    with pytest.raises(UnsupportedError, match=r"needs \d+ bits, more than the 62"):
        HybridEngine().solve(s, SolveOptions(refinement=Refinement.REGIONS), silent())


def test_compass_dead_end_counts_the_same_in_both_engines():
    """A compass robot in a dead end has a single enabled action whose step gives a far mover
    several outcomes. docs/counting.md: that (block, action) keeps its own Player-2 state and
    the block stays Player 1's (it is at R's turn), in the hybrid engine as in the explicit
    one. The hybrid engine once made the block itself the Player-2 state, one stored choice
    and one transition fewer (215 / 282 against 216 / 283 here)."""
    s = lang.load_string("grid 4 x 3;\nobstacle (1, 1);\nobstacle (1, 2);\n"
                         "robot at (0, 2) facing N moves compass;\ngoal (3, 0);\n"
                         "mover VC at (3, 2);\nview 1;\n")
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        e, h = both(s, refinement, naive=False)
        assert_same(e, h, refinement)
        assert (h.game.details["stored_choices"], h.game.details["stored_transitions"]) == (
            e.game.details["stored_choices"], e.game.details["stored_transitions"])
    assert (e.game.details["stored_choices"], e.game.details["stored_transitions"]) == (216, 283)
    # the dead end's block is at R's turn and owned by Player 1 in the hybrid's sparse game
    sw = symbolic_world(build_world(s))
    view = game_to_sparse(build_game(sw, Refinement.ONE_STEP))
    r_turn = view.states.decode("t") == 0
    assert np.all(view.game.player[:view.states.n][r_turn] == PLAYER1)
