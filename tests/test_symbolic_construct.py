"""Symbolic construction (symgame.symbolic.construct) against the explicit engine.

The explicit engine (symgame.explicit) builds the same models state by state with numpy;
its counts and its state sets are the reference here, together with the numbers of
SEMANTICS.md section 5. Symbolic counts come from minterm counting only.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from symgame.world.cells import cell_tables
from symgame.explicit.explore import index_of_keys
from symgame.explicit.game import build_abstract_game, is_absorbing
from symgame.explicit.lifting import build_lifted_chain as explicit_lifted
from symgame.world.routes import naive_actions
from symgame.explicit.mdp import build_fixed_policy_chain, build_world_mdp as explicit_mdp
from symgame.model import Heading, Mover, Refinement, Robot, Scenario
from symgame.solving import reach_probabilities
from symgame.symbolic.construct import (
    ConstructionError,
    build_game,
    build_lifted_chain,
    build_naive_chain,
    build_world_mdp,
    model_counts,
    symbolic_world,
)
from symgame.symbolic.encoding import FAR, KNOWN, VISIBLE
from symgame.symbolic.sparse_convert import chain_to_sparse, state_index, strategy_bdd
from symbolic_orders import ORDERS
from symgame.world import build_world
from strategies import worlds

REFINEMENTS = (Refinement.NONE, Refinement.ONE_STEP)


def scenario(width, height, view=3, movers=None, cameras=(), obstacles=(), start=(0, 0),
             heading=Heading.E, goal=None) -> Scenario:
    """Return an SC1-like scenario (goal and mover start in the lower-right corner by default)."""
    goal = goal or (width - 1, height - 1)
    return Scenario(width=width, height=height, obstacles=frozenset(obstacles),
                    robot=Robot(start, heading, frozenset({goal})), movers=movers or (Mover("VC", goal),),
                    view_range=view, cameras=frozenset(cameras))


WORLDS = {
    "sc1-3x3": scenario(3, 3),
    "sc1-4x4": scenario(4, 4),
    "sc1-6x6-r1": scenario(6, 6, view=1),
    "5x5-obstacles-camera": scenario(5, 5, view=2, obstacles={(2, 2), (1, 3), (3, 0)}, cameras={(3, 1)}),
    "4x4-two-movers": scenario(4, 4, view=1, movers=(Mover("A", (3, 3)), Mover("B", (0, 3)))),
    # a mover walled into a corner has no free neighbour and stays put (SEMANTICS.md s.2)
    "4x3-stuck-mover": scenario(4, 3, view=1, obstacles={(1, 0), (0, 1)}, start=(1, 1), goal=(3, 2),
                                movers=(Mover("A", (0, 0)), Mover("B", (3, 0)))),
}


def explicit_block_keys(sw, game_model, abstract) -> np.ndarray:
    """Return the explicit engine's key of every block of the symbolic game (decoded from bits)."""
    st_ = state_index(game_model)
    world = sw.world
    F = world.grid.n_free
    p = world.grid.index_of[st_.decode("ry"), st_.decode("rx")] * 4 + st_.decode("rh")
    status = []
    for j in range(sw.n_movers):
        k = st_.decode(f"k{j}")
        c = world.grid.index_of[st_.decode(f"my{j}"), st_.decode(f"mx{j}")]
        status.append(np.where(k == VISIBLE, c, np.where(k == KNOWN, F + c, 2 * F)))
    return abstract.space.encode(p, st_.decode("t"), np.stack(status, axis=1)), st_


def check_world(s: Scenario, refinements=REFINEMENTS) -> None:
    """Assert that every symbolic count equals the explicit one on scenario ``s``."""
    world = build_world(s)
    tables = cell_tables(world)
    sw = symbolic_world(world)
    mdp = model_counts(build_world_mdp(sw))
    e = explicit_mdp(world).game
    assert (mdp.states, mdp.choices, mdp.transitions) == (e.n_states, e.n_choices, e.n_transitions)
    for ref in refinements:
        g = build_game(sw, ref)
        c = model_counts(g)
        ab = build_abstract_game(world, tables, ref)
        x = ab.counts
        assert (c.player1_states, c.player2_states, c.choices, c.transitions) == \
               (x.player1_states, x.player2_states, x.choices, x.transitions), ref
        assert c.states == x.states
        assert g.layers == ab.layers  # same breadth-first depth
        keys, _ = explicit_block_keys(sw, g, ab)
        np.testing.assert_array_equal(np.sort(keys), np.sort(ab.block_keys))


@pytest.mark.parametrize("size, states, choices", [(3, 290, 506), (4, 967, 1762)])
def test_world_mdp_has_the_sizes_of_semantics_md(size, states, choices):
    c = model_counts(build_world_mdp(symbolic_world(build_world(scenario(size, size)))))
    assert (c.states, c.choices) == (states, choices)


@pytest.mark.parametrize("name", sorted(WORLDS))
def test_counts_and_blocks_equal_the_explicit_engine(name):
    check_world(WORLDS[name])


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(worlds(ends="random", several_movers_up_to=16, mover_on_start=True))
def test_counts_equal_the_explicit_engine_on_random_worlds(s):
    check_world(s)


def test_every_variable_order_gives_the_same_model():
    s = WORLDS["4x4-two-movers"]
    world = build_world(s)
    seen = set()
    for order in ORDERS:
        sw = symbolic_world(world, order)
        c = model_counts(build_game(sw, Refinement.ONE_STEP))
        seen.add((c.player1_states, c.player2_states, c.choices, c.transitions, c.merged_choices))
    assert len(seen) == 1


@pytest.mark.parametrize("name", ["5x5-obstacles-camera", "4x4-two-movers", "sc1-6x6-r1"])
@pytest.mark.parametrize("refinement", REFINEMENTS)
def test_transitions_are_distributions_on_valid_choices(name, refinement):
    sw = symbolic_world(build_world(WORLDS[name]))
    g = build_game(sw, refinement)
    enc = sw.enc
    mass = g.transitions.exist(g.y_bits)
    assert mass.equal_sup_norm(enc.to_add(g.valid), 1e-12)
    # the representatives are valid choices, and every Player-2 state keeps at least one
    assert g.choice_reps & ~g.valid == enc.false
    x, a, c = g.x_vars, g.a_vars, g.c_vars
    assert enc.exist(c, g.choice_reps) == enc.exist(c, g.valid)
    m = build_world_mdp(sw)
    assert m.transitions.exist(m.y_bits).equal_sup_norm(enc.to_add(m.valid), 1e-12)


def random_block_strategy(rng, world, abstract) -> np.ndarray:
    """Return a random enabled movement per block (MOVE/STAY elsewhere, as the explicit engine labels them)."""
    space = abstract.space
    p, t, status = space.decode(abstract.block_keys)
    actions = np.full(abstract.n_blocks, 3, dtype=np.int64)
    goal, coll = is_absorbing(world, space, p, status)
    actions[goal | coll] = 4
    r = np.flatnonzero((t == 0) & ~goal & ~coll)
    succ = world.robot.succ[p[r]]  # (n, 3), -1 where disabled
    scores = rng.random(succ.shape) + (succ >= 0)  # enabled movements score above 1
    actions[r] = np.argmax(scores, axis=1)
    return actions


@pytest.mark.parametrize("name", ["5x5-obstacles-camera", "4x4-two-movers", "sc1-6x6-r1"])
@pytest.mark.parametrize("refinement", REFINEMENTS)
def test_lifted_chain_of_a_random_strategy_equals_the_explicit_lifting(name, refinement):
    rng = np.random.default_rng(abs(hash((name, refinement.value))) % 2**32)
    world = build_world(WORLDS[name])
    tables = cell_tables(world)
    ab = build_abstract_game(world, tables, refinement)
    actions = random_block_strategy(rng, world, ab)
    ex = explicit_lifted(world, tables, ab, actions).chain
    sw = symbolic_world(world)
    g = build_game(sw, refinement)
    keys, states = explicit_block_keys(sw, g, ab)
    mine = actions[index_of_keys(ab.block_keys, keys)]
    sigma = strategy_bdd(sw.enc, states, mine, select=(states.decode("t") == 0) & (mine < 3))
    lifted = build_lifted_chain(sw, sigma, refinement)
    c = model_counts(lifted)
    assert (c.states, c.transitions) == (ex.n_states, ex.n_transitions)
    view = chain_to_sparse(lifted)
    v_sym = reach_probabilities(view.game)[view.game.initial]
    v_ex = reach_probabilities(ex)[ex.initial]
    assert v_sym == pytest.approx(v_ex, abs=1e-9)


def test_naive_chain_equals_the_explicit_one():
    for name in ("5x5-obstacles-camera", "4x4-two-movers"):
        world = build_world(WORLDS[name])
        acts = naive_actions(world)
        c = model_counts(build_naive_chain(symbolic_world(world), acts))
        e = build_fixed_policy_chain(world, acts).game
        assert (c.states, c.transitions) == (e.n_states, e.n_transitions)


def test_lifting_a_strategy_that_misses_a_block_fails_loudly():
    world = build_world(WORLDS["sc1-6x6-r1"])
    sw = symbolic_world(world)
    g = build_game(sw, Refinement.ONE_STEP)
    states = state_index(g)
    t = states.decode("t")
    acts = np.full(states.n, 1)  # always turn left: enabled everywhere
    keep = t == 0
    initial = states.index(sw.enc.enumerate(g.initial, [states.x_vars]).key(0))
    keep[initial] = False  # forget the initial block, at R's turn
    sigma = strategy_bdd(sw.enc, states, acts, select=keep)
    with pytest.raises(ConstructionError):
        build_lifted_chain(sw, sigma, Refinement.ONE_STEP)


def test_initial_block_forgets_an_unseen_mover():
    # the mover starts out of view: the initial block is far, the lifted state knows its cell
    s = scenario(6, 6, view=1)
    sw = symbolic_world(build_world(s))
    g = build_game(sw, Refinement.ONE_STEP)
    enc = sw.enc
    assert g.initial & enc.eq("k0", FAR) & enc.eq("mx0", 0) & enc.eq("my0", 0) == g.initial
    assert enc.count(g.initial, g.x_vars) == 1
