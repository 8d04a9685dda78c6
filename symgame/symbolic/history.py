"""The refinements' far-mover histories as BDD relations (docs/semantics.md section 7).

The explicit engine keeps a far mover's history as an integer code (`symgame.world.history`
defines the rules and their cell-level tables); here the same history is a handful of BDD
variables per mover (`symgame.symbolic.encoding.HistoryVars`) and each rule is a relation:

========================  ====================================================================
``allowed(j, p, c)``       Player 2 may put far mover ``j`` on hidden cell ``c`` with R at ``p``
``after_robot(j, p, q)``   ``H'`` after R's step ``p -> q`` (``p == q``: a turn keeps ``H``)
``after_mover(j, p)``      ``H'`` after the far mover's own move that keeps it hidden from ``p``
``disappear(j, c, p)``     ``H'`` of a mover that leaves the view by its own move from ``c``
``initial(j, p)``          ``H`` of a mover that starts hidden from ``p``
``zero(j)``                the canonical ``H = 0`` of a visible or known mover
========================  ====================================================================

Cells are pairs of variable references (``("rx", "ry")``, ``("cx0", "cy0")``, ...), so one
rule serves the game; R's argument is its *view* (`symgame.symbolic.relations.View`: its cell,
or with ``fov < 360`` its position ``("rx", "ry", "rh")``, docs/semantics.md section 10.3, with
the world's tables read by view row and R's steps by `World.view_steps`) (the moving mover's cell is Player 2's choice) and the lifted chain
(it is the concrete cell). The tables come from the world layer and are tuples over cells
and R cells (for components: the pairs (R cell, hidden cell) of every invisible area),
never over states. The relations:

* multi-step, ``H = (hm, l)``, ``hm = 0`` plain far: ``allowed = hm == 0 | dist(l, c) <= hm``;
  ``after_mover``: ``hm' = hm + 1`` (plain far at the cap); ``disappear``: ``(1, c)``;
* regions, bits ``h_b``: ``allowed = OR_b h_b & region_b(c)``;
  ``after_robot``: ``h'_b = h_b & keep_b(p, q)``;
  ``after_mover``: ``h'_b = OR_a h_a & reach_ab(p)`` (no ``h_b |``: a region stays possible
  only through a hidden move into it);
  ``disappear``: ``h'_b = exists c2 . adj(c, c2) & hidden(p, c2) & region_b(c2)``;
* components, bits ``h_b`` over the components of ``inv(p)``:
  ``allowed = OR_b h_b & label_b(p, c)``; ``after_robot``: ``h'_b = OR_a h_a & transfer_ab(p, q)``;
  ``after_mover``: ``h'_b = OR_a h_a & reach_ab(p)`` as for regions;
  ``disappear``: ``h'_b = exists c2 . adj(c, c2) & label_b(p, c2)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from symgame.model import Refinement, Region
from symgame.symbolic.encoding import Encoding, HistoryVars
from symgame.symbolic.relations import Cell, WorldRelations
from symgame.world import World
from symgame.world.cells import cell_tables
from symgame.world.history import ComponentHistory, History, MultiStepHistory, RegionHistory, make_history

def history_tables(world: World, refinement: Refinement, history_cap: int | None = None,
                   regions: tuple[Region, ...] | None = None) -> History | None:
    """Return the world layer's history tables of ``refinement`` (see `make_history`).

    ``None`` for ``none`` and ``one-step``, which keep no history (and so need no cell
    tables: they are quadratic in the free cells).
    """
    if refinement.memoryless:
        return None
    return make_history(world, cell_tables(world), refinement, history_cap, regions)


def history_vars(history: History | None) -> HistoryVars:
    """Return the variables that the far histories of ``history`` need (none without a history)."""
    if isinstance(history, MultiStepHistory):
        return HistoryVars(counter=history.cap, last_cell=True)
    if isinstance(history, (RegionHistory, ComponentHistory)):
        return HistoryVars(flags=history.n_bits)
    return HistoryVars()


class SymbolicHistory:
    """History relations of ``none`` and ``one-step``: no variables, everything allowed."""

    def __init__(self, world: World, enc: Encoding, rel: WorldRelations, history: History | None) -> None:
        self.world, self.enc, self.rel, self.history = world, enc, rel, history

    # -- shared helpers ----------------------------------------------------------

    def _cached(self, key: tuple, build) -> Any:
        # the relations' cache, under keys of their own
        return self.rel.cached(("history",) + key, build)

    def _cols(self, cell: Cell, idx: np.ndarray) -> dict[str, np.ndarray]:
        return self.rel.columns(cell, idx)

    def vars(self, j: int, nxt: bool = False) -> tuple[str, ...]:
        """Return mover ``j``'s history variables (their next copies if ``nxt``)."""
        names = self.enc.history_vars(j)
        return tuple(v + "'" for v in names) if nxt else names

    def zero(self, j: int, nxt: bool = False) -> Any:
        """Return the BDD of ``H = 0`` (``H' = 0`` if ``nxt``): the history of a non-far mover."""
        u = self.enc.true
        for v in self.vars(j, nxt):
            u = u & self.enc.eq(v, 0)
        return u

    def same(self, j: int) -> Any:
        """Return the BDD of ``H' = H``."""
        return self.enc.same(self.vars(j))

    # -- the rules (overridden per refinement) -------------------------------------

    def allowed(self, j: int, rcell: Cell, c: Cell) -> Any:
        """Return the BDD of (``H``, ``rcell``, ``c``): ``c`` is in the allowed set (hidden assumed)."""
        return self.enc.true

    def after_robot(self, j: int, p: Cell, q: Cell) -> Any:
        """Return the BDD of (``H``, ``p``, ``q``, ``H'``) for R's move from cell ``p`` to ``q``."""
        return self.same(j)

    def after_mover(self, j: int, rcell: Cell) -> Any:
        """Return the BDD of (``H``, ``rcell``, ``H'``) for a hidden move of a far mover."""
        return self.same(j)

    def disappear(self, j: int, src: Cell, rcell: Cell, tmp: Cell) -> Any:
        """Return the BDD of (``src``, ``rcell``, ``H'``): the mover leaves the view from ``src``.

        ``tmp`` is a free pair of cell variables (quantified inside).
        """
        return self.zero(j, nxt=True)

    def initial(self, j: int, rcell: int) -> Any:
        """Return the BDD of ``H`` of a mover that starts hidden from free cell ``rcell``."""
        return self.zero(j)

    def _bits_equal(self, j: int, values: list[Any]) -> Any:
        """Return ``AND_b h'_b <-> values[b]``."""
        u = self.enc.true
        for b, f in enumerate(values):
            u = u & self.enc.eq(f"h{j}_{b}'", 1).equiv(f)
        return u

    def _flag(self, j: int, b: int) -> Any:
        return self.enc.eq(f"h{j}_{b}", 1)

    def _view_cols(self, view: Cell, rows: np.ndarray) -> dict[str, np.ndarray]:
        return self.rel.view_columns(view, rows)

    def _forward_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(e, p, q)`` of R's steps that change its view (`World.view_steps`), view rows ``p -> q``.

        With ``fov 360`` the forward steps ``e = p * 4 + d`` between free cells.
        """
        src, dst = self.world.view_steps()
        e = np.flatnonzero(dst >= 0)
        return e, src[e], dst[e]

    def _mask_table(self, key: tuple, rows: np.ndarray, masks: np.ndarray, cols, n_bits: int) -> list[Any]:
        """Return per bit ``b`` the BDD of the rows whose ``masks`` have bit ``b`` (``cols(rows)`` columns)."""
        def build() -> list[Any]:
            out = []
            for b in range(n_bits):
                sel = rows[((masks >> b) & 1).astype(bool)]
                out.append(self.enc.relation(cols(sel)) if sel.size else self.enc.false)
            return out
        return self._cached(key, build)

    def _mask_after_mover(self, j: int, rcell: Cell) -> Any:
        """Return ``h'_b = OR_a h_a & reach_ab(rcell)`` for a bitmask history with a ``reach`` table.

        ``reach_ab(p)`` is bit ``b`` of ``history.reach[p, a]``: set ``b`` holds a hidden cell
        one move from a hidden cell of set ``a`` (`symgame.world.history._move_reach`). No
        ``h_b |`` term: a possible set stays possible only through a move into it.
        """
        def build() -> Any:
            K = self.history.n_bits
            views = np.arange(self.world.n_views)
            reach = [self._mask_table(("reach", self.history.mask_name, a, rcell), views, self.history.reach[:, a],
                                      lambda sel: self._view_cols(rcell, sel), K) for a in range(K)]
            values = []
            for b in range(K):
                f = self.enc.false
                for a in range(K):
                    f = f | (self._flag(j, a) & reach[a][b])
                values.append(f)
            return self._bits_equal(j, values)
        return self._cached(("after_mover", self.history.mask_name, j, rcell), build)


class MultiStepRelations(SymbolicHistory):
    """Multi-step history: counter ``hm`` (0 = plain far) and last known cell ``l``."""

    history: MultiStepHistory

    def _ball(self, j: int, c: Cell) -> Any:
        """Return the BDD of (``l``, ``hm``, ``c``) with ``1 <= hm < cap`` and ``dist(l, c) <= hm``."""
        def build() -> Any:
            h = self.history
            cap = h.cap
            ls, cs = np.nonzero(h.dist < cap)
            first = np.maximum(h.dist[ls, cs].astype(np.int64), 1)
            reps = np.maximum(cap - first, 0)
            l = np.repeat(ls, reps)
            cc = np.repeat(cs, reps)
            # m runs over first .. cap - 1 for each pair
            m = np.arange(reps.sum()) - np.repeat(np.cumsum(reps) - reps, reps) + np.repeat(first, reps)
            return self.enc.relation({**self._cols((f"lx{j}", f"ly{j}"), l), **self._cols(c, cc), f"hm{j}": m})
        return self._cached(("ball", j, c), build)

    def allowed(self, j, rcell, c):
        """Return ``hm == 0 | dist(l, c) <= hm``."""
        return self.enc.eq(f"hm{j}", 0) | self._ball(j, c)

    def after_mover(self, j, rcell):
        """Return ``(hm, l) -> (hm + 1, l)``, plain far (``(0, (0, 0))``) at the cap or when plain far."""
        def build() -> Any:
            cap = self.history.cap
            F = self.world.grid.n_free
            l = np.repeat(np.arange(F), cap - 1)
            m = np.tile(np.arange(1, cap), F)
            grow = m + 1 < cap
            origin = np.zeros(l.size + 1, dtype=np.int64)
            src_l = np.concatenate([[0], l])
            src_m = np.concatenate([[0], m])
            dst_m = np.concatenate([[0], np.where(grow, m + 1, 0)])
            dst_l = np.concatenate([[0], np.where(grow, l, 0)])
            xy = self.world.grid.free_cells
            lx, ly = f"lx{j}", f"ly{j}"
            # plain far keeps the canonical cell (0, 0), which need not be a free cell
            cols = {f"hm{j}": src_m, f"hm{j}'": dst_m,
                    lx: np.where(src_m > 0, xy[src_l, 0], origin), ly: np.where(src_m > 0, xy[src_l, 1], origin),
                    lx + "'": np.where(dst_m > 0, xy[dst_l, 0], origin),
                    ly + "'": np.where(dst_m > 0, xy[dst_l, 1], origin)}
            return self.enc.relation(cols)
        return self._cached(("after_mover", j), build)

    def disappear(self, j, src, rcell, tmp):
        """Return ``(hm', l') = (1, src)``, or plain far when the cap is 1."""
        if self.history.cap <= 1:
            return self.zero(j, nxt=True)
        return self.enc.eq(f"hm{j}'", 1) & self.rel.same_cell((f"lx{j}'", f"ly{j}'"), src)


class RegionRelations(SymbolicHistory):
    """Region history: one bit per region (the last one the implicit rest region)."""

    history: RegionHistory

    def _region(self, b: int, c: Cell) -> Any:
        """Return the BDD of the cells ``c`` of region ``b``."""
        return self._cached(("region", b, c), lambda: self.enc.relation(
            self._cols(c, np.flatnonzero(self.history.region_of == b))))

    def allowed(self, j, rcell, c):
        """Return ``OR_b h_b & region_b(c)``."""
        u = self.enc.false
        for b in range(self.history.n_bits):
            u = u | (self._flag(j, b) & self._region(b, c))
        return u

    def after_robot(self, j, p, q):
        """Return ``h'_b = h_b & keep_b(p, q)`` on forward steps, ``H' = H`` on turns."""
        e, ps, qs = self._forward_edges()
        keep = self._mask_table(("keep", p, q), np.arange(e.size), self.history.keep[e],
                                lambda sel: {**self._view_cols(p, ps[sel]), **self._view_cols(q, qs[sel])},
                                self.history.n_bits)
        turn = self.rel.same_view(p, q)
        step = self._bits_equal(j, [self._flag(j, b) & keep[b] for b in range(self.history.n_bits)])
        return (turn & self.same(j)) | (~turn & step)

    def after_mover(self, j, rcell):
        """Return ``h'_b = OR_a h_a & reach_ab(rcell)`` (`_mask_after_mover`)."""
        return self._mask_after_mover(j, rcell)

    def disappear(self, j, src, rcell, tmp):
        """Return ``h'_b = exists c2 . adj(src, c2) & hidden(rcell, c2) & region_b(c2)``."""
        def build() -> Any:
            move = self.rel.adjacent(src, tmp) & self.rel.hidden(rcell, tmp)
            return self._bits_equal(j, [self.enc.exist(tmp, move & self._region(b, tmp))
                                        for b in range(self.history.n_bits)])
        return self._cached(("disappear", j, src, rcell, tmp), build)

    def initial(self, j, rcell):
        """Return every region with a cell hidden from ``rcell``."""
        u = self.enc.true
        for b in range(self.history.n_bits):
            u = u & self.enc.eq(f"h{j}_{b}", int(self.history.hidden_count[rcell, b] > 0))
        return u


class ComponentRelations(SymbolicHistory):
    """Component history: one bit per component of R's current invisible area."""

    history: ComponentHistory

    def _label(self, b: int, rcell: Cell, c: Cell) -> Any:
        """Return the BDD of (``rcell``, ``c``): ``c`` is in component ``b`` of ``inv(rcell)``."""
        def build() -> Any:
            ps, cs = np.nonzero(self.history.components.labels == b)
            return self.enc.relation({**self._view_cols(rcell, ps), **self._cols(c, cs)})
        return self._cached(("label", b, rcell, c), build)

    def allowed(self, j, rcell, c):
        """Return ``OR_b h_b & label_b(rcell, c)``."""
        u = self.enc.false
        for b in range(self.history.n_bits):
            u = u | (self._flag(j, b) & self._label(b, rcell, c))
        return u

    def after_robot(self, j, p, q):
        """Return ``h'_b = OR_a h_a & transfer_ab(p, q)`` on forward steps, ``H' = H`` on turns."""
        def build() -> Any:
            K = self.history.n_bits
            e, ps, qs = self._forward_edges()
            rows = np.arange(e.size)
            transfer = [self._mask_table(("transfer", a, p, q), rows, self.history.components.transfer[e, a],
                                         lambda sel: {**self._view_cols(p, ps[sel]), **self._view_cols(q, qs[sel])}, K)
                        for a in range(K)]
            values = []
            for b in range(K):
                f = self.enc.false
                for a in range(K):
                    f = f | (self._flag(j, a) & transfer[a][b])
                values.append(f)
            turn = self.rel.same_view(p, q)
            return (turn & self.same(j)) | (~turn & self._bits_equal(j, values))
        return self._cached(("after_robot", j, p, q), build)

    def after_mover(self, j, rcell):
        """Return ``h'_b = OR_a h_a & reach_ab(rcell)`` (`_mask_after_mover`)."""
        return self._mask_after_mover(j, rcell)

    def disappear(self, j, src, rcell, tmp):
        """Return ``h'_b = exists c2 . adj(src, c2) & label_b(rcell, c2)``."""
        def build() -> Any:
            move = self.rel.adjacent(src, tmp)
            return self._bits_equal(j, [self.enc.exist(tmp, move & self._label(b, rcell, tmp))
                                        for b in range(self.history.n_bits)])
        return self._cached(("disappear", j, src, rcell, tmp), build)

    def initial(self, j, rcell):
        """Return every component of ``rcell``'s invisible area."""
        u = self.enc.true
        n = int(self.history.components.n_components[rcell])
        for b in range(self.history.n_bits):
            u = u & self.enc.eq(f"h{j}_{b}", int(b < n))
        return u


def symbolic_history(world: World, enc: Encoding, rel: WorldRelations, history: History | None) -> SymbolicHistory:
    """Return the relations of ``history`` over ``enc`` (which must declare `history_vars`)."""
    if enc.history != history_vars(history):
        raise ValueError(f"the encoding declares {enc.history}, the history needs {history_vars(history)}")
    if isinstance(history, MultiStepHistory):
        return MultiStepRelations(world, enc, rel, history)
    if isinstance(history, RegionHistory):
        return RegionRelations(world, enc, rel, history)
    if isinstance(history, ComponentHistory):
        return ComponentRelations(world, enc, rel, history)
    return SymbolicHistory(world, enc, rel, history)
