"""Sparse key tables of what a step reveals, shared by the PRISM-games exports.

docs/semantics.md sections 4 and 6 (a far mover appears by one move next to a visible cell)
and docs/export.md: both `symgame.export.game` (heading robots, 360 degrees) and
`symgame.export.game_steps` (every other robot) write the adversary's reveal choices from
pairs ``row * F + cell`` kept as sorted int64 keys.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from symgame.export.world import mover_vars
from symgame.world.history import FAR, VISIBLE


def sparse_keys(m: sp.csr_array, n: int) -> np.ndarray:
    """Return the sorted keys ``row * n + col`` of the stored non-zeros of ``m``."""
    coo = m.tocoo()
    keep = coo.data != 0
    return np.sort(coo.row[keep].astype(np.int64) * n + coo.col[keep])


def contains(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Return elementwise whether ``keys`` occur in ``sorted_keys`` (a binary search)."""
    if sorted_keys.size == 0:
        return np.zeros(np.shape(keys), dtype=bool)
    pos = np.minimum(np.searchsorted(sorted_keys, keys), sorted_keys.size - 1)
    return sorted_keys[pos] == keys


def rim_keys(visible: sp.csr_array, mover_moves: np.ndarray, visible_keys: np.ndarray) -> np.ndarray:
    """Return the sorted keys ``v * F + c``: ``c`` is hidden from view row ``v`` and has a free
    neighbour visible from it, so a far mover on ``c`` may appear in one move.

    ``visible`` is the (views x F) visibility matrix, ``mover_moves`` the (F, k) table of a
    mover's move targets (-1: none), ``visible_keys`` = ``sparse_keys(visible, F)``.
    """
    F = visible.shape[1]
    src, d = np.nonzero(mover_moves >= 0)
    adjacency = sp.csr_array((np.ones(src.size), (mover_moves[src, d], src)), shape=(F, F))  # [n, c]: n next to c
    keys = sparse_keys(visible @ adjacency, F)  # row v: cells next to a cell visible from v
    return keys[~contains(visible_keys, keys)]


def rows_per_cell(keys: np.ndarray, F: int) -> list[tuple[int, np.ndarray]]:
    """Group the keys ``row * F + c`` by cell: ``[(c, rows of c), ...]`` in increasing ``c``."""
    rows, cells = keys // F, keys % F
    order = np.lexsort((rows, cells))
    rows, cells = rows[order], cells[order]
    bounds = np.flatnonzero(np.r_[True, cells[1:] != cells[:-1], True]) if cells.size else np.array([0])
    return [(int(cells[s]), rows[s:e]) for s, e in zip(bounds[:-1], bounds[1:])]


def mover_turn(j: int, grid, rim_cells: dict[int, str], move_commands) -> list[str]:
    """Return the PRISM commands of mover ``j``'s own turn: it moves from its cell, or, when
    far, from a rim cell Player 2 picks (a far mover in a ``deep`` view stays far).

    ``move_commands(j, c)`` gives the ``(guard, distribution)`` pairs of a move from cell ``c``;
    ``rim_cells`` the formula name per rim cell.
    """
    k, (mx, my) = f"k{j}", mover_vars(j)
    out = ["  // its own turn: it moves from its cell; if far, from a cell p2 picks",
           f"  [move{j}] {k}={FAR} & deep -> true;"]
    for c in range(grid.n_free):
        cx, cy = grid.cell(c)
        guard = f"{k}!={FAR} & {mx}={cx} & {my}={cy}"
        if c in rim_cells:
            guard = f"({guard}) | ({k}={FAR} & {rim_cells[c]})"
        for rguard, dist in move_commands(j, c):
            out.append(f"  [move{j}] {guard if rguard == 'true' else f'({guard}) & {rguard}'} -> {dist};")
    return out


class StepReveals:
    """What each of R's steps reveals to a far mover's reveal choice, per (row, step).

    A mixin over the tables a subclass provides: ``F`` (free cells), ``n_rows`` (R's rows:
    cells or positions), ``enabled`` (bool ``(n_rows, steps)``), ``newly`` (per step the
    sorted keys ``row * F + c`` of the cells the step makes visible), ``n_hidden`` (per row),
    ``visible_keys`` (keys ``view * F + c``) and ``world``.
    """

    F: int
    n_rows: int
    enabled: np.ndarray
    newly: list[np.ndarray]
    n_hidden: np.ndarray
    visible_keys: np.ndarray

    @cached_property
    def n_new(self) -> np.ndarray:
        """Return the ``(rows, steps)`` number of cells that the step makes visible."""
        return np.stack([np.bincount(k // self.F, minlength=self.n_rows) for k in self.newly], axis=1)

    @cached_property
    def hides(self) -> np.ndarray:
        """Return the ``(rows, steps)`` "some hidden cell stays hidden after the step"."""
        return self.enabled & (self.n_hidden[:, None] > self.n_new)

    @cached_property
    def outcomes(self) -> np.ndarray:
        """Return the ``(rows, steps)`` number of outcomes of a far mover at the step: it
        appears on one of the ``n_new`` cells or, where ``hides``, stays hidden (0 where the
        step is disabled)."""
        return np.where(self.enabled, self.n_new + self.hides, 0)

    @cached_property
    def rim(self) -> np.ndarray:
        """Return `rim_keys` of the world's visibility and the mover's moves."""
        return rim_keys(self.world.visible, self.world.mover.moves, self.visible_keys)  # type: ignore[attr-defined]


class MoverUpdates:
    """A mover's PRISM updates in an smg text (docs/export.md), for a text class with
    ``grid``, ``wt`` (a `symgame.export.world.WorldText`) and ``see(c)`` (the formula "a
    mover on cell ``c`` is visible", or ``"true"`` / ``"false"``)."""

    def land(self, j: int, c: int) -> str:
        """Return mover ``j``'s update "lands on cell ``c``": visible there, or far."""
        k, (mx, my) = f"k{j}", mover_vars(j)
        cx, cy = self.grid.cell(c)  # type: ignore[attr-defined]
        s = self.see(c)  # type: ignore[attr-defined]
        if s == "true":
            return f"({k}'={VISIBLE})&({mx}'={cx})&({my}'={cy})"
        if s == "false":
            return f"({k}'={FAR})&({mx}'=0)&({my}'=0)"
        return f"({k}'=({s}?{VISIBLE}:{FAR}))&({mx}'=({s}?{cx}:0))&({my}'=({s}?{cy}:0))"

    def model_move_commands(self, j: int, c: int) -> list[tuple[str, str]]:
        """Return ``(R guard, distribution)`` of mover ``j``'s move from cell ``c``: one entry
        with guard ``"true"``, or one per R cell for a ``chase``/``avoid`` mover
        (docs/semantics.md section 10.1); probabilities are exact rationals."""
        return [(rguard, " + ".join(f"{p}:{self.land(j, n)}" for p, n in dist))
                for rguard, dist in self.wt.model_moves(j, c)]  # type: ignore[attr-defined]
