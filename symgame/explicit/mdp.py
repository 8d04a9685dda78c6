"""The world MDP and world POMDP, built explicitly (docs/semantics.md sections 2, 3 and 5).

Paper Definitions "World MDP" and "World POMDP". A state is ``(R position, mover cells,
turn)``; turns alternate R, mover 1, ..., mover n. Goal and collision states are absorbing
(one self-loop choice). The observation of a state is R's position, the turn, and for each
mover its cell when visible from R's cell, else "far".

Actions label choice rows: ``0 .. A-1`` are R's actions (``World.robot.actions``: ``fwd``,
``left``, ``right`` or the compass moves ``N``, ``E``, ``S``, ``W``), ``MOVE`` a mover's move
and ``STAY`` the self-loop of an absorbing state. A slipping move (docs/semantics.md section
10.2) is one choice with two outcomes (`symgame.world.graphs.RobotGraph.outcomes`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from symgame.world.cells import CellTables
from symgame.explicit.explore import Entries, Explored, ExploredChain, MixedRadix, explore, explore_chain
from symgame.solving.markov import CodedChain
from symgame.solving.sparse import PLAYER1, SparseGame
from symgame.world import World

MOVE = 4
"""Action label of a mover's move (the paper's bottom action); above R's at most 4 actions."""
STAY = 5
"""Action label of the self-loop of an absorbing state."""


@dataclass(frozen=True, eq=False)
class StateSpace:
    """The concrete state encoding ``(position, turn, cell_1, ..., cell_n)``."""

    n_positions: int
    n_movers: int
    n_cells: int

    @property
    def radix(self) -> MixedRadix:
        """Return the key packing of concrete states."""
        return MixedRadix((self.n_positions, self.n_movers + 1) + (self.n_cells,) * self.n_movers)

    def encode(self, p: np.ndarray, t: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """Return the keys of states with positions ``p``, turns ``t`` and mover cells (N, n)."""
        return self.radix.encode(p, t, *cells.T)

    def decode(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(p, t, cells)`` of ``keys``; ``cells`` has shape (N, n)."""
        cols = self.radix.decode(keys)
        return cols[0], cols[1], np.stack(cols[2:], axis=1)


@dataclass(frozen=True, eq=False)
class WorldMDP:
    """The reachable world MDP with its state decoding and observation ids."""

    game: SparseGame
    space: StateSpace
    keys: np.ndarray
    layers: int

    def observations(self, world: World, tables: CellTables) -> np.ndarray:
        """Return an observation id per state (equal ids = equal observations, section 4)."""
        p, t, cells = self.space.decode(self.keys)
        rcell = world.view_of[p]  # R's view row (docs/semantics.md section 10.3)
        seen = np.stack([np.where(tables.visible(rcell, cells[:, j]), cells[:, j], self.space.n_cells)
                         for j in range(self.space.n_movers)], axis=1)
        radix = MixedRadix((self.space.n_positions, self.space.n_movers + 1) + (self.space.n_cells + 1,) * self.space.n_movers)
        _, ids = np.unique(radix.encode(p, t, *seen.T), return_inverse=True)
        return ids.astype(np.int64)


def absorbing(world: World, p: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(goal, collision)`` masks of states with positions ``p`` and mover cells."""
    rcell = world.robot.cell[p]
    goal = world.robot.goal[p]
    collision = np.any(cells == rcell[:, None], axis=1) if cells.shape[1] else np.zeros(p.shape, bool)
    return goal, collision


def mover_steps(world: World, cells: np.ndarray, mover: int, rcells: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(row, new_cell, prob)``: every move of ``mover`` from each row of ``cells``.

    Read from the mover's own move table (docs/semantics.md sections 2 and 10.1);
    ``rcells`` (R's cell per row) matters only for a ``chase``/``avoid`` mover.
    """
    return world.move_table(mover).steps(cells[:, mover], rcells)  # the world's move table


def mover_successors(world: World, cells: np.ndarray, idx: np.ndarray, mover: int, rcells: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(src, new_cells, prob)``: the states ``idx`` after ``mover`` moves.

    ``src`` indexes ``cells`` (one row per move), ``new_cells`` are all movers' cells after
    the move (only column ``mover`` changes). ``rcells`` is R's cell per row of ``cells``.
    """
    rows, new, prob = mover_steps(world, cells[idx], mover, rcells[idx])
    src = idx[rows]
    after = cells[src].copy()
    after[:, mover] = new
    return src, after, prob


def _mdp_successors(world: World, space: StateSpace, robot_action: np.ndarray | None = None):
    """Return the successor function of the world MDP (or of the chain where R plays ``robot_action[p]``)."""
    n = space.n_movers

    def successors(keys: np.ndarray) -> Entries:
        p, t, cells = space.decode(keys)
        goal, collision = absorbing(world, p, cells)
        stop = goal | collision
        parts: list[Entries] = []
        idx = np.flatnonzero(stop)
        parts.append(Entries.self_loops(idx, keys, STAY))  # goal and collision states are absorbing
        r_idx = np.flatnonzero(~stop & (t == 0))
        for m in range(world.robot.n_actions):
            sel = r_idx if robot_action is None else r_idx[robot_action[p[r_idx]] == m]
            rows, nxt, prob = world.robot.outcomes(p[sel], m)
            i = sel[rows]
            dst = space.encode(nxt, np.ones(i.size, np.int64), cells[i])
            parts.append(Entries(i, np.full(i.size, m), np.zeros(i.size, np.int64), dst, prob))
        for mv in range(n):
            m_idx = np.flatnonzero(~stop & (t == mv + 1))
            i, c2, prob = mover_successors(world, cells, m_idx, mv, world.robot.cell[p])
            dst = space.encode(p[i], np.full(i.size, (mv + 2) % (n + 1)), c2)
            parts.append(Entries(i, np.full(i.size, MOVE), np.zeros(i.size, np.int64), dst, prob))
        return Entries.concat(parts)

    return successors


def to_sparse_game(ex: Explored, goal: np.ndarray, bad: np.ndarray) -> SparseGame:
    """Return the one-player game (MDP or chain) of explored states with labels ``goal``/``bad``."""
    e = ex.entries
    n = ex.keys.size
    # one combined sort key (src, action): a stable sort of one int64 array is far cheaper
    # than a lexsort, and entries arrive as runs already sorted by src
    n_labels = int(e.action.max(initial=0)) + 1
    key = e.src.astype(np.int64) * n_labels + e.action  # explore's src is int32: no overflow
    order = np.argsort(key, kind="stable")
    key = key[order]
    first = np.ones(order.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    first_at = np.flatnonzero(first)
    n_choices = int(first_at.size)
    choice_state = key[first_at] // n_labels
    choice_label = key[first_at] % n_labels
    del key
    row_start = np.concatenate([[0], np.cumsum(np.bincount(choice_state, minlength=n))]).astype(np.int64)
    index_type = np.int32 if max(n, order.size) < 2**31 - 1 else np.int64
    indptr = np.append(first_at, order.size).astype(index_type)
    # rows are already in order; sum_duplicates only sorts and merges within rows
    matrix = sp.csr_array((e.prob[order], e.dst[order].astype(index_type), indptr), shape=(n_choices, n))
    matrix.sum_duplicates()
    return SparseGame(
        player=np.full(n, PLAYER1, dtype=np.int8),
        row_start=row_start,
        matrix=matrix,
        goal=np.asarray(goal, dtype=bool),
        bad=np.asarray(bad, dtype=bool) & ~np.asarray(goal, dtype=bool),
        initial=0,
        choice_label=choice_label,
    )


def chain_to_sparse_game(ex: ExploredChain, goal: np.ndarray, bad: np.ndarray) -> SparseGame:
    """Return the Markov chain of `explore_chain` states as a one-choice-per-state game.

    Each row's entries are sorted by column (as ``sum_duplicates`` sorts them). A chain
    whose probabilities are codes stays coded (`CodedChain`: 2 bytes an entry instead of
    8) unless a row has two entries into the same state: those are merged as floats.
    """
    n = ex.keys.size
    indptr = ex.indptr.astype(ex.indices.dtype, copy=False)
    common = dict(player=np.full(n, PLAYER1, dtype=np.int8),
                  row_start=np.arange(n + 1, dtype=ex.indices.dtype),  # int32 up to 2^31 states
                  goal=np.asarray(goal, dtype=bool),
                  bad=np.asarray(bad, dtype=bool) & ~np.asarray(goal, dtype=bool),
                  initial=0,
                  choice_label=ex.action)  # int8: one movement label per state
    if ex.table is not None:
        coded = sp.csr_array((ex.prob, ex.indices, indptr), shape=(n, n))
        # the same permutation as a sort of float64 data: the sort compares the columns only
        coded.sort_indices()
        if not _repeats_in_rows(coded.indptr, coded.indices):
            return CodedChain(matrix=None, coded=coded, table=ex.table, **common)
        matrix = sp.csr_array((ex.table[coded.data], coded.indices, coded.indptr), shape=(n, n))
    else:
        matrix = sp.csr_array((ex.prob, ex.indices, indptr), shape=(n, n))
    matrix.sum_duplicates()  # sorts each row's columns and merges repeated successors
    return SparseGame(matrix=matrix, **common)


def _repeats_in_rows(indptr: np.ndarray, indices: np.ndarray, step: int = 1 << 22) -> bool:
    """Return whether some row of a CSR with sorted rows has a column twice (checked in chunks)."""
    los = np.arange(1, indices.size, step, dtype=indptr.dtype)
    # the rows that begin in each chunk (searched with indptr's own type: no converted copy of it)
    cuts = np.searchsorted(indptr, np.append(los, indptr.dtype.type(indices.size)))
    for k, lo in enumerate(los.tolist()):
        hi = min(lo + step, indices.size)
        same = indices[lo:hi] == indices[lo - 1:hi - 1]
        same[indptr[cuts[k]:cuts[k + 1]] - lo] = False  # an entry that begins a row repeats nothing
        if np.any(same):
            return True
    return False


def absorbing_of_keys(world: World, keys: np.ndarray, decode, step: int = 1 << 20
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Return `absorbing` of the states ``keys``, decoding them by ``decode(keys) -> (p, cells)``
    in chunks (the decoded columns of all keys at once would be several times ``keys``)."""
    goal = np.empty(keys.size, dtype=bool)
    collision = np.empty(keys.size, dtype=bool)
    for lo in range(0, keys.size, step):
        p, cells = decode(keys[lo:lo + step])
        goal[lo:lo + p.size], collision[lo:lo + p.size] = absorbing(world, p, cells)
    return goal, collision


def initial_state(world: World, space: StateSpace) -> np.ndarray:
    """Return the key of the initial state (R and movers at their starts, R's turn)."""
    cells = np.array([world.mover.initial], dtype=np.int64).reshape(1, space.n_movers)
    return space.encode(np.array([world.robot.initial]), np.array([0]), cells)


def state_space(world: World) -> StateSpace:
    """Return the concrete state encoding of ``world``."""
    return StateSpace(world.robot.n_positions, len(world.mover.initial), world.grid.n_free)


def _build(world: World, robot_action: np.ndarray | None) -> WorldMDP:
    space = state_space(world)
    successors = _mdp_successors(world, space, robot_action)
    if robot_action is None:
        ex = explore(initial_state(world, space), successors, space.radix.size)
    else:
        ex = explore_chain(initial_state(world, space), successors, space.radix.size)
    goal, collision = absorbing_of_keys(world, ex.keys, lambda k: space.decode(k)[::2])
    game = to_sparse_game(ex, goal, collision) if robot_action is None else chain_to_sparse_game(ex, goal, collision)
    return WorldMDP(game=game, space=space, keys=ex.keys, layers=ex.layers)


def build_world_mdp(world: World) -> WorldMDP:
    """Return the reachable world MDP (paper Definition "World MDP")."""
    return _build(world, None)


def build_fixed_policy_chain(world: World, robot_action: np.ndarray) -> WorldMDP:
    """Return the chain where R plays ``robot_action[position]`` whatever it observes."""
    return _build(world, robot_action)
