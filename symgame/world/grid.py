"""Grid indexing: number the free cells of a scenario and find their 4-neighbours.

Implements the world of docs/semantics.md section 1. Free cells are numbered in row-major order
(by ``y``, then ``x``); every array of the world layer is indexed by these numbers. Arrays
over the whole grid are indexed ``[y, x]`` (row, then column), like an image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symgame.model import Cell, Heading, Scenario


class WorldError(Exception):
    """A cell or scenario that the world layer cannot index (obstacle, off grid, bad size)."""


# (dx, dy) of one step per heading, in Heading order N, E, S, W.
HEADING_DELTAS: np.ndarray = np.array([Heading(h).delta for h in range(4)], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class GridIndex:
    """The free cells of a grid, their numbering and their free 4-neighbours.

    ``free_cells[i]`` is the ``(x, y)`` of free cell ``i`` (row-major order);
    ``index_of[y, x]`` is the number of cell ``(x, y)``, or -1 for an obstacle;
    ``neighbours[i, h]`` is the free cell one step from cell ``i`` along heading ``h``
    (N, E, S, W), or -1 when that step leaves the grid or hits an obstacle.
    """

    width: int
    height: int
    free_cells: np.ndarray
    index_of: np.ndarray
    neighbours: np.ndarray

    @property
    def n_free(self) -> int:
        """Return the number of free cells."""
        return int(self.free_cells.shape[0])

    @property
    def obstacle_mask(self) -> np.ndarray:
        """Return a bool ``(height, width)`` array, true on static obstacles."""
        return self.index_of < 0

    def index(self, cell: Cell) -> int:
        """Return the number of free cell ``cell``; raise `WorldError` otherwise."""
        x, y = cell
        if not (0 <= x < self.width and 0 <= y < self.height):
            raise WorldError(
                f"cell {cell!r} is off the grid; allowed: 0 <= x < {self.width}, "
                f"0 <= y < {self.height}"
            )
        i = int(self.index_of[y, x])
        if i < 0:
            raise WorldError(f"cell {cell!r} is a static obstacle, not a free cell")
        return i

    def cell(self, i: int) -> Cell:
        """Return the ``(x, y)`` of free cell number ``i``; raise `WorldError` if out of range."""
        if not 0 <= i < self.n_free:
            raise WorldError(f"free-cell index {i} out of range; allowed: 0 .. {self.n_free - 1}")
        x, y = self.free_cells[i]
        return (int(x), int(y))


def grid_index(scenario: Scenario) -> GridIndex:
    """Return the free-cell numbering and 4-neighbour table of ``scenario``'s grid."""
    width, height = scenario.width, scenario.height
    if width < 1 or height < 1:
        raise WorldError(f"grid size {width}x{height} is empty; width and height must be >= 1")
    obstacle = np.zeros((height, width), dtype=bool)
    for x, y in scenario.obstacles:
        if not (0 <= x < width and 0 <= y < height):
            raise WorldError(f"obstacle {(x, y)!r} is off the {width}x{height} grid")
        obstacle[y, x] = True

    free = ~obstacle
    index_of = np.full((height, width), -1, dtype=np.int64)
    # Row-major numbering: np.nonzero on a [y, x] array yields y-major, then x order.
    ys, xs = np.nonzero(free)
    index_of[ys, xs] = np.arange(ys.shape[0], dtype=np.int64)
    free_cells = np.stack([xs, ys], axis=1).astype(np.int64).reshape(-1, 2)

    # Pad with -1 (off grid) so every step can be looked up by shifting.
    padded = np.pad(index_of, 1, constant_values=-1)
    neighbours = np.empty((free_cells.shape[0], 4), dtype=np.int64)
    for h, (dx, dy) in enumerate(HEADING_DELTAS):
        neighbours[:, h] = padded[ys + 1 + dy, xs + 1 + dx]
    return GridIndex(width, height, free_cells, index_of, neighbours)
