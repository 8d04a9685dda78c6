"""Symbolic models -> sparse matrices, and sparse strategies -> BDDs (the hybrid engine).

Paper section 2 (Definition "Probabilistic Game"): a `SymbolicModel` of
`symgame.symbolic.construct` becomes a `symgame.solving.sparse.SparseGame` that the
numeric solvers of `symgame.solving` accept, with the same values.

Vector indices come from the BDDs without a Python step per state: the minterms of
``reachable`` are listed as packed int64 keys by `Encoding.enumerate` (top-down over the
diagram's node table, one numpy step per BDD level), sorted, and any key is mapped to its
state index by ``np.searchsorted``. The transition ADD is listed the same way as
``(x, a, c, y, probability)`` rows.

Game layout (as the explicit engine stores its games): Player-1 states are the blocks in
key order. Player 2's choices are those of ``choice_reps`` when the model has it (one per
distinct distribution), else all of ``valid``. A pair ``(block, action)`` with a single
choice becomes a Player-1 row carrying that distribution; a block at a mover's turn (its
single action "move") with several choices is itself a Player-2 state (R's single enabled
action, a compass robot in a dead end, is not: docs/counting.md); every other pair gets a
Player-2 state of its own, reached by a Dirac row. Values are unchanged: max or min over one
option is that option.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from symgame.solving.sparse import PLAYER1, PLAYER2, SparseGame
from symgame.symbolic.encoding import MOVE, Encoding, primed
from symgame.symbolic.model import SymbolicModel


class ConversionError(RuntimeError):
    """A diagram mentions a state outside the reachable set, or the layout is inconsistent."""


@dataclass(frozen=True, eq=False)
class StateIndex:
    """The reachable states of a model as sorted int64 keys over the state variables."""

    enc: Encoding
    x_vars: tuple[str, ...]
    keys: np.ndarray

    @property
    def n(self) -> int:
        """Return the number of states."""
        return int(self.keys.size)

    def index(self, keys: np.ndarray, presorted: bool = False) -> np.ndarray:
        """Return the state index of every key; raise `ConversionError` on an unknown key.

        The queries are sorted first (unless ``presorted``): binary searches for sorted
        queries walk the key array in order, several times faster than random ones.
        """
        keys = np.asarray(keys, dtype=np.int64)
        if self.n == 0:
            if keys.size:
                raise ConversionError("a diagram refers to a state outside the reachable set")
            return np.zeros(0, dtype=np.int64)
        if presorted or keys.size < 1024:
            pos = np.minimum(np.searchsorted(self.keys, keys), self.n - 1)
        else:
            order = np.argsort(keys)
            pos = np.empty(keys.size, dtype=np.int64)
            pos[order] = np.minimum(np.searchsorted(self.keys, keys[order]), self.n - 1)
        if np.any(self.keys[pos] != keys):
            raise ConversionError("a diagram refers to a state outside the reachable set")
        return pos

    def mask(self, u) -> np.ndarray:
        """Return the bool vector of the states in BDD ``u`` (over the state variables)."""
        out = np.zeros(self.n, dtype=bool)
        m = self.enc.enumerate(u, [self.x_vars])
        out[self.index(m.key(0))] = True
        return out

    def decode(self, ref: str, keys: np.ndarray | None = None) -> np.ndarray:
        """Return the values of state variable ``ref`` (of all states, or of ``keys``)."""
        return self.enc.decode(ref, self.keys if keys is None else keys, self.x_vars)


def state_index(model: SymbolicModel) -> StateIndex:
    """Return the sorted keys of ``model``'s reachable states."""
    enc: Encoding = model.encoding
    x_vars = model.x_vars
    m = enc.enumerate(model.reachable, [x_vars])
    return StateIndex(enc, x_vars, np.sort(m.key(0)))


def _initial_index(model: SymbolicModel, states: StateIndex) -> int:
    init = states.enc.enumerate(model.initial, [states.x_vars]).key(0)
    if init.size != 1:
        raise ConversionError(f"the model has {init.size} initial states, expected 1")
    return int(states.index(init)[0])


@dataclass(frozen=True, eq=False)
class SparseView:
    """A `SparseGame` of a symbolic model and how its states relate to the diagrams."""

    game: SparseGame
    states: StateIndex
    block_action: np.ndarray | None = None
    """Games: per block, its action when the block is itself a Player-2 state, else -1."""

    def block_actions(self, player1_strategy: np.ndarray) -> np.ndarray:
        """Return per block the action a Player-1 strategy (choice rows) takes."""
        n = self.states.n
        rows = player1_strategy[:n]
        action = np.where(rows >= 0, self.game.choice_label[np.maximum(rows, 0)], -1)
        if self.block_action is not None:
            action = np.where(self.block_action >= 0, self.block_action, action)
        if np.any(action < 0):
            raise ConversionError(f"{int((action < 0).sum())} blocks have no action in the strategy")
        return action


CHUNK_ENTRIES = 1 << 22
"""Most transition entries listed at once (about 4 M: a few hundred MB of working arrays).

A model is converted chunk by chunk, each chunk a block of source states (a prefix of the
state key, so its states are contiguous in key order), split until a chunk's exact minterm
count is at most this or a chunk is a single state.
"""


@dataclass(frozen=True)
class Chunk:
    """A block of source states: the key bits it fixes, its state index range and its entry count."""

    fixed: dict[int, bool]
    """State bits (variable index -> value) shared by the chunk's states: a prefix of the key."""
    lo: int
    hi: int
    """The chunk's states are ``lo <= i < hi`` (in key order)."""
    entries: int
    """Its transition entries, by minterm counting on the relation."""


def source_chunks(model: SymbolicModel, states: StateIndex, support: Any, refs: tuple[str, ...],
                  limit: int) -> list[Chunk]:
    """Return the blocks of source states, in key order, that split ``support`` into chunks of at most ``limit`` entries.

    ``support`` is the BDD (over ``refs``, which include the state variables) whose
    minterms are the entries to list. A block is halved on the next key bit while its count
    is above ``limit``; a single state is never split. Blocks without entries are left out.
    BDD operations and minterm counts only: no enumeration.
    """
    enc: Encoding = model.encoding
    bits = enc.bits(*model.x_vars)
    width = len(bits)
    out: list[Chunk] = []
    stack = [(0, 0, support, enc.count(support, refs))]
    while stack:
        k, prefix, u, n = stack.pop()
        if n == 0:
            continue
        if n <= limit or k == width:
            lo, hi = np.searchsorted(states.keys, [prefix << (width - k), (prefix + 1) << (width - k)])
            fixed = {bits[i]: bool((prefix >> (k - 1 - i)) & 1) for i in range(k)}
            out.append(Chunk(fixed, int(lo), int(hi), n))
            continue
        one = u & enc.bit(bits[k])
        n_one = enc.count(one, refs)
        stack.append((k + 1, 2 * prefix + 1, one, n_one))
        stack.append((k + 1, 2 * prefix, u & ~enc.bit(bits[k]), n - n_one))
    return out


def _model_chunks(model: SymbolicModel, states: StateIndex, support: Any, refs: tuple[str, ...],
                  limit: int) -> list[Chunk]:
    """Return `source_chunks`, or one chunk of every state when the model keeps no relation BDD."""
    if support is None:
        return [Chunk({}, 0, states.n, -1)]
    return source_chunks(model, states, support, refs, limit)


def _index_dtype(*sizes: int) -> type:
    """Return scipy's index dtype for a CSR matrix of these sizes: int32 when all fit, else int64."""
    return np.int32 if max(sizes, default=0) <= np.iinfo(np.int32).max else np.int64


def _checked(chunk: Chunk, found: int) -> None:
    """Raise `ConversionError` if a chunk lists other entries than its minterm count said."""
    if chunk.entries >= 0 and found != chunk.entries:
        raise ConversionError(f"a chunk of states listed {found:,} transition entries where the relation "
                              f"counts {chunk.entries:,}")


def _by_row_then_column(row: np.ndarray, col: np.ndarray, n_cols: int) -> np.ndarray:
    """Return the order sorting entries by row, then column (one int64 sort when the pair fits)."""
    if row.size == 0:
        return np.zeros(0, dtype=np.int64)
    if (int(row.max()) + 1) * max(n_cols, 1) < 2**62:
        return np.argsort(row.astype(np.int64) * n_cols + col, kind="stable")
    return np.lexsort((col, row))


@dataclass(eq=False)
class _Piece:
    """Consecutive CSR rows: entries per row, their columns (sorted per row) and values."""

    row_nnz: np.ndarray
    indices: np.ndarray
    data: np.ndarray


def _assemble(pieces: list[_Piece], shape: tuple[int, int]) -> sp.csr_array:
    """Return the CSR matrix of ``pieces`` (rows in order), freeing each piece once copied.

    The final arrays are allocated once; a piece is dropped as soon as it is copied in, so
    the conversion's peak stays near the final size plus one chunk.
    """
    nnz = sum(p.indices.size for p in pieces)
    n_rows = sum(p.row_nnz.size for p in pieces)
    if n_rows != shape[0]:
        raise ConversionError(f"the layout has {shape[0]:,} rows but the chunks {n_rows:,}")
    idx = _index_dtype(nnz, *shape)
    indptr = np.empty(n_rows + 1, dtype=idx)
    indices = np.empty(nnz, dtype=idx)
    data = np.empty(nnz, dtype=np.float64)
    indptr[0] = 0
    row = pos = 0
    pieces.reverse()  # pop from the end: the first piece first
    while pieces:
        p = pieces.pop()
        k, r = p.indices.size, p.row_nnz.size
        np.cumsum(p.row_nnz, out=indptr[row + 1:row + 1 + r])
        indptr[row + 1:row + 1 + r] += pos
        indices[pos:pos + k] = p.indices
        data[pos:pos + k] = p.data
        row, pos = row + r, pos + k
        del p
    matrix = sp.csr_array((data, indices, indptr), shape=shape, copy=False)
    matrix.has_canonical_format = True  # columns sorted and distinct in every row (distinct minterms)
    return matrix


def _one_player(model: SymbolicModel, chunk_entries: int = CHUNK_ENTRIES) -> SparseView:
    """Return the sparse MDP or chain of ``model`` (one choice row per (state, action)).

    Streamed: the transition ADD is listed per block of source states (`source_chunks`),
    each chunk sorted by (state, action, successor) and appended as CSR rows.
    """
    enc: Encoding = model.encoding
    x_vars, a_vars = model.x_vars, model.a_vars
    states = state_index(model)
    n = states.n
    groups = [x_vars, primed(x_vars)] + ([a_vars] if a_vars else [])
    refs = x_vars + primed(x_vars) + a_vars
    table = enc.node_table(model.transitions)
    chunks = _model_chunks(model, states, model.relation, refs, chunk_entries)
    idx = _index_dtype(sum(ch.entries for ch in chunks), n)
    pieces: list[_Piece] = []
    row_states: list[np.ndarray] = []
    labels: list[np.ndarray] = []
    for ch in chunks:
        m = enc.enumerate(model.transitions, groups, ch.fixed, table)
        _checked(ch, len(m))
        src = states.index(m.key(0))
        dst = states.index(m.key(1))
        act = m.key(2) if a_vars else np.zeros(len(m), dtype=np.int64)
        prob = m.values
        del m
        order = _by_row_then_column(src * (1 << len(enc.bits(*a_vars))) + act, dst, n)
        src, act, dst, prob = src[order], act[order], dst[order], prob[order]
        del order
        change = np.ones(src.size, dtype=bool)
        change[1:] = (src[1:] != src[:-1]) | (act[1:] != act[:-1])
        starts = np.flatnonzero(change)
        pieces.append(_Piece(np.diff(np.append(starts, src.size)), dst.astype(idx), prob))
        row_states.append(src[change])
        if a_vars:
            labels.append(enc.decode("a", act[change], a_vars))
        del src, act, dst, prob, change
    row_state = np.concatenate(row_states) if row_states else np.zeros(0, dtype=np.int64)
    row_start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(row_state, minlength=n), out=row_start[1:])
    matrix = _assemble(pieces, (row_state.size, n))
    label = (np.concatenate(labels) if labels else enc.decode("a", np.zeros(0, dtype=np.int64), a_vars)) \
        if a_vars else None
    goal = states.mask(model.goal)
    game = SparseGame(player=np.full(n, PLAYER1, dtype=np.int8), row_start=row_start, matrix=matrix,
                      goal=goal, bad=states.mask(model.bad) & ~goal, initial=_initial_index(model, states),
                      choice_label=label)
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


def mdp_to_sparse(model: SymbolicModel, chunk_entries: int = CHUNK_ENTRIES) -> SparseView:
    """Return the sparse form of a symbolic MDP (kind ``"mdp"``); labels are actions."""
    if model.kind != "mdp":
        raise ConversionError(f"expected an MDP, got a model of kind {model.kind!r}")
    return _one_player(model, chunk_entries)


def chain_to_sparse(model: SymbolicModel, chunk_entries: int = CHUNK_ENTRIES) -> SparseView:
    """Return the sparse form of a symbolic Markov chain (kind ``"chain"``)."""
    if model.kind != "chain":
        raise ConversionError(f"expected a chain, got a model of kind {model.kind!r}")
    return _one_player(model, chunk_entries)


def game_to_sparse(model: SymbolicModel, merged: bool = True, chunk_entries: int = CHUNK_ENTRIES) -> SparseView:
    """Return the sparse form of a symbolic game (see the module docstring for the layout).

    With ``merged`` (and ``choice_reps`` present) Player 2 keeps one choice per distinct
    distribution; otherwise every concrete choice of ``valid`` is a row. Streamed per block
    of source states (`source_chunks`): a chunk's rows owned by its blocks and those owned by
    its pairs' own Player-2 states (numbered after all blocks, in (block, action) order) are
    kept as two pieces, and the matrix is assembled from all block pieces, then all others.
    """
    if model.kind != "game":
        raise ConversionError(f"expected a game, got a model of kind {model.kind!r}")
    enc: Encoding = model.encoding
    x_vars, a_vars, c_vars = model.x_vars, model.a_vars, model.c_vars
    states = state_index(model)
    nb = states.n
    trans, support = model.transitions, model.relation
    if merged and model.choice_reps is not None:
        trans = trans * enc.to_add(model.choice_reps)
        support = None if support is None else support & model.choice_reps
    groups = [x_vars, a_vars, c_vars, primed(x_vars)]
    table = enc.node_table(trans)
    chunks = _model_chunks(model, states, support, x_vars + a_vars + c_vars + primed(x_vars), chunk_entries)
    block_pieces: list[_Piece] = []
    own_pieces: list[_Piece] = []
    block_labels: list[np.ndarray] = []
    own_labels: list[np.ndarray] = []
    block_rows = np.zeros(nb, dtype=np.int64)  # rows owned by each block
    own_rows: list[np.ndarray] = []  # rows owned by each own Player-2 state
    n_actions = np.zeros(nb, dtype=np.int64)
    is_p2_block = np.zeros(nb, dtype=bool)
    block_action = np.full(nb, -1, dtype=np.int64)
    n_own = 0
    col_bound = nb + sum(max(ch.entries, 0) for ch in chunks) + 1  # above every column index
    idx = _index_dtype(col_bound)
    for ch in chunks:
        m = enc.enumerate(trans, groups, ch.fixed, table)
        _checked(ch, len(m))
        order = _sort_rows(enc, [x_vars, a_vars, c_vars], [m.key(0), m.key(1), m.key(2)])
        src = states.index(m.key(0)[order], presorted=True)
        act, choice, prob = m.key(1)[order], m.key(2)[order], m.values[order]
        dst = states.index(m.key(3)[order])
        del m, order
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
        single = n_branches == 1
        # a block is itself the Player-2 state only at a mover's turn (docs/counting.md): R's single
        # enabled action (a compass robot in a dead end) keeps a Player-2 state of its own, as in
        # the explicit engine, so every block at R's turn stays Player 1's
        chunk_actions = np.bincount(pair_block - ch.lo, minlength=ch.hi - ch.lo)
        n_actions[ch.lo:ch.hi] += chunk_actions  # a block outside the chunk's range: shapes differ
        block_p2 = ~single & (chunk_actions[pair_block - ch.lo] == 1) & (pair_action == MOVE)
        own = ~single & ~block_p2
        p2_id = np.full(n_pairs, -1, dtype=np.int64)
        n_own_here = int(own.sum())
        p2_id[own] = nb + n_own + np.arange(n_own_here)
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
        rows = np.concatenate([row_index[branch], row_index[n_br:]])
        cols = np.concatenate([dst, p2_id[relay]])
        vals = np.concatenate([prob, np.ones(relay.size)])
        del branch, dst, prob, src, act, choice
        entry_order = _by_row_then_column(rows, cols, col_bound)
        rows, cols, vals = rows[entry_order], cols[entry_order], vals[entry_order]
        del entry_order
        owner_sorted = row_owner[row_order]
        split = int(np.searchsorted(owner_sorted, nb))  # rows of blocks first, then of own states
        row_nnz = np.bincount(rows, minlength=row_order.size)
        e_split = int(row_nnz[:split].sum())
        block_pieces.append(_Piece(row_nnz[:split], cols[:e_split].astype(idx), vals[:e_split]))
        own_pieces.append(_Piece(row_nnz[split:], cols[e_split:].astype(idx), vals[e_split:]))
        del rows, cols, vals
        labels_sorted = row_label[row_order]
        block_labels.append(labels_sorted[:split])
        own_labels.append(labels_sorted[split:])
        block_rows[ch.lo:ch.hi] += np.bincount(owner_sorted[:split] - ch.lo, minlength=ch.hi - ch.lo)
        own_rows.append(np.bincount(owner_sorted[split:] - (nb + n_own), minlength=n_own_here))
        is_p2_block[pair_block[block_p2]] = True
        block_action[pair_block[block_p2]] = pair_action[block_p2]
        n_own += n_own_here
    if np.any(n_actions == 0):
        raise ConversionError(f"{int((n_actions == 0).sum())} reachable blocks have no choice")
    n = nb + n_own
    row_counts = np.concatenate([block_rows] + own_rows)
    row_start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(row_counts, out=row_start[1:])
    labels = np.concatenate(block_labels + own_labels)
    pieces = block_pieces + own_pieces
    del block_pieces, own_pieces
    matrix = _assemble(pieces, (labels.size, n))
    player = np.concatenate([np.where(is_p2_block, PLAYER2, PLAYER1).astype(np.int8),
                             np.full(n - nb, PLAYER2, dtype=np.int8)])
    goal = np.concatenate([states.mask(model.goal), np.zeros(n - nb, dtype=bool)])
    bad = np.concatenate([states.mask(model.bad), np.zeros(n - nb, dtype=bool)]) & ~goal
    game = SparseGame(player=player, row_start=row_start, matrix=matrix, goal=goal, bad=bad,
                      initial=_initial_index(model, states), choice_label=labels)
    return SparseView(game=game, states=states, block_action=block_action)


def strategy_bdd(enc: Encoding, states: StateIndex, actions: np.ndarray, select: np.ndarray | None = None):
    """Return the BDD over (state variables, ``a``) of ``actions[i]`` in state ``i``.

    ``select`` (bool per state) keeps only some states. Built from the decoded key columns
    by `Encoding.relation` (vectorised, one BDD call per node).
    """
    keys = states.keys if select is None else states.keys[select]
    acts = np.asarray(actions) if select is None else np.asarray(actions)[select]
    columns = {ref: states.decode(ref, keys) for ref in states.x_vars}
    columns["a"] = acts
    return enc.relation(columns)
