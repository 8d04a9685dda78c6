"""The sparse conversion of symbolic models as it was before it was streamed in chunks.

The reference for tests/test_hybrid.py: the whole transition ADD listed at once and turned
into CSR matrices with scipy's COO -> CSR path (`symgame.symbolic.sparse_convert` of
2026-12-18). The streamed conversion must give exactly the same arrays.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from symgame.solving.sparse import PLAYER1, PLAYER2, SparseGame
from symgame.symbolic.encoding import MOVE, Encoding, primed
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.sparse_convert import ConversionError, SparseView, _initial_index, _sort_rows, state_index


def one_player_whole(model: SymbolicModel) -> SparseView:
    """Return the sparse MDP or chain of ``model`` (one choice row per (state, action))."""
    enc: Encoding = model.encoding
    x_vars, a_vars = model.x_vars, model.a_vars
    states = state_index(model)
    groups = [x_vars, primed(x_vars)] + ([a_vars] if a_vars else [])
    m = enc.enumerate(model.transitions, groups)
    act = m.key(2) if a_vars else np.zeros(len(m), dtype=np.int64)
    order = _sort_rows(enc, [x_vars, a_vars], [m.key(0), act])
    src = states.index(m.key(0)[order], presorted=True)
    dst = states.index(m.key(1)[order])
    act, prob = act[order], m.values[order]
    change = np.ones(src.size, dtype=bool)
    change[1:] = (src[1:] != src[:-1]) | (act[1:] != act[:-1])
    row = np.cumsum(change) - 1
    n_rows = int(row[-1]) + 1 if row.size else 0
    row_state = src[change]
    row_start = np.zeros(states.n + 1, dtype=np.int64)
    np.add.at(row_start, row_state + 1, 1)
    row_start = np.cumsum(row_start)
    labels = enc.decode("a", act[change], a_vars) if a_vars else None
    matrix = sp.csr_array((prob, (row, dst)), shape=(n_rows, states.n))
    matrix.sum_duplicates()
    goal = states.mask(model.goal)
    game = SparseGame(player=np.full(states.n, PLAYER1, dtype=np.int8), row_start=row_start, matrix=matrix,
                      goal=goal, bad=states.mask(model.bad) & ~goal, initial=_initial_index(model, states),
                      choice_label=labels)
    return SparseView(game=game, states=states)


def _sort_rows(enc: Encoding, groups: list[tuple[str, ...]], keys: list[np.ndarray]) -> np.ndarray:
    """Return the order sorting rows by their keys, the first group most significant.

    The keys are combined into one int64 when their bits fit (one sort instead of a
    lexicographic sort over several arrays).
    """
    widths = [len(enc.bits(*g)) for g in groups]
    if sum(widths) <= 62:
        combined = np.zeros(keys[0].shape, dtype=np.int64)
        for k, w in zip(keys, widths):
            combined = (combined << w) | k
        return np.argsort(combined, kind="stable")
    return np.lexsort(tuple(reversed(keys)))


def game_to_sparse_whole(model: SymbolicModel, merged: bool = True) -> SparseView:
    """Return the sparse form of a symbolic game (see the module docstring for the layout).

    With ``merged`` (and ``choice_reps`` present) Player 2 keeps one choice per distinct
    distribution; otherwise every concrete choice of ``valid`` is a row.
    """
    enc: Encoding = model.encoding
    x_vars, a_vars, c_vars = model.x_vars, model.a_vars, model.c_vars
    states = state_index(model)
    nb = states.n
    trans = model.transitions
    if merged and model.choice_reps is not None:
        trans = trans * enc.to_add(model.choice_reps)
    m = enc.enumerate(trans, [x_vars, a_vars, c_vars, primed(x_vars)])
    order = _sort_rows(enc, [x_vars, a_vars, c_vars], [m.key(0), m.key(1), m.key(2)])
    src = states.index(m.key(0)[order], presorted=True)
    act, choice, prob = m.key(1)[order], m.key(2)[order], m.values[order]
    dst = states.index(m.key(3)[order])
    # branches = distinct (block, action, choice); pairs = distinct (block, action)
    new_pair = np.ones(src.size, dtype=bool)
    new_pair[1:] = (src[1:] != src[:-1]) | (act[1:] != act[:-1])
    new_branch = new_pair.copy()
    new_branch[1:] |= choice[1:] != choice[:-1]
    branch = np.cumsum(new_branch) - 1
    pair_of_branch = (np.cumsum(new_pair) - 1)[new_branch]
    pair_block = src[new_pair]
    pair_action = enc.decode("a", act[new_pair], a_vars)
    n_pairs = pair_block.size
    n_branches = np.bincount(pair_of_branch, minlength=n_pairs)
    n_actions = np.bincount(pair_block, minlength=nb)
    if np.any(n_actions == 0):
        raise ConversionError(f"{int((n_actions == 0).sum())} reachable blocks have no choice")
    single = n_branches == 1
    # a block is itself the Player-2 state only at a mover's turn (docs/counting.md): R's single
    # enabled action (a compass robot in a dead end) keeps a Player-2 state of its own, as in
    # the explicit engine, so every block at R's turn stays Player 1's
    block_p2 = ~single & (n_actions[pair_block] == 1) & (pair_action == MOVE)
    own = ~single & ~block_p2
    p2_id = np.full(n_pairs, -1, dtype=np.int64)
    p2_id[own] = nb + np.arange(int(own.sum()))
    n = nb + int(own.sum())
    # rows: one per branch (owned by its own Player-2 state, or by the block), one relay per own pair
    br_pair = pair_of_branch
    br_owner = np.where(own[br_pair], p2_id[br_pair], pair_block[br_pair])
    br_label = np.where(single[br_pair], pair_action[br_pair], -1)
    br_key = np.where(own[br_pair] | block_p2[br_pair], choice[new_branch], -1)
    relay = np.flatnonzero(own)
    row_owner = np.concatenate([br_owner, pair_block[relay]])
    row_action = np.concatenate([np.where(own[br_pair], -1, pair_action[br_pair]), pair_action[relay]])
    row_key = np.concatenate([br_key, np.full(relay.size, -1)])
    row_label = np.concatenate([br_label, pair_action[relay]])
    row_order = np.lexsort((row_key, row_action, row_owner))
    row_index = np.empty(row_order.size, dtype=np.int64)
    row_index[row_order] = np.arange(row_order.size)
    n_br = br_owner.size
    matrix = sp.csr_array(
        (np.concatenate([prob, np.ones(relay.size)]),
         (np.concatenate([row_index[branch], row_index[n_br:]]), np.concatenate([dst, p2_id[relay]]))),
        shape=(row_order.size, n))
    matrix.sum_duplicates()
    row_start = np.zeros(n + 1, dtype=np.int64)
    np.add.at(row_start, row_owner + 1, 1)
    row_start = np.cumsum(row_start)
    is_p2_block = np.zeros(nb, dtype=bool)
    is_p2_block[pair_block[block_p2]] = True
    player = np.concatenate([np.where(is_p2_block, PLAYER2, PLAYER1).astype(np.int8),
                             np.full(n - nb, PLAYER2, dtype=np.int8)])
    goal = np.concatenate([states.mask(model.goal), np.zeros(n - nb, dtype=bool)])
    bad = np.concatenate([states.mask(model.bad), np.zeros(n - nb, dtype=bool)]) & ~goal
    block_action = np.full(nb, -1, dtype=np.int64)
    block_action[pair_block[block_p2]] = pair_action[block_p2]
    game = SparseGame(player=player, row_start=row_start, matrix=matrix, goal=goal, bad=bad,
                      initial=_initial_index(model, states), choice_label=row_label[row_order])
    return SparseView(game=game, states=states, block_action=block_action)
