"""The visibility relation between R's view row (its cell, or its pose) and a VC's cell.

Implements docs/semantics.md sections 4 and 10.3: a VC at cell ``c`` is visible from R at
cell ``p`` iff ``c`` is a camera cell, or ``d = c - p`` lies in the view shape of range ``r``
(``square``: ``max(|dx|, |dy|) <= r``, the default; ``diamond``: ``|dx| + |dy| <= r``;
``disc``: ``dx**2 + dy**2 <= r**2``), no static obstacle's OPEN unit square meets the
CLOSED segment between the centres of ``p`` and ``c`` (touching a corner does not block),
and ``d`` lies in the field of view around R's heading ``h`` (with ``f = d . h`` and
``l = |d x h|``: 90 degrees ``f >= l``, 180 ``f >= 0``, 270 ``f >= -l``, 360 everything;
``d = 0`` always). Everything is exact integer arithmetic.

The relation's rows are *view rows* (`view_rows`): with ``fov 360`` the heading plays no
part and a row is R's free-cell index (position ``// 4``), as in section 4; with a smaller
field of view a row is R's position ``cell * 4 + heading`` itself.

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

from symgame.model import Cell, Heading, Scenario, ViewShape
from symgame.world.grid import GridIndex, WorldError


def in_field_of_view(fov: int, dx: int, dy: int, heading: Heading) -> bool:
    """Return whether offset ``(dx, dy)`` lies in the field of view ``fov`` around ``heading``.

    docs/semantics.md section 10.3: ``f = d . h``, ``l = |d x h|``; 90: ``f >= l``,
    180: ``f >= 0``, 270: ``f >= -l``, 360: always. The offset ``(0, 0)`` (R's own cell)
    is always in view.
    """
    if fov == 360 or (dx == 0 and dy == 0):
        return True
    hx, hy = heading.delta
    f = dx * hx + dy * hy
    lateral = abs(dx * hy - dy * hx)
    if fov == 90:
        return f >= lateral
    if fov == 180:
        return f >= 0
    if fov == 270:
        return f >= -lateral
    raise WorldError(f"field of view {fov!r} is not one of 90, 180, 270, 360 degrees")


def view_rows(scenario: Scenario, robot_cell: np.ndarray) -> np.ndarray:
    """Return the ``(n_positions,)`` view row of each R position, given R's cell per position.

    R's cell with ``fov 360``, where visibility does not depend on the heading, so every
    table keyed by view row is the table keyed by R's cell of section 4; the position
    ``p = cell * 4 + heading`` itself (R's pose) with a smaller field of view
    (docs/semantics.md section 10.3).
    """
    robot_cell = np.asarray(robot_cell, dtype=np.int64)
    if scenario.fov == 360:
        return robot_cell.copy()
    return np.arange(robot_cell.size, dtype=np.int64)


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


def is_visible(scenario: Scenario, p: Cell, c: Cell, heading: Heading | None = None) -> bool:
    """Return whether a VC at cell c is visible from R at cell p (docs/semantics.md sections 4, 10.3).

    ``heading`` is R's heading; it is needed exactly when the scenario's field of view is
    below 360 degrees.
    """
    for cell in (p, c):
        if not scenario.is_free(cell):
            raise WorldError(f"cell {cell!r} is not a free cell of the grid")
    if c in scenario.cameras:
        return True
    dx, dy = c[0] - p[0], c[1] - p[1]
    if scenario.fov != 360:
        if heading is None:
            raise WorldError(f"field of view {scenario.fov}: visibility depends on R's heading; pass it")
        if not in_field_of_view(scenario.fov, dx, dy, Heading(heading)):
            return False
    in_range = scenario.view_shape.contains(dx, dy, scenario.view_range)
    return in_range and line_of_sight(scenario, p, c)


def visibility(scenario: Scenario, grid: GridIndex) -> sp.csr_array:
    """Return the bool ``(V, F)`` relation ``[view row, VC's cell index]`` is visible.

    ``V = F`` rows indexed by R's cell with ``fov 360``, ``V = 4F`` rows indexed by R's
    position ``cell * 4 + heading`` otherwise (see `view_rows`). Vectorised over cells: for
    each offset ``d`` of the ``(2r+1)**2`` view window that lies in the view shape, the
    free-cell mask is shifted by ``d`` and by each blocking offset of ``d`` (slices of an
    array padded with ``r`` blocked cells), so a pair is kept iff both ends and every
    blocking cell are free; with a field of view the offset is kept per heading. Camera
    columns are visible from every row.
    """
    r_view = int(scenario.view_range)
    if r_view < 0:
        raise WorldError(f"view range {r_view} is negative; allowed: r >= 0")
    h, w = grid.height, grid.width
    # No two cells are further apart than max(w, h) - 1 (Chebyshev): a larger window sees the
    # same pairs, and clamping keeps the view window (and the padding) within the grid. Every
    # view shape of range r lies in the square of range r; the shape test uses the true r.
    r = min(r_view, max(w, h) - 1)
    shape = scenario.view_shape
    fov = int(scenario.fov)
    headings = (None,) if fov == 360 else tuple(Heading)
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
            if shape is not ViewShape.SQUARE and not shape.contains(dx, dy, r_view):
                continue
            ok = source_free & shifted(free_pad, dx, dy)
            for qx, qy in blocking_offsets(dx, dy):
                ok &= shifted(free_pad, qx, qy)
            for heading in headings:
                if heading is None:
                    rows.append(index_of[ok])
                elif in_field_of_view(fov, dx, dy, heading):
                    rows.append(index_of[ok] * 4 + int(heading))
                else:
                    continue
                cols.append(shifted(index_pad, dx, dy)[ok])

    n_free = grid.n_free
    n_rows = n_free if fov == 360 else 4 * n_free
    cameras = np.array([grid.index(c) for c in sorted(scenario.cameras)], dtype=np.int64)
    if cameras.size:
        rows.append(np.repeat(np.arange(n_rows, dtype=np.int64), cameras.size))
        cols.append(np.tile(cameras, n_rows))

    row = np.concatenate(rows)
    col = np.concatenate(cols)
    # Summing duplicates (a camera inside the window) and then casting to bool merges them.
    counts = sp.csr_array(
        (np.ones(row.shape[0], dtype=np.int32), (row, col)), shape=(n_rows, n_free)
    )
    counts.sum_duplicates()
    visible = counts.astype(bool)
    visible.sort_indices()
    return visible
