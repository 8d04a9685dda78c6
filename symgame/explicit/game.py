"""The abstract turn-based game, built explicitly (docs/semantics.md sections 6 and 7).

Paper Definition "Abstract PG" applied to the world POMDP, without refinement, with the
one-step history refinement (the paper's toolchain default), or with the multi-step,
region or component history of docs/semantics.md section 7.

Blocks (Player-1 states) are ``(R position, turn, status_1, ..., status_n)`` with one
status per mover (codes in `symgame.world.history`): ``c`` = visible at cell ``c``;
``F + c`` = known but invisible at ``c`` (R just lost sight of it by its own move);
``2F + info`` = far, hidden, anywhere in the allowed set of the refinement's history
``info`` (for ``none`` and ``one-step``: ``info = 0``, any cell hidden from R's cell). In a
block the player whose turn it is picks an action (R: a movement; a mover's turn: the
single action "move"), reaching the Player-2 state ``<block, action>``; Player 2 then
picks the concrete state in which the action runs.

Player 2's choices as the paper defines them are the concrete states of the block; many of
them lead to the same lifted distribution. The game that is *solved* merges, per Player-2
state, concrete states that provably give the same distribution (value-preserving):
at R's turn the outcome per far mover is "appears at a newly visible allowed cell c" or
"stays hidden" (for a compass robot whose slip turns it, section 10.2: one choice per
allowed cell newly visible after the move or after the slip, deciding both outcomes, and
one for the cells hidden after both); at a far mover's turn every allowed hidden cell with no visible neighbour
gives "stays far" (with the updated history) with probability 1. The *reported* counts
are those of the paper's definition (one Player-2 choice per concrete state), computed by
formula; see docs/counting.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from symgame.world.cells import CellTables, expand_csr
from symgame.explicit.explore import Entries, MixedRadix, explore, group_rows, lexsort_rows
from symgame.world.history import FAR, History, make_history, status_cell, status_info, status_kind
from symgame.explicit.mdp import MOVE, STAY
from symgame.model import Refinement, Region
from symgame.results import InternalError, UnsupportedError
from symgame.solving.sparse import PLAYER1, PLAYER2, SparseGame
from symgame.world import RobotGraph, World

@dataclass(frozen=True, eq=False)
class BlockSpace:
    """The block encoding ``(position, turn, status_1, ..., status_n)``, statuses in ``0 .. 2F + n_info - 1``."""

    n_positions: int
    n_movers: int
    n_cells: int
    n_info: int = 1
    """Far history codes of the refinement (1 for ``none`` and ``one-step``)."""

    @property
    def far(self) -> int:
        """Return the first far status code ``2F`` (plain far: "anywhere hidden")."""
        return 2 * self.n_cells

    @property
    def radix(self) -> MixedRadix:
        """Return the key packing of blocks."""
        return MixedRadix((self.n_positions, self.n_movers + 1) + (2 * self.n_cells + self.n_info,) * self.n_movers)

    def encode(self, p: np.ndarray, t: np.ndarray, status: np.ndarray) -> np.ndarray:
        """Return block keys from positions, turns and statuses (N, n)."""
        return self.radix.encode(p, t, *status.T)

    def decode(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(p, t, status)`` of block keys."""
        cols = self.radix.decode(keys)
        return cols[0], cols[1], np.stack(cols[2:], axis=1)


@dataclass(frozen=True)
class GameCounts:
    """Sizes of the abstract game as defined in the paper (see docs/counting.md)."""

    player1_states: int
    player2_states: int
    choices: int
    transitions: int
    stored_choices: int
    stored_transitions: int

    @property
    def states(self) -> int:
        """Return the number of states of both players."""
        return self.player1_states + self.player2_states


@dataclass(frozen=True, eq=False)
class AbstractGame:
    """The reachable abstract game: blocks first (indices ``0..n_blocks-1``), then Player-2 states.

    A block at a far mover's turn is stored as a Player-2 state itself (see `_assemble`).
    """

    game: SparseGame
    space: BlockSpace
    block_keys: np.ndarray
    refinement: Refinement
    counts: GameCounts
    layers: int
    p2_block: np.ndarray = field(repr=False)
    """For each Player-2 state (offset by ``n_blocks``), its block index."""
    p2_action: np.ndarray = field(repr=False)
    history: History | None = field(default=None, repr=False)
    """The far-status bookkeeping of ``refinement`` (`symgame.world.history`)."""
    robot: RobotGraph | None = field(default=None, repr=False)
    """R's move table (positions -> cell and heading); ``None``: the heading layout ``cell * 4 + heading``."""

    @property
    def n_blocks(self) -> int:
        """Return the number of Player-1 states (blocks)."""
        return int(self.block_keys.size)


def initial_block(world: World, tables: CellTables, space: BlockSpace, history: History | None = None) -> np.ndarray:
    """Return the key of the initial block: far, least informative, for every mover that starts out of view."""
    p0 = world.robot.initial
    c0 = np.array(world.mover.initial, dtype=np.int64)
    rcell = np.full(c0.size, world.view_of[p0])
    info = 0 if history is None else history.initial_info(int(world.view_of[p0]))
    status = np.where(tables.visible(rcell, c0), c0, space.far + info).reshape(1, -1)
    return space.encode(np.array([p0]), np.array([0]), status)


def is_absorbing(world: World, space: BlockSpace, p: np.ndarray, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(goal, collision)`` of blocks: collision needs a *visible* mover on R's cell."""
    rcell = world.robot.cell[p]
    return world.robot.goal[p], np.any(status == rcell[:, None], axis=1)


def _within_group_index(src: np.ndarray, action: np.ndarray) -> np.ndarray:
    """Return, for each row, its rank among rows with equal ``(src, action)`` (stable)."""
    order, gid = group_rows(src, action)
    rank_sorted = np.arange(order.size) - np.searchsorted(gid, gid)  # gid is sorted along order
    rank = np.empty(order.size, dtype=np.int64)
    rank[order] = rank_sorted
    return rank


def _robot_turn(world: World, tables: CellTables, space: BlockSpace, history: History,
                keys: np.ndarray, idx: np.ndarray, p: np.ndarray, status: np.ndarray) -> Entries:
    """Return the entries of R's moves from blocks ``idx`` (R's turn, not absorbing)."""
    F, far = space.n_cells, space.far
    robot = world.robot
    parts: list[Entries] = []
    slips: list[Entries] = []
    for m in range(robot.n_actions):
        nxt = robot.succ[p[idx], m]
        ok = nxt >= 0
        rows = idx[ok]
        p2 = nxt[ok]
        # view rows (docs/semantics.md section 10.3): R's cells with fov 360, its poses otherwise
        cell_from = world.view_of[p[rows]]
        cell_to = world.view_of[p2]
        edge = world.step_edge(p[rows], m)
        moving = bool(robot.moving[m])
        # a compass robot that slips turns to the chosen direction (section 10.2): its slip
        # outcome changes R's view too, so each branch decides both outcomes' statuses
        joint = moving and world.slip_turns
        if joint:
            p_fail = robot.fail[p[rows], m]
            view_fail = world.view_of[p_fail]
            edge_fail = world.slip_edge(p[rows], m)
        cur = status[rows].copy()  # (R, n): statuses being rewritten mover by mover
        cur_fail = cur.copy()  # the same after the slip outcome (joint only)
        base = np.arange(rows.size, dtype=np.int64)  # which of `rows` each expanded row came from
        for j in range(space.n_movers):
            s = cur[:, j]
            vis = s < F
            hidden = s >= far
            if np.any(~vis & ~hidden):
                raise AssertionError("a known-invisible status at R's turn")
            # visible mover: still visible from the new cell, else remembered (one-step) or far
            still = vis & tables.visible(cell_to[base], np.where(vis, s, 0))
            lost = F + s if history.one_step else np.full(s.shape, far)
            det = np.where(still, s, lost)
            if joint:
                far_rows = np.flatnonzero(hidden)
                info = s[far_rows] - far
                fc = cell_from[base[far_rows]]
                ends = []
                for e_all in (edge[base[far_rows]], edge_fail[base[far_rows]]):
                    pos, cells_new = expand_csr(tables.edge_ptr, tables.edge_cells, e_all)
                    keep = history.admits(info[pos], fc[pos], cells_new)
                    ends.append(pos[keep] * F + cells_new[keep])
                # one branch per allowed cell newly visible after either outcome, one for the
                # allowed cells hidden after both (if any)
                union = np.union1d(ends[0], ends[1])
                upos, ucell = union // F, union % F
                stays = history.count(info, fc) > np.bincount(upos, minlength=far_rows.size)
                stay = far_rows[stays]
                hid_s = far + history.after_robot(info, edge[base[far_rows]])
                hid_f = far + history.after_robot(info, edge_fail[base[far_rows]])
                code_s = np.where(np.isin(union, ends[0]), ucell, hid_s[upos])
                code_f = np.where(np.isin(union, ends[1]), ucell, hid_f[upos])
                still_f = vis & tables.visible(view_fail[base], np.where(vis, s, 0))
                det_f = np.where(still_f, s, lost)
                src_rows = np.concatenate([np.flatnonzero(vis), far_rows[upos], stay])
                new_code = np.concatenate([det[vis], code_s, hid_s[stays]])
                new_fail = np.concatenate([det_f[vis], code_f, hid_f[stays]])
                cur_fail = cur_fail[src_rows]
                cur_fail[:, j] = new_fail
            elif world.changes_view(m):
                # far mover, a step that changes R's view (fwd; with fov < 360 turns too): it
                # may appear at any newly visible allowed cell, or stay hidden (if some
                # allowed cell stays hidden) with the updated history
                far_rows = np.flatnonzero(hidden)
                info = s[far_rows] - far
                fe = edge[base[far_rows]]
                fc = cell_from[base[far_rows]]
                pos, cells_new = expand_csr(tables.edge_ptr, tables.edge_cells, fe)
                keep = history.admits(info[pos], fc[pos], cells_new)
                pos, cells_new = pos[keep], cells_new[keep]
                n_new = np.bincount(pos, minlength=far_rows.size)
                stays = history.count(info, fc) > n_new
                stay = far_rows[stays]
                stay_info = history.after_robot(info[stays], fe[stays])
                src_rows = np.concatenate([np.flatnonzero(vis), far_rows[pos], stay])
                new_code = np.concatenate([det[vis], cells_new, far + stay_info])
            else:
                # a turn does not change R's view (fov 360): a far mover stays far with its history
                src_rows = np.arange(s.size)
                new_code = np.where(vis, det, s)
            cur = cur[src_rows]
            cur[:, j] = new_code
            base = base[src_rows]
        src = rows[base]
        dst = space.encode(p2[base], np.ones(src.size, np.int64), cur)
        if moving and robot.slip_exact != 0:
            # Slip (docs/semantics.md section 10.2): Player 2 has picked the concrete state (a
            # branch); the move then fails with probability q and R stays on its cell. A
            # heading robot sees what it saw: every mover keeps its status, and the slip
            # successor is the same for every branch of the block. A compass robot turns, and
            # its branch says what each outcome reveals (`joint`). Each branch gets
            # (1 - q, success) and (q, slip).
            fail = robot.fail[p[src], m]
            kept = cur_fail if joint else status[src]
            slips.append(Entries(src, np.full(src.size, m), np.zeros(src.size, np.int64),
                                 space.encode(fail, np.ones(src.size, np.int64), kept),
                                 np.full(src.size, robot.slip)))
            parts.append(Entries(src, np.full(src.size, m), np.zeros(src.size, np.int64), dst,
                                 np.full(src.size, 1.0 - robot.slip)))
        else:
            parts.append(Entries(src, np.full(src.size, m), np.zeros(src.size, np.int64), dst, np.ones(src.size)))
    e = Entries.concat(parts)
    e = Entries(e.src, e.action, _within_group_index(e.src, e.action), e.dst, e.prob)
    if not slips:
        return e
    # each slip entry belongs to the branch of the success entry it was made beside
    moving_rows = np.flatnonzero(robot.moving[e.action])
    s = Entries.concat(slips)
    return Entries.concat([e, Entries(s.src, s.action, e.branch[moving_rows], s.dst, s.prob)])


def _hidden_status(space: BlockSpace, history: History, s: np.ndarray, rcell: np.ndarray) -> np.ndarray:
    """Return the status of a mover with status ``s`` after its own move ends hidden from ``rcell``."""
    F, far = space.n_cells, space.far
    out = np.empty(s.shape, dtype=np.int64)
    seen = s < far
    out[seen] = far + history.disappear(s[seen] % F, rcell[seen])
    out[~seen] = far + history.after_mover(s[~seen] - far, rcell[~seen])
    return out


def _allowed_boundary(tables: CellTables, history: History, info: np.ndarray, rcell: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(row, cell)``: the allowed hidden cells with a visible neighbour, per far row."""
    pos, bcells = expand_csr(tables.boundary_ptr, tables.boundary_cells, rcell)
    keep = history.admits(info[pos], rcell[pos], bcells)
    return pos[keep], bcells[keep]


def _mover_turn(world: World, tables: CellTables, space: BlockSpace, history: History, mover: int,
                idx: np.ndarray, p: np.ndarray, status: np.ndarray) -> Entries:
    """Return the entries of ``mover``'s move from blocks ``idx`` (its turn, not absorbing)."""
    F, far = space.n_cells, space.far
    n = space.n_movers
    s = status[idx, mover]
    rcell = world.view_of[p[idx]]
    hidden_code = _hidden_status(space, history, s, rcell)
    # Player-2 choices: (row, branch, concrete cell of the moving mover)
    known_rows = np.flatnonzero(s < far)
    far_rows = np.flatnonzero(s >= far)
    info = s[far_rows] - far
    pos, bcells = _allowed_boundary(tables, history, info, rcell[far_rows])
    b_rows = far_rows[pos]
    b_branch = _within_group_index(b_rows, np.zeros(b_rows.size, np.int64)) + 1
    # allowed hidden cells without a visible neighbour: the mover stays far with probability 1
    interior = far_rows[history.count(info, rcell[far_rows]) > np.bincount(pos, minlength=far_rows.size)]
    ch_row = np.concatenate([known_rows, b_rows])
    ch_branch = np.concatenate([np.zeros(known_rows.size, np.int64), b_branch])
    ch_cell = np.concatenate([s[known_rows] % F, bcells])
    # a chase/avoid mover's target is R's cell, not its view row (a pose below 360 degrees)
    steps_row, new_cell, prob = world.move_table(mover).steps(ch_cell, world.robot.cell[p[idx[ch_row]]])
    row = ch_row[steps_row]
    code = np.where(tables.visible(rcell[row], new_cell), new_cell, hidden_code[row])
    row = np.concatenate([row, interior])
    branch = np.concatenate([ch_branch[steps_row], np.zeros(interior.size, np.int64)])
    code = np.concatenate([code, hidden_code[interior]])
    prob = np.concatenate([prob, np.ones(interior.size)])
    src = idx[row]
    st = status[src].copy()
    st[:, mover] = code
    dst = space.encode(p[src], np.full(src.size, (mover + 2) % (n + 1)), st)
    return Entries(src, np.full(src.size, MOVE), branch, dst, prob)


def _successors(world: World, tables: CellTables, space: BlockSpace, history: History):
    """Return the block successor function of the abstract game."""

    def successors(keys: np.ndarray) -> Entries:
        p, t, status = space.decode(keys)
        goal, collision = is_absorbing(world, space, p, status)
        stop = goal | collision
        parts: list[Entries] = []
        idx = np.flatnonzero(stop)
        parts.append(Entries.self_loops(idx, keys, STAY))  # goal and collision states are absorbing
        parts.append(_robot_turn(world, tables, space, history, keys, np.flatnonzero(~stop & (t == 0)), p, status))
        for mv in range(space.n_movers):
            parts.append(_mover_turn(world, tables, space, history, mv, np.flatnonzero(~stop & (t == mv + 1)), p, status))
        return Entries.concat(parts)

    return successors


def _support_sizes(world: World, tables: CellTables, rcell: np.ndarray, cell: np.ndarray, mover: int,
                   robot_cell: np.ndarray) -> np.ndarray:
    """Return the number of distinct successor statuses of a mover at ``cell`` seen from view row ``rcell``.

    One per visible cell it may move to, plus one when it may end hidden (its move table's
    support, docs/semantics.md section 10.1; a stay on a visible cell is a visible successor).
    ``robot_cell`` is R's free cell (the ``chase``/``avoid`` target); ``rcell`` its view row
    (`World.view_of`), which is R's pose with a field of view below 360 degrees.
    """
    table = world.move_table(mover)
    if table.uniform is None:
        row, new, _ = table.steps(cell, robot_cell)
        vis = tables.visible(rcell[row], new)
        return (np.bincount(row[vis], minlength=cell.size)
                + (np.bincount(row[~vis], minlength=cell.size) > 0)).astype(np.int64)
    nbr = world.mover.moves[cell]
    has = nbr >= 0
    vis = has & tables.visible(np.repeat(rcell[:, None], nbr.shape[1], axis=1), np.where(has, nbr, 0))
    hidden = has & ~vis
    return vis.sum(axis=1) + ((hidden.sum(axis=1) > 0) | (has.sum(axis=1) == 0))


def concrete_counts(space: BlockSpace, history: History, rcell: np.ndarray, status: np.ndarray) -> np.ndarray:
    """Return ``(N, n)``: the concrete cells of each mover status (1 if visible or known, else ``|A|``)."""
    conc = np.ones(status.shape, dtype=np.float64)
    for j in range(space.n_movers):
        sel = np.flatnonzero(status[:, j] >= space.far)
        conc[sel, j] = history.count(status[sel, j] - space.far, rcell[sel])
    return conc


def _paper_counts(world: World, tables: CellTables, space: BlockSpace, history: History, block_keys: np.ndarray,
                  game: SparseGame, n_blocks: int, n_actions: np.ndarray) -> GameCounts:
    """Return the sizes of the game of the paper's definition (docs/counting.md)."""
    p, t, status = space.decode(block_keys)
    goal, collision = is_absorbing(world, space, p, status)
    active = ~(goal | collision)
    rcell = world.view_of[p]
    conc = concrete_counts(space, history, rcell, status)
    empty = active & (conc == 0).any(axis=1)
    if empty.any():
        # a far mover with no allowed hidden cell: Player 2 has no concrete state to pick, so
        # the history rule lost a mover that may really be there (invariant (I) broken)
        raise InternalError(f"{int(empty.sum())} reachable blocks have a far mover with no allowed hidden cell "
                            f"(a history rule lost the mover; docs/semantics.md section 7.1)")
    all_conc = conc.prod(axis=1)
    p1_choices = n_actions
    p2_states = int(p1_choices[active].sum())
    choices = float(p1_choices.sum())
    transitions = float(p1_choices.sum())  # each Player-1 choice is one Dirac transition
    # R's turn: one Dirac choice per concrete state, for each enabled movement
    r = active & (t == 0)
    choices += float((all_conc[r] * p1_choices[r]).sum())
    transitions += float((all_conc[r] * p1_choices[r]).sum())
    if world.robot.slip_exact != 0:
        # a slipping move has two outcomes (moved, slipped) per concrete state
        n_moving = ((world.robot.succ >= 0) & world.robot.moving[None, :]).sum(axis=1)
        transitions += float((all_conc[r] * n_moving[p[r]]).sum())
    for mv in range(space.n_movers):
        sel = np.flatnonzero(active & (t == mv + 1))
        s = status[sel, mv]
        rc = rcell[sel]
        supp = np.zeros(sel.size)
        det = s < space.far
        robot_cell = world.robot.cell[p[sel]]
        supp[det] = _support_sizes(world, tables, rc[det], s[det] % space.n_cells, mv, robot_cell[det])
        far_sel = np.flatnonzero(~det)
        # allowed boundary cells have their own support; every other allowed cell stays far
        pos, bcells = _allowed_boundary(tables, history, s[far_sel] - space.far, rc[far_sel])
        bsupp = _support_sizes(world, tables, rc[far_sel][pos], bcells, mv, robot_cell[far_sel][pos]).astype(np.float64)
        n_b = np.bincount(pos, minlength=far_sel.size)
        supp[far_sel] = np.bincount(pos, weights=bsupp, minlength=far_sel.size) + (conc[sel[far_sel], mv] - n_b)
        others = np.prod(np.delete(conc[sel], mv, axis=1), axis=1)  # the other movers' concrete cells
        choices += float(all_conc[sel].sum())
        transitions += float((supp * others).sum())
    n_states = game.n_states
    return GameCounts(
        player1_states=n_blocks,
        player2_states=p2_states,
        choices=int(round(choices)),
        transitions=int(round(transitions)),
        stored_choices=game.n_choices,
        stored_transitions=game.n_transitions,
    ) if n_states else GameCounts(0, 0, 0, 0, 0, 0)


def block_space(world: World, history: History) -> BlockSpace:
    """Return the block encoding of ``world`` with the far codes of ``history``."""
    return BlockSpace(world.robot.n_positions, len(world.mover.initial), world.grid.n_free, history.n_info)


def build_abstract_game(world: World, tables: CellTables, refinement: Refinement = Refinement.ONE_STEP, *,
                        history_cap: int | None = None, regions: tuple[Region, ...] | None = None,
                        history: History | None = None, max_blocks: int | None = None) -> AbstractGame:
    """Return the reachable abstract game of ``world`` under ``refinement`` (docs/semantics.md sections 6-7).

    ``history_cap`` (multi-step) defaults to ``world.scenario.history_cap``, else the diameter
    of the mover's world graph; ``regions`` (regions) defaults to ``world.scenario.regions``
    (free cells in no region form an implicit region ``rest``). A prebuilt ``history``
    (`symgame.world.history.make_history`) replaces both. Raises
    `symgame.results.UnsupportedError` when the blocks do not fit the int64 key encoding.
    """
    if history is None:
        history = make_history(world, tables, refinement, history_cap=history_cap, regions=regions)
    elif history.refinement is not refinement:
        raise ValueError(f"history is for {history.refinement.value!r}, not for {refinement.value!r}")
    space = block_space(world, history)
    try:
        key_space = space.radix.size
    except OverflowError:
        raise UnsupportedError(
            f"the {refinement.value} blocks do not fit 62-bit keys: {space.n_positions} positions, "
            f"{space.n_movers} movers, {2 * space.n_cells + space.n_info} statuses per mover "
            f"({space.n_info} far histories); use fewer movers, a smaller cap or fewer regions") from None
    ex = explore(initial_block(world, tables, space, history), _successors(world, tables, space, history), key_space,
                 max_states=max_blocks)
    e = ex.entries
    nb = ex.keys.size
    game, n_actions, p2_block, p2_action = _assemble(e, nb)
    p, t, status = space.decode(ex.keys)
    goal, collision = is_absorbing(world, space, p, status)
    n = game.n_states
    game = SparseGame(player=game.player, row_start=game.row_start, matrix=game.matrix,
                      goal=np.concatenate([goal, np.zeros(n - nb, bool)]),
                      bad=np.concatenate([collision & ~goal, np.zeros(n - nb, bool)]),
                      initial=0, choice_label=game.choice_label)
    counts = _paper_counts(world, tables, space, history, ex.keys, game, nb, n_actions)
    return AbstractGame(
        game=game, space=space, block_keys=ex.keys, refinement=refinement, counts=counts, layers=ex.layers,
        p2_block=p2_block, p2_action=p2_action, history=history, robot=world.robot,
    )


def describe_blocks(abstract: AbstractGame, actions: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Return per block (index order of ``abstract.block_keys``) what a controller needs to know.

    Keys: ``position``, ``robot_cell``, ``heading``, ``turn`` (length ``n_blocks``);
    ``kind`` (``(n_blocks, n)``: `symgame.world.history.VISIBLE` / ``KNOWN`` / ``FAR``),
    ``mover_cell`` (the visible or known cell, -1 if far), ``info`` (the far history code,
    -1 if not far) and the history's own fields, also ``(n_blocks, n)``: multi-step
    ``last_cell`` and ``moves`` (``-1`` and the cap for plain far); regions ``regions``
    (bitmask, bit ``b`` = ``abstract.history.names[b]``); components ``components``
    (bitmask over the components of R's cell, `symgame.world.cells.ComponentTables.labels`).
    With ``actions`` (an action label per block, `symgame.explicit.lifting.block_actions`)
    also ``action``.
    Cells are free-cell indices of ``world.grid``.
    """
    space = abstract.space
    F = space.n_cells
    p, t, status = space.decode(abstract.block_keys)
    history = abstract.history
    out: dict[str, np.ndarray] = {
        "position": p, "turn": t,
        "robot_cell": p // 4 if abstract.robot is None else abstract.robot.cell[p],
        "heading": p % 4 if abstract.robot is None else abstract.robot.heading[p],
        "kind": status_kind(status, F), "mover_cell": status_cell(status, F), "info": status_info(status, F),
    }
    if history is not None:
        far = out["kind"] == FAR
        for name, values in history.describe(np.where(far, out["info"], 0)).items():
            values = np.asarray(values, dtype=np.int64)
            out[name] = np.where(far, values, -1)
    if actions is not None:
        out["action"] = np.asarray(actions)
    return out


def _assemble(e: Entries, nb: int) -> tuple[SparseGame, np.ndarray, np.ndarray, np.ndarray]:
    """Return the stored game of explored block entries (labels not yet set), and per block its action count.

    Player-2 states that would only relay a single distribution are not materialised:
    a (block, action) with one branch becomes a Player-1 row carrying that distribution;
    a block at a far mover's turn (a single action, several branches) is itself the
    Player-2 state. Only (block, action) pairs with several branches and a choice of
    actions get a Player-2 state of their own. Values are unchanged: max over one
    option, or min over one option, is that option.
    """
    # every temporary of the entries' size is int32 where that suffices and goes as soon as it
    # is used (docs/performance.md): the entries are the largest arrays of the build
    n_entries = e.src.size
    itype = np.int32 if max(n_entries, 2 * nb) < 2**31 - 1 else np.int64
    order, gid = group_rows(e.src, e.action)
    first = np.ones(order.size, dtype=bool)
    first[1:] = gid[1:] != gid[:-1]
    g_block = e.src[order[first]].astype(np.int64)
    g_action = e.action[order[first]].astype(np.int64)
    del first
    n_groups = g_block.size
    n_actions = np.bincount(g_block, minlength=nb)
    entry_group = np.empty(order.size, dtype=itype)
    entry_group[order] = gid
    del order, gid
    # distinct (group, branch) pairs: the distributions
    b_order, b_gid = group_rows(entry_group, e.branch)
    b_first = np.ones(b_order.size, dtype=bool)
    b_first[1:] = b_gid[1:] != b_gid[:-1]
    bg_group = entry_group[b_order[b_first]].astype(np.int64)
    del entry_group, b_first
    entry_bg = np.empty(b_order.size, dtype=itype)
    entry_bg[b_order] = b_gid
    del b_order, b_gid
    n_branches = np.bincount(bg_group, minlength=n_groups)
    single = n_branches == 1
    block_is_p2 = np.zeros(nb, dtype=bool)
    # only at a mover's turn: R's single enabled action (a compass robot in a dead end) keeps
    # its own Player-2 state, so that every block at R's turn stays Player 1's
    as_block_p2 = ~single & (n_actions[g_block] == 1) & (g_action == MOVE)
    block_is_p2[g_block[as_block_p2]] = True
    own_p2 = ~single & ~as_block_p2
    p2_id = np.full(n_groups, -1, dtype=np.int64)
    p2_id[own_p2] = nb + np.arange(int(own_p2.sum()))
    n = nb + int(own_p2.sum())
    # rows: distributions owned by their block (single branch, or the block is Player 2's),
    # relay rows block -> own Player-2 state, and the rows of those Player-2 states
    n_bg = bg_group.size
    bg_owner = np.where(own_p2[bg_group], p2_id[bg_group], g_block[bg_group])
    bg_label = np.where(single[bg_group], g_action[bg_group], -1)
    relay = np.flatnonzero(own_p2)
    relay_key = np.searchsorted(bg_group, relay)  # first distribution of the group keeps action order
    row_owner = np.concatenate([bg_owner, g_block[relay]])
    row_key = np.concatenate([np.arange(n_bg), relay_key])
    row_label = np.concatenate([bg_label, g_action[relay]])
    row_order = lexsort_rows(row_owner, row_key, np.concatenate([np.ones(n_bg, np.int64), np.zeros(relay.size, np.int64)]))
    del row_key
    row_index = np.empty(row_order.size, dtype=itype)
    row_index[row_order] = np.arange(row_order.size, dtype=itype)
    # the CSR arrays as scipy's COO conversion would make them (entries in input order within
    # each row: a stable sort by row), without the COO copies; sum_duplicates then sums
    # repeated destinations exactly as before
    entry_row = row_index[entry_bg]
    del entry_bg
    relay_row = row_index[n_bg:]
    del row_index
    counts = np.bincount(entry_row, minlength=row_order.size) + np.bincount(relay_row, minlength=row_order.size)
    by_row = np.argsort(np.concatenate([entry_row, relay_row]), kind="stable")
    del entry_row
    indptr = np.zeros(row_order.size + 1, dtype=itype)
    np.cumsum(counts, out=indptr[1:])
    del counts
    relay_at = by_row >= n_entries  # positions taken by the relay entries
    indices = np.empty(by_row.size, dtype=itype)
    data = np.empty(by_row.size)
    entry_pos = by_row[~relay_at]
    indices[~relay_at] = e.dst[entry_pos]
    data[~relay_at] = e.prob[entry_pos]
    del entry_pos
    indices[relay_at] = p2_id[relay][by_row[relay_at] - n_entries]
    data[relay_at] = 1.0
    del by_row, relay_at
    matrix = sp.csr_array((data, indices, indptr), shape=(row_order.size, n))
    del data, indices, indptr
    matrix.sum_duplicates()
    row_start = np.concatenate([[0], np.cumsum(np.bincount(row_owner, minlength=n))]).astype(np.int64)
    player = np.concatenate([np.where(block_is_p2, PLAYER2, PLAYER1).astype(np.int8), np.full(n - nb, PLAYER2, np.int8)])
    game = SparseGame(player=player, row_start=row_start, matrix=matrix, goal=np.zeros(n, bool), bad=np.zeros(n, bool),
                      initial=0, choice_label=row_label[row_order])
    return game, n_actions, g_block[relay], g_action[relay]
