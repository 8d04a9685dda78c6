"""Lifting a game strategy to the world POMDP, and the naive baseline (docs/semantics.md section 8).

The Player-1 strategy of the abstract game maps blocks to actions. A block is a function of
R's observation history (the current observation, plus for the refinements whether a
hidden mover was lost from view by R's own move and the far history of
`symgame.world.history`), so the strategy is an observation-based finite-memory
strategy of the POMDP. Applying it yields a Markov chain over pairs
``(concrete state, block)``; its ``P [ !collision U goal ]`` is the exact safety of the strategy.

Lifted states are encoded as ``(position, turn, cell_1..cell_n, kind_1..kind_n)`` with
``kind`` 0 = visible, 1 = known but invisible (one-step memory), ``2 + info`` = far with
history ``info``: together with the cell it determines the block status. The memory is
updated from the observations by the same `History` rules as the game's successor
statuses, so the lifted chain only meets blocks of the game (checked).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symgame.world.cells import CellTables
from symgame.explicit.explore import Entries, KeyIndex, MixedRadix, explore_chain
from symgame.explicit.game import AbstractGame, BlockSpace
from symgame.world.history import FAR, KNOWN, VISIBLE, History, make_history
from symgame.explicit.mdp import MOVE, STAY, absorbing, absorbing_of_keys, chain_to_sparse_game, mover_successors
from symgame.solving.sparse import PLAYER2, SparseGame
from symgame.world import World

__all__ = ["FAR", "KNOWN", "VISIBLE", "LiftedChain", "LiftingError", "block_actions", "block_status",
           "build_lifted_chain"]


class LiftingError(RuntimeError):
    """The lifted chain reached a block the game does not have: an internal inconsistency."""


@dataclass(frozen=True, eq=False)
class LiftedChain:
    """The Markov chain induced by a block strategy on the world POMDP."""

    chain: SparseGame
    keys: np.ndarray
    layers: int


def _radix(space: BlockSpace) -> MixedRadix:
    n = space.n_movers
    return MixedRadix((space.n_positions, n + 1) + (space.n_cells,) * n + (FAR + space.n_info,) * n)


def block_status(space: BlockSpace, cells: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    """Return the block statuses of concrete mover ``cells`` with memory ``kinds`` (``FAR + info`` when far)."""
    F = space.n_cells
    return np.where(kinds == VISIBLE, cells, np.where(kinds == KNOWN, F + cells, 2 * F + kinds - FAR))


def block_actions(abstract: AbstractGame, p1_strategy: np.ndarray) -> np.ndarray:
    """Return the action label chosen in every block by a Player-1 strategy (choice rows)."""
    rows = p1_strategy[: abstract.n_blocks]
    # a far mover's turn is stored as a Player-2 state (its one action needs no decision)
    mover_turn = abstract.game.player[: abstract.n_blocks] == PLAYER2
    if np.any((rows < 0) & ~mover_turn):
        raise LiftingError("the strategy leaves some block without a choice")
    return np.where(mover_turn, MOVE, abstract.game.choice_label[np.maximum(rows, 0)])


def build_lifted_chain(world: World, tables: CellTables, abstract: AbstractGame, actions: np.ndarray) -> LiftedChain:
    """Return the chain of the world POMDP under the block strategy ``actions`` (per block)."""
    space = abstract.space
    n = space.n_movers
    history: History = abstract.history or make_history(world, tables, abstract.refinement)
    radix = _radix(space)
    blocks = KeyIndex(abstract.block_keys, space.radix.size)  # prepared once, looked up in every BFS layer

    def decode(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        cols = radix.decode(keys)
        return cols[0], cols[1], np.stack(cols[2:2 + n], axis=1), np.stack(cols[2 + n:], axis=1)

    def encode(p, t, cells, kinds) -> np.ndarray:
        return radix.encode(p, t, *cells.T, *kinds.T)

    def successors(keys: np.ndarray) -> Entries:
        p, t, cells, kinds = decode(keys)
        goal, collision = absorbing(world, p, cells)
        stop = goal | collision
        parts: list[Entries] = []
        idx = np.flatnonzero(stop)
        parts.append(Entries.self_loops(idx, keys, STAY))  # goal and collision states are absorbing
        r = np.flatnonzero(~stop & (t == 0))
        bkeys = space.encode(p[r], t[r], block_status(space, cells[r], kinds[r]))
        bidx = blocks.lookup(bkeys)
        if np.any(bidx < 0):
            raise LiftingError(f"{int((bidx < 0).sum())} lifted states map to blocks missing from the game")
        act = actions[bidx]
        robot = world.robot
        if np.any((act < 0) | (act >= robot.n_actions)):
            raise LiftingError("the strategy picks a movement that is not enabled")
        if np.any(robot.succ[p[r], act] < 0):
            raise LiftingError("the strategy picks a movement that is not enabled")
        # every outcome of R's action (docs/semantics.md 10.2: a heading robot's slip leaves
        # its pose, and so what it sees, unchanged; a compass robot's slip turns it)
        o, nxt, prob = robot.outcomes(p[r], act)
        ro = r[o]
        # R's view row after the step (section 10.3) and its step's edge of the cell tables
        # (-1 for an action that keeps R's view: turns with fov 360, and a heading robot's slip)
        cell_to = world.view_of[nxt]
        edge = np.full(ro.size, -1, dtype=np.int64)
        slipped = np.zeros(ro.size, dtype=bool)
        slipped[r.size:] = True  # `outcomes` lists every (enabled) success first, then the slips
        act_o, p_ro = act[o], p[ro]  # gathered once for every action
        for m in range(robot.n_actions):
            sel = act_o == m
            edge[sel] = world.step_edge(p_ro[sel], m)
            if world.slip_turns:
                sel_f = sel & slipped
                edge[sel_f] = world.slip_edge(p_ro[sel_f], m)
        step = (edge >= 0) & (nxt != p_ro)
        k2 = kinds[ro].copy()
        for j in range(n):
            k = kinds[ro, j]
            seen = tables.visible(cell_to, cells[ro, j])
            far_info = np.maximum(k - FAR, 0)
            moved = step & (k >= FAR)
            far_info[moved] = history.after_robot(far_info[moved], edge[moved])
            lost = KNOWN if history.one_step else FAR
            k2[:, j] = np.where(seen, VISIBLE, np.where(k == VISIBLE, lost, FAR + far_info))
        dst = encode(nxt, np.ones(ro.size, np.int64), cells[ro], k2)
        parts.append(Entries(ro, act_o, np.zeros(ro.size, np.int64), dst, prob))
        for mv in range(n):
            m_idx = np.flatnonzero(~stop & (t == mv + 1))
            i, c2, prob = mover_successors(world, cells, m_idx, mv, world.robot.cell[p])
            new = c2[:, mv]
            rcell = world.view_of[p[i]]
            k = kinds[i, mv]
            was_far = k >= FAR
            hidden_info = np.empty(i.size, dtype=np.int64)
            hidden_info[was_far] = history.after_mover(k[was_far] - FAR, rcell[was_far])
            hidden_info[~was_far] = history.disappear(cells[i, mv][~was_far], rcell[~was_far])
            k2 = kinds[i].copy()
            k2[:, mv] = np.where(tables.visible(rcell, new), VISIBLE, FAR + hidden_info)
            dst = encode(p[i], np.full(i.size, (mv + 2) % (n + 1)), c2, k2)
            parts.append(Entries(i, np.full(i.size, MOVE), np.zeros(i.size, np.int64), dst, prob))
        return Entries.concat(parts)

    p0 = world.robot.initial
    c0 = np.array([world.mover.initial], dtype=np.int64).reshape(1, n)
    info0 = history.initial_info(int(world.view_of[p0]))
    k0 = np.where(tables.visible(np.full(n, world.view_of[p0]), c0[0]), VISIBLE, FAR + info0).reshape(1, n)
    init = encode(np.array([p0]), np.array([0]), c0, k0)
    ex = explore_chain(init, successors, radix.size)
    goal, collision = absorbing_of_keys(world, ex.keys, lambda k: decode(k)[::2])
    return LiftedChain(chain=chain_to_sparse_game(ex, goal, collision), keys=ex.keys, layers=ex.layers)


