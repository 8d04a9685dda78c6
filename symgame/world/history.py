"""Mover statuses of the abstract game and the far-status bookkeeping of each refinement.

docs/semantics.md sections 6 and 7. A block stores one *status* per mover, an integer code:

* ``c`` (``0 <= c < F``): visible at free cell ``c``;
* ``F + c``: known but invisible at ``c`` (one-step history: R lost sight of the mover by its
  own move, and the mover has not moved since); every refinement but ``none`` has it;
* ``2F + info``: far, with the refinement's history ``info`` in ``0 .. n_info - 1``.

What ``info`` means is the business of a `History`, one class per refinement:

* `History` (``none``, ``one-step``): a single code 0, "anywhere hidden from R".
* `MultiStepHistory`: 0 = plain far (the cap was reached), else the last known cell ``l``
  and the number ``m`` (``1 <= m < cap``) of the mover's moves since; Player 2 may pick the
  hidden cells at graph distance ``<= m`` from ``l``.
* `RegionHistory`: a bitmask of the regions the mover may be in.
* `ComponentHistory`: a bitmask of the connected components of R's current invisible area
  the mover may be in.

For every status the *allowed set* ``A(info, p)`` is the set of hidden cells Player 2 may
pick with R in view row ``p`` (`symgame.world.World.view_of`: R's cell with ``fov 360``, its
pose with a smaller field of view, docs/semantics.md section 10.3; every ``rcell`` argument
below is a view row and every ``edge`` one of R's steps, `World.view_steps`); it is always a subset of ``inv(p)``. The update rules keep the
invariant "the concrete mover cell is in the allowed set of its block", which is what makes
every refinement sound (its blocks are finer than the one-step game's, with smaller
allowed sets) and lets the lifted chain find its block in the game. All methods are
vectorised over rows of ``(info, R cell, ...)``; loops run over regions or components
(at most 62), never over states or cells.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from symgame.errors import UnsupportedError
from symgame.model import Cell, Refinement, Region
from symgame.world import World
from symgame.world.cells import CellTables, ComponentTables, expand_csr, invisible_components

VISIBLE, KNOWN, FAR = 0, 1, 2
"""The observation kinds of a mover (docs/semantics.md section 5): seen, known cell while
hidden, far. Defined here once; the symbolic encoding's ``k<j>`` variables and the PRISM
export's status variables use these values (see `status_kind`)."""

MAX_MASK_BITS = 62
"""Regions or components a bitmask history can hold (int64 keys)."""

REST_REGION = "rest"
"""Name of the implicit region of the free cells that no declared region covers."""


def status_kind(status: np.ndarray, n_cells: int) -> np.ndarray:
    """Return `VISIBLE`, `KNOWN` or `FAR` for each status code."""
    s = np.asarray(status, dtype=np.int64)
    return np.where(s < n_cells, VISIBLE, np.where(s < 2 * n_cells, KNOWN, FAR))


def status_cell(status: np.ndarray, n_cells: int) -> np.ndarray:
    """Return the cell of visible and known statuses, -1 for far ones."""
    s = np.asarray(status, dtype=np.int64)
    return np.where(s < 2 * n_cells, s % max(n_cells, 1), -1)


def status_info(status: np.ndarray, n_cells: int) -> np.ndarray:
    """Return the far history ``info`` of far statuses, -1 for the others."""
    s = np.asarray(status, dtype=np.int64)
    return np.where(s >= 2 * n_cells, s - 2 * n_cells, -1)


def _moves(world: World, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(row, cell)``: the cells a mover on each of ``cells`` can move to.

    Read from the world's history moves (`symgame.world.graphs.history_moves`): the uniform
    moves of section 2, plus a stay on every cell when some mover's model may stay
    (docs/semantics.md section 10.1), so a stay is a move to the same cell and the region,
    component and multi-step rules below count it like any move.
    """
    cells = np.asarray(cells, dtype=np.int64)
    t = world.history_moves if world.history_moves is not None else world.mover.transition
    return expand_csr(t.indptr.astype(np.int64), t.indices.astype(np.int64), cells)


def _move_reach(world: World, labels_of, n_bits: int) -> np.ndarray:
    """Return ``(V, K)`` bitmasks ``reach[p, a]`` (``p`` a view row): the sets ``b`` one hidden move away from set ``a``.

    ``labels_of(ps)`` gives, for a chunk of R cells ``ps``, a ``(len(ps), F)`` array with
    the set (region or component) of every cell hidden from ``p``, -1 for visible cells.
    Bit ``b`` of ``reach[p, a]`` is set iff some move ``c -> c2`` of the mover has ``c`` in
    set ``a``, ``c2`` in set ``b``, both hidden from ``p``:
    ``reach[p, a] = OR { 1 << lab(p, c2) : (c, c2) a move, lab(p, c) = a, lab(p, c2) >= 0 }``.
    Chunked over R cells so that a chunk holds about 4M (R cell, move) pairs.
    """
    F, V, K = world.grid.n_free, world.n_views, n_bits
    mr, mc = _moves(world, np.arange(F, dtype=np.int64))
    powers = np.left_shift(np.int64(1), np.arange(K, dtype=np.int64))
    reach = np.zeros((V, K), dtype=np.int64)
    rows_per_chunk = max(1, (1 << 22) // max(mr.size, 1))
    for start in range(0, V, rows_per_chunk):
        ps = np.arange(start, min(V, start + rows_per_chunk), dtype=np.int64)
        lab = np.asarray(labels_of(ps), dtype=np.int16)  # K <= 62: pair codes fit int16
        a, b = lab[:, mr], lab[:, mc]
        # pair code a * K + b of each hidden move, K * K (a dump column) for the others
        code = np.where((a >= 0) & (b >= 0), a * np.int16(K) + b, np.int16(K * K))
        present = np.zeros((ps.size, K * K + 1), dtype=bool)
        present[np.arange(ps.size)[:, None], code] = True
        reach[ps] = present[:, :K * K].reshape(ps.size, K, K).astype(np.int64) @ powers
    return reach


def _or_bits(row: np.ndarray, bits: np.ndarray, n_rows: int) -> np.ndarray:
    """Return per row the OR of ``1 << bits`` over its entries."""
    out = np.zeros(n_rows, dtype=np.int64)
    if row.size:
        np.bitwise_or.at(out, row, np.left_shift(np.int64(1), bits.astype(np.int64)))
    return out


class History:
    """Far statuses without history: ``none`` and ``one-step`` (a single far code 0).

    Subclasses refine "far" by what R's observations tell about where a hidden mover can be.
    """

    n_info: int = 1

    def __init__(self, world: World, tables: CellTables, refinement: Refinement) -> None:
        self.world = world
        self.tables = tables
        self.refinement = refinement
        self.n_cells = tables.n_cells

    @property
    def one_step(self) -> bool:
        """Return whether a mover R loses from view by its own move stays "known" (all but ``none``)."""
        return self.refinement is not Refinement.NONE

    def initial_info(self, rcell: int) -> int:
        """Return the history of a mover that starts hidden from R at ``rcell``: the least informative."""
        return 0

    def admits(self, info: np.ndarray, rcell: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """Return whether hidden ``cells`` are in the allowed set of ``info`` at R cell ``rcell``.

        ``cells`` must be hidden from ``rcell``; only the history is checked.
        """
        return np.ones(np.broadcast(np.asarray(info), np.asarray(cells)).shape, dtype=bool)

    def count(self, info: np.ndarray, rcell: np.ndarray) -> np.ndarray:
        """Return ``|A(info, rcell)|``, the concrete cells of a far status (docs/counting.md)."""
        return self.tables.n_invisible(np.asarray(rcell, dtype=np.int64)) + 0 * np.asarray(info, dtype=np.int64)

    def after_robot(self, info: np.ndarray, edge: np.ndarray) -> np.ndarray:
        """Return the history after R's step ``edge`` (`World.view_steps`) when the mover stays hidden.

        Steps that keep R's view row (turns with ``fov 360``) have no edge and keep the history.
        """
        return np.asarray(info, dtype=np.int64).copy()

    def after_mover(self, info: np.ndarray, rcell: np.ndarray) -> np.ndarray:
        """Return the history after the hidden mover's own move that keeps it hidden from ``rcell``."""
        return np.asarray(info, dtype=np.int64).copy()

    def disappear(self, cells: np.ndarray, rcell: np.ndarray) -> np.ndarray:
        """Return the history of a mover that leaves R's view by its own move from ``cells``.

        ``cells`` is where it was seen (visible) or remembered (known) before the move.
        """
        return np.zeros(np.asarray(cells).shape, dtype=np.int64)

    def describe(self, info: np.ndarray) -> dict[str, np.ndarray]:
        """Return the history's fields for far ``info`` codes (empty: nothing to tell)."""
        return {}


class MultiStepHistory(History):
    """Multi-step history: the last known cell ``l`` and the moves ``m`` since (docs/semantics.md section 7).

    ``info = 0`` is plain far (``m`` reached the cap); ``info = 1 + l * (cap - 1) + (m - 1)``
    for ``1 <= m < cap``. Player 2 may pick the hidden cells at distance ``<= m`` from ``l`` in
    the mover's world graph.
    """

    def __init__(self, world: World, tables: CellTables, history_cap: int | None = None) -> None:
        super().__init__(world, tables, Refinement.MULTI_STEP)
        F = self.n_cells
        dist = world.mover.distances()
        diameter = int(dist.max(initial=0))
        cap = diameter if history_cap is None else int(history_cap)
        if cap < 1:
            if history_cap is not None:
                raise UnsupportedError(f"history cap {history_cap}: expected a positive number of moves")
            cap = 1  # a world of one free cell: nothing to remember beyond one step
        # A counter m >= diameter already allows every cell of l's component: a larger cap adds
        # only states equal to m = diameter (exact when the free cells are connected; see
        # docs/limits.md). Clamping keeps n_info (and memory) bounded for any requested cap.
        cap = min(cap, diameter + 1)
        self.cap = cap
        self.diameter = diameter
        self.n_info = 1 + F * (cap - 1)
        # unreachable pairs get a distance no history reaches
        far_away = cap + 1
        self.dist = np.where(dist < 0, far_away, np.minimum(dist, far_away)).astype(np.int16 if far_away < 2**15 else np.int32)
        # ball_size[l, m] = #{c : d(l, c) <= m} for m < cap
        near = self.dist < cap
        ls, cs = np.nonzero(near)
        hist = np.bincount(ls * cap + self.dist[ls, cs].astype(np.int64), minlength=F * cap).reshape(F, cap)
        self.ball_size = np.cumsum(hist, axis=1)

    def decode(self, info: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(l, m)`` of ``info`` codes; plain far gives ``(-1, cap)``."""
        info = np.asarray(info, dtype=np.int64)
        span = max(self.cap - 1, 1)
        k = np.maximum(info - 1, 0)
        return np.where(info > 0, k // span, -1), np.where(info > 0, k % span + 1, self.cap)

    def encode(self, last: np.ndarray, moves: np.ndarray) -> np.ndarray:
        """Return the ``info`` code of ``(l, m)``; ``m >= cap`` gives plain far."""
        last = np.asarray(last, dtype=np.int64)
        moves = np.asarray(moves, dtype=np.int64)
        return np.where(moves >= self.cap, 0, 1 + last * (self.cap - 1) + (moves - 1))

    def admits(self, info, rcell, cells):
        """Return whether ``cells`` are within ``m`` moves of ``l`` (always, for plain far)."""
        l, m = self.decode(info)
        cells = np.asarray(cells, dtype=np.int64)
        return (l < 0) | (self.dist[np.maximum(l, 0), cells] <= m)

    def count(self, info, rcell):
        """Return ``|ball(l, m) \\ vis(p)|``, or ``|inv(p)|`` for plain far."""
        info = np.asarray(info, dtype=np.int64)
        rcell = np.broadcast_to(np.asarray(rcell, dtype=np.int64), info.shape)
        out = self.tables.n_invisible(rcell).astype(np.int64)
        sel = np.flatnonzero(info > 0)
        if sel.size:
            l, m = self.decode(info[sel])
            pos, c = expand_csr(self.tables.visible_ptr, self.tables.visible_cells, rcell[sel])
            seen_in_ball = np.bincount(pos, weights=self.dist[l[pos], c] <= m[pos], minlength=sel.size)
            out[sel] = self.ball_size[l, m] - seen_in_ball.astype(np.int64)
        return out

    def after_mover(self, info, rcell):
        """Return ``(l, m + 1)``, plain far at the cap."""
        l, m = self.decode(info)
        return np.where(l < 0, 0, self.encode(np.maximum(l, 0), m + 1))

    def disappear(self, cells, rcell):
        """Return ``(l = cells, m = 1)`` (plain far when the cap is 1)."""
        cells = np.asarray(cells, dtype=np.int64)
        return self.encode(cells, np.ones(cells.shape, dtype=np.int64))

    def describe(self, info):
        """Return ``last_cell`` and ``moves`` (``-1`` and ``cap`` for plain far)."""
        l, m = self.decode(info)
        return {"last_cell": l, "moves": m}


class _MaskHistory(History):
    """A history that is a bitmask over ``n_bits`` sets of cells (regions or components)."""

    n_bits: int
    reach: np.ndarray
    """``(F, n_bits)`` bitmasks: the sets one hidden move away from each set (see `_move_reach`)."""

    def _sum_over_bits(self, mask: np.ndarray, table: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Return per row ``sum_b bit(mask, b) * table[rows, b]``."""
        out = np.zeros(mask.shape, dtype=np.int64)
        for b in range(self.n_bits):
            on = ((mask >> b) & 1).astype(bool)
            out[on] += table[rows[on], b]
        return out

    def _or_over_bits(self, mask: np.ndarray, table: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Return per row the OR of ``table[rows, b]`` over the bits ``b`` of ``mask``."""
        out = np.zeros(mask.shape, dtype=np.int64)
        for b in range(self.n_bits):
            on = ((mask >> b) & 1).astype(bool)
            out[on] |= table[rows[on], b]
        return out

    def describe(self, info):
        """Return the bitmask itself under the history's name."""
        return {self.mask_name: np.asarray(info, dtype=np.int64)}

    def after_mover(self, info, rcell):
        """Return the sets holding a hidden cell one move from a hidden cell of a possible set.

        ``info' = OR_{a in info} reach[p, a]`` (docs/semantics.md section 7): the mover was on
        a hidden cell of a possible set and made one move of its transition table to a
        hidden cell, so it is in a set of ``info'``. A set is not kept merely because it
        was possible: the mover left its cell (unless its table lets it stay, and then
        ``reach[p, a]`` holds ``a`` itself), and a set whose moves all end in view drops out.
        """
        info = np.asarray(info, dtype=np.int64)
        return self._or_over_bits(info, self.reach, np.broadcast_to(np.asarray(rcell, dtype=np.int64), info.shape))


class RegionHistory(_MaskHistory):
    """Region-based multi-step history: a bitmask of possible regions (docs/semantics.md section 7).

    Regions partition the free cells; free cells in no declared region form the implicit
    region `REST_REGION` (last bit). Rules, with ``A = union of possible regions & inv(p)``:

    * a mover that leaves the view from cell ``c`` may be in the regions of ``c``'s hidden
      free neighbours (``c`` itself if it has none);
    * a hidden mover's move that keeps it hidden gives exactly the regions holding a hidden
      cell one move (of the mover's transition table) from a hidden cell of a possible
      region; the regions that were possible are not kept as such (`after_mover`);
    * R's move from ``p`` to ``q`` keeps a possible region only if it has a cell hidden from
      both ``p`` and ``q`` (the mover did not move, so it is on such a cell).
    """

    mask_name = "regions"

    def __init__(self, world: World, tables: CellTables, regions: tuple[Region, ...] | None = None) -> None:
        super().__init__(world, tables, Refinement.REGIONS)
        F = self.n_cells
        regions = world.scenario.regions if regions is None else tuple(regions)
        region_of = np.full(F, -1, dtype=np.int64)
        names: list[str] = []
        for region in regions:
            idx = np.array([world.grid.index_of[y, x] for (x, y) in region.cells
                            if 0 <= x < world.grid.width and 0 <= y < world.grid.height], dtype=np.int64)
            idx = idx[idx >= 0]  # obstacle cells belong to no region
            if np.any(region_of[idx] >= 0):
                other = names[int(region_of[idx][region_of[idx] >= 0][0])]
                raise UnsupportedError(f"regions {other!r} and {region.name!r} overlap; regions must be disjoint")
            region_of[idx] = len(names)
            names.append(region.name)
        if np.any(region_of < 0):
            region_of[region_of < 0] = len(names)
            names.append(REST_REGION)
        if len(names) > MAX_MASK_BITS:
            raise UnsupportedError(f"{len(names)} regions (with the implicit {REST_REGION!r}); "
                                   f"the region refinement handles at most {MAX_MASK_BITS}")
        self.region_of = region_of
        self.names = tuple(names)
        K = self.n_bits = len(names)
        self.n_info = 1 << K
        # |X & inv(p)| per view row p and region X
        V = world.n_views
        vp = np.repeat(np.arange(V, dtype=np.int64), np.diff(tables.visible_ptr))
        seen = np.bincount(vp * K + region_of[tables.visible_cells], minlength=V * K).reshape(V, K)
        self.hidden_count = np.bincount(region_of, minlength=K)[None, :] - seen
        # keep[e]: regions with a cell hidden from both ends of R's step e
        step_src, step_dst = world.view_steps()
        E = step_src.size
        ep = np.repeat(np.arange(E, dtype=np.int64), np.diff(tables.edge_ptr))
        newly = np.bincount(ep * K + region_of[tables.edge_cells], minlength=E * K).reshape(E, K)
        powers = np.left_shift(np.int64(1), np.arange(K, dtype=np.int64))
        both = (self.hidden_count[step_src] - newly) > 0
        both &= (step_dst >= 0)[:, None]
        self.keep = both.astype(np.int64) @ powers
        vis = sp.csr_array(world.visible, dtype=bool)
        # reach[p, a]: regions with a hidden cell one move from a hidden cell of region a
        self.reach = _move_reach(world, lambda ps: np.where(vis[ps].toarray(), -1, region_of[None, :]), K)

    def initial_info(self, rcell):
        """Return every region with a cell hidden from ``rcell``."""
        return int(((self.hidden_count[rcell] > 0).astype(np.int64) << np.arange(self.n_bits)).sum())

    def admits(self, info, rcell, cells):
        """Return whether the region of each cell is possible."""
        return ((np.asarray(info, dtype=np.int64) >> self.region_of[np.asarray(cells, dtype=np.int64)]) & 1).astype(bool)

    def count(self, info, rcell):
        """Return the hidden cells of the possible regions."""
        info = np.asarray(info, dtype=np.int64)
        return self._sum_over_bits(info, self.hidden_count, np.broadcast_to(np.asarray(rcell, dtype=np.int64), info.shape))

    def after_robot(self, info, edge):
        """Return the possible regions that keep a cell hidden from both ends of the step."""
        return np.asarray(info, dtype=np.int64) & self.keep[np.asarray(edge, dtype=np.int64)]

    def disappear(self, cells, rcell):
        """Return the regions of the hidden cells one move from ``cells``."""
        cells = np.asarray(cells, dtype=np.int64)
        rcell = np.broadcast_to(np.asarray(rcell, dtype=np.int64), cells.shape)
        row, c2 = _moves(self.world, cells)
        hidden = ~self.tables.visible(rcell[row], c2)
        return _or_bits(row[hidden], self.region_of[c2[hidden]], cells.size)

    def region_cells(self, bit: int) -> list[Cell]:
        """Return the cells of region number ``bit`` (the order of `names`)."""
        return [tuple(int(v) for v in xy) for xy in self.world.grid.free_cells[self.region_of == bit]]


class ComponentHistory(_MaskHistory):
    """Component history: a bitmask over the components of R's invisible area (docs/semantics.md section 7).

    Components are those of `symgame.world.cells.ComponentTables` (numbered per R cell
    by their first cell). A mover that leaves the view from ``c`` may be in the components
    of ``c``'s hidden neighbours; a hidden move gives the components holding a hidden cell
    one move from a hidden cell of a possible component (with 4-neighbour moves: the
    possible components minus the lone cells whose moves all end in view, see
    `after_mover`); R's step from ``p`` to ``q`` maps the set to the components of ``q``
    that hold a cell of a possible component of ``p`` hidden from ``q``. A mover that
    starts hidden may be in any component.
    """

    mask_name = "components"

    def __init__(self, world: World, tables: CellTables, components: ComponentTables | None = None) -> None:
        super().__init__(world, tables, Refinement.COMPONENTS)
        if components is None:
            try:
                components = invisible_components(world, tables, MAX_MASK_BITS)
            except ValueError as err:
                raise UnsupportedError(str(err)) from None
        self.components = components
        self.n_bits = components.max_components
        self.n_info = 1 << self.n_bits
        # reach[p, a]: components of inv(p) one hidden move from component a; with 4-neighbour
        # moves that is {a} or, for a lone cell whose moves all end in view, nothing
        self.reach = _move_reach(world, lambda ps: components.labels[ps], self.n_bits)

    def initial_info(self, rcell):
        """Return every component of ``rcell``'s invisible area."""
        return (1 << int(self.components.n_components[rcell])) - 1

    def admits(self, info, rcell, cells):
        """Return whether the component of each (hidden) cell is possible."""
        lab = self.components.labels[np.asarray(rcell, dtype=np.int64), np.asarray(cells, dtype=np.int64)].astype(np.int64)
        return (lab >= 0) & (((np.asarray(info, dtype=np.int64) >> np.maximum(lab, 0)) & 1) == 1)

    def count(self, info, rcell):
        """Return the cells of the possible components."""
        info = np.asarray(info, dtype=np.int64)
        return self._sum_over_bits(info, self.components.sizes, np.broadcast_to(np.asarray(rcell, dtype=np.int64), info.shape))

    def after_robot(self, info, edge):
        """Return the components of the step's target that hold a cell of a possible component."""
        info = np.asarray(info, dtype=np.int64)
        return self._or_over_bits(info, self.components.transfer, np.broadcast_to(np.asarray(edge, dtype=np.int64), info.shape))

    def disappear(self, cells, rcell):
        """Return the components of the hidden cells one move from ``cells``."""
        cells = np.asarray(cells, dtype=np.int64)
        rcell = np.broadcast_to(np.asarray(rcell, dtype=np.int64), cells.shape)
        row, c2 = _moves(self.world, cells)
        lab = self.components.labels[rcell[row], c2].astype(np.int64)
        hidden = lab >= 0
        return _or_bits(row[hidden], lab[hidden], cells.size)


def make_history(world: World, tables: CellTables, refinement: Refinement, history_cap: int | None = None,
                 regions: tuple[Region, ...] | None = None) -> History:
    """Return the far-status bookkeeping of ``refinement``.

    ``history_cap`` (multi-step) defaults to the scenario's cap, else the diameter of the
    mover's world graph; ``regions`` (regions) defaults to the scenario's regions.
    """
    if refinement.memoryless:
        return History(world, tables, refinement)
    if refinement is Refinement.MULTI_STEP:
        cap = world.scenario.history_cap if history_cap is None else history_cap
        return MultiStepHistory(world, tables, cap)
    if refinement is Refinement.REGIONS:
        return RegionHistory(world, tables, regions)
    if refinement is Refinement.COMPONENTS:
        return ComponentHistory(world, tables)
    raise UnsupportedError(f"refinement {refinement!r} is unknown; known: {', '.join(r.value for r in Refinement)}")
