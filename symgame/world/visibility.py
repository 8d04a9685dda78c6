"""The visibility relation between R's cell and a VC's cell.

Implements docs/semantics.md section 4: a VC at cell ``c`` is visible from R at cell ``p`` iff
``max(|c.x - p.x|, |c.y - p.y|) <= r`` and no static obstacle's OPEN unit square meets the
CLOSED segment between the centres of ``p`` and ``c`` (touching a corner does not block), or
``c`` is a camera cell. Everything is exact integer arithmetic; heading plays no part.

Geometry (cell centres at integer points, cell ``q`` owns the open square
``(q.x - 1/2, q.x + 1/2) x (q.y - 1/2, q.y + 1/2)``). For the segment from ``(0, 0)`` to
``d = (dx, dy)`` let ``f(z) = dx * z.y - dy * z.x`` (twice the signed area, zero on the line).
On the four corners of cell ``q``'s square ``f`` takes the values
``f(q) +- dx/2 +- dy/2``, so the LINE meets the open square (corners strictly on both
sides) iff ``|2 f(q)| < |dx| + |dy|``; equality is exactly the corner-touching case. For a
cell ``q`` inside the bounding box of the segment's two end cells, other than the two end
cells, the part of the line inside the open square lies strictly between the end points
(along the line ``x`` grows with ``t`` when ``dx != 0``, ``y`` when ``dy != 0``, and the
square is at least half a cell away from each end's centre along one such axis), so the
test also decides the SEGMENT. Cells outside the box are at least half a cell away from the
segment along ``x`` or ``y``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from symgame.model import Cell, Scenario
from symgame.world.grid import GridIndex, WorldError


@lru_cache(maxsize=4096)
def blocking_offsets(dx: int, dy: int) -> tuple[tuple[int, int], ...]:
    """Return the cells whose open square meets the closed segment from (0, 0) to (dx, dy).

    The two end cells are excluded. Offsets are relative to the start cell and sorted.
    """
    dx, dy = int(dx), int(dy)
    span = abs(dx) + abs(dy)
    out: list[tuple[int, int]] = []
    for qx in range(min(0, dx), max(0, dx) + 1):
        for qy in range(min(0, dy), max(0, dy) + 1):
            if (qx, qy) in ((0, 0), (dx, dy)):
                continue
            # |2 f(q)| < |dx| + |dy|: the line passes strictly through q's open square.
            if abs(2 * (dx * qy - dy * qx)) < span:
                out.append((qx, qy))
    return tuple(out)


def line_of_sight(scenario: Scenario, p: Cell, c: Cell) -> bool:
    """Return whether no static obstacle blocks the segment between the centres of p and c.

    Only the cells strictly between the two ends are examined (the ends are R's and the
    VC's cells, free by construction). The view range is not checked here.
    """
    px, py = p
    dx, dy = c[0] - px, c[1] - py
    return all((px + qx, py + qy) not in scenario.obstacles for qx, qy in blocking_offsets(dx, dy))


def is_visible(scenario: Scenario, p: Cell, c: Cell) -> bool:
    """Return whether a VC at cell c is visible from R at cell p (docs/semantics.md section 4)."""
    for cell in (p, c):
        if not scenario.is_free(cell):
            raise WorldError(f"cell {cell!r} is not a free cell of the grid")
    if c in scenario.cameras:
        return True
    in_range = max(abs(c[0] - p[0]), abs(c[1] - p[1])) <= scenario.view_range
    return in_range and line_of_sight(scenario, p, c)


def visibility(scenario: Scenario, grid: GridIndex) -> sp.csr_array:
    """Return the bool ``(F, F)`` relation ``[R's cell index, VC's cell index]`` is visible.

    Vectorised over cells: for each offset ``d`` of the ``(2r+1)**2`` view window, the
    free-cell mask is shifted by ``d`` and by each blocking offset of ``d`` (slices of an
    array padded with ``r`` blocked cells), so a pair is kept iff both ends and every
    blocking cell are free. Camera columns are visible from every free cell.
    """
    r = int(scenario.view_range)
    if r < 0:
        raise WorldError(f"view range {r} is negative; allowed: r >= 0")
    h, w = grid.height, grid.width
    # No two cells are further apart than max(w, h) - 1 (Chebyshev): a larger range sees the
    # same pairs, and clamping keeps the view window (and the padding) within the grid.
    r = min(r, max(w, h) - 1)
    index_of = grid.index_of
    # Off-grid cells count as blocked; they can only lie beyond an off-grid target anyway.
    free_pad = np.pad(index_of >= 0, r, constant_values=False)
    index_pad = np.pad(index_of, r, constant_values=-1)

    def shifted(a: np.ndarray, ox: int, oy: int) -> np.ndarray:
        # a[y + oy, x + ox] for every on-grid (x, y): a view, no copy.
        return a[r + oy : r + oy + h, r + ox : r + ox + w]

    source_free = index_of >= 0
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            ok = source_free & shifted(free_pad, dx, dy)
            for qx, qy in blocking_offsets(dx, dy):
                ok &= shifted(free_pad, qx, qy)
            rows.append(index_of[ok])
            cols.append(shifted(index_pad, dx, dy)[ok])

    n_free = grid.n_free
    cameras = np.array([grid.index(c) for c in sorted(scenario.cameras)], dtype=np.int64)
    if cameras.size:
        rows.append(np.repeat(np.arange(n_free, dtype=np.int64), cameras.size))
        cols.append(np.tile(cameras, n_free))

    row = np.concatenate(rows)
    col = np.concatenate(cols)
    # Summing duplicates (a camera inside the window) and then casting to bool merges them.
    counts = sp.csr_array(
        (np.ones(row.shape[0], dtype=np.int32), (row, col)), shape=(n_free, n_free)
    )
    counts.sum_duplicates()
    visible = counts.astype(bool)
    visible.sort_indices()
    return visible
