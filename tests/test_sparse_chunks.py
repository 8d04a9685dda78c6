"""The hybrid engine's streamed conversion: the same CSR arrays as the whole-model conversion.

`symgame.symbolic.sparse_convert` lists a model chunk by chunk (blocks of source states);
tests/sparse_reference.py is the conversion as it was, listing the whole transition ADD
at once. With a tiny chunk size every model is cut into many chunks (down to one state
each), and every array of the result must be identical (the indices now int32).
"""

from __future__ import annotations

import numpy as np
import pytest

from symgame.model import Refinement
from symgame.symbolic.construct import (build_game, build_lifted_chain, build_naive_chain, build_world_mdp,
                                        symbolic_world)
from symgame.symbolic.sparse_convert import (ConversionError, _one_player, game_to_sparse, source_chunks,
                                             state_index, strategy_bdd)
from symgame.world import build_world
from sparse_reference import game_to_sparse_whole, one_player_whole
from test_symbolic_construct import WORLDS, naive_actions

CHUNKS = (300, 5000, 10**9)
"""Chunk sizes: a few entries per chunk on the smallest world (below), hundreds here (~10 ms per chunk)."""


def same_view(a, b) -> None:
    """Assert that two `SparseView`s have identical arrays."""
    ga, gb = a.game, b.game
    for name in ("player", "row_start", "goal", "bad", "choice_label"):
        x, y = getattr(ga, name), getattr(gb, name)
        if x is None or y is None:
            assert x is None and y is None, name
            continue
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert ga.initial == gb.initial
    ma, mb = ga.matrix, gb.matrix
    assert ma.shape == mb.shape
    for name in ("indptr", "indices", "data"):
        x, y = getattr(ma, name), getattr(mb, name)
        assert np.array_equal(x, y), name
    # the reference's COO -> CSR path kept int64 indices; the streamed one stores int32 ones
    assert ma.indices.dtype == ma.indptr.dtype == np.int32 and ma.data.dtype == mb.data.dtype
    assert ma.has_canonical_format
    assert np.array_equal(a.states.keys, b.states.keys)
    if a.block_action is not None or b.block_action is not None:
        assert np.array_equal(a.block_action, b.block_action)


def test_a_game_in_chunks_of_single_states_is_the_whole_conversion():
    g = build_game(symbolic_world(build_world(WORLDS["sc1-3x3"])), Refinement.ONE_STEP)
    whole = game_to_sparse_whole(g)
    for chunk in (1, 7):
        same_view(game_to_sparse(g, chunk_entries=chunk), whole)


@pytest.mark.parametrize("name, refinement", [
    ("sc1-4x4", Refinement.ONE_STEP), ("sc1-4x4", Refinement.MULTI_STEP),
    ("5x5-obstacles-camera", Refinement.ONE_STEP), ("4x3-stuck-mover", Refinement.ONE_STEP)])
def test_game_in_chunks_is_the_whole_conversion(name, refinement):
    g = build_game(symbolic_world(build_world(WORLDS[name]), refinement=refinement), refinement)
    for merged in (True, False):
        whole = game_to_sparse_whole(g, merged=merged)
        for chunk in CHUNKS:
            same_view(game_to_sparse(g, merged=merged, chunk_entries=chunk), whole)


@pytest.mark.parametrize("name", ["sc1-4x4", "4x4-two-movers"])
def test_chains_and_mdps_in_chunks_are_the_whole_conversion(name):
    world = build_world(WORLDS[name])
    sw = symbolic_world(world)
    g = build_game(sw, Refinement.ONE_STEP)
    states = state_index(g)
    sigma = strategy_bdd(sw.enc, states, np.full(states.n, 1), select=states.decode("t") == 0)  # always turn left
    models = [build_world_mdp(sw), build_naive_chain(sw, naive_actions(world)),
              build_lifted_chain(sw, sigma, Refinement.ONE_STEP)]
    for model in models:
        whole = one_player_whole(model)
        for chunk in CHUNKS:
            same_view(_one_player(model, chunk), whole)


def test_chunks_cover_the_states_in_key_order_within_the_limit():
    g = build_game(symbolic_world(build_world(WORLDS["5x5-obstacles-camera"])), Refinement.ONE_STEP)
    states = state_index(g)
    refs = g.x_vars + g.a_vars + g.c_vars + tuple(f"{v}'" for v in g.x_vars)
    chunks = source_chunks(g, states, g.relation, refs, 300)
    assert len(chunks) > 10
    assert all(a.hi <= b.lo for a, b in zip(chunks, chunks[1:]))
    assert sum(c.entries for c in chunks) == g.encoding.count(g.relation, refs)
    assert all(c.entries <= 300 or c.hi - c.lo == 1 for c in chunks)
    with_states = np.zeros(states.n, dtype=bool)
    for c in chunks:
        with_states[c.lo:c.hi] = True
    assert with_states.all()  # every block of a game has a choice


def test_a_relation_that_disagrees_with_the_transitions_is_an_error_not_a_wrong_matrix():
    g = build_game(symbolic_world(build_world(WORLDS["sc1-3x3"])), Refinement.ONE_STEP)
    states = state_index(g)
    first = states.keys[0]
    enc = g.encoding
    g.relation = g.relation & ~enc.relation({ref: states.decode(ref, np.array([first])) for ref in g.x_vars})
    with pytest.raises(ConversionError, match="chunk"):
        game_to_sparse(g, chunk_entries=5)
