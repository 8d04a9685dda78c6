"""World graphs of the robot R and of the moving obstacles (VCs).

Implements docs/semantics.md section 2 (the paper's Definition "World Graph"): R's positions are
(cell, heading) pairs with the movements ``fwd``, ``left`` and ``right``; a VC's positions
are the free cells and it moves to a uniformly chosen free 4-neighbour (staying put with
probability 1 only when it has none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from symgame.model import Scenario
from symgame.world.grid import GridIndex

MOVEMENTS: tuple[str, ...] = ("fwd", "left", "right")
"""R's movements; the position in this tuple is the movement index used in arrays."""

FWD, LEFT, RIGHT = 0, 1, 2


@dataclass(frozen=True, eq=False)
class RobotGraph:
    """R's world graph: positions ``p = cell_index * 4 + heading`` and their successors.

    ``succ[p, m]`` is the position reached by movement ``m`` (see `MOVEMENTS`), or -1 when
    ``fwd`` is disabled (the cell ahead is off the grid or an obstacle). ``left`` turns
    N -> W -> S -> E -> N (heading - 1 mod 4), ``right`` the other way (heading + 1 mod 4).
    """

    n_positions: int
    succ: np.ndarray
    cell: np.ndarray
    heading: np.ndarray
    goal: np.ndarray
    initial: int


def robot_graph(scenario: Scenario, grid: GridIndex) -> RobotGraph:
    """Return R's world graph on ``grid`` with ``scenario``'s goal cells and start."""
    n_free = grid.n_free
    n_positions = 4 * n_free
    positions = np.arange(n_positions, dtype=np.int64)
    cell = positions // 4
    heading = positions % 4

    succ = np.empty((n_positions, 3), dtype=np.int64)
    ahead = grid.neighbours[cell, heading]
    succ[:, FWD] = np.where(ahead >= 0, ahead * 4 + heading, -1)
    succ[:, LEFT] = cell * 4 + (heading - 1) % 4
    succ[:, RIGHT] = cell * 4 + (heading + 1) % 4

    goal_cell = np.zeros(n_free, dtype=bool)
    goal_cell[[grid.index(g) for g in scenario.robot.goals]] = True
    initial = grid.index(scenario.robot.start) * 4 + int(scenario.robot.heading)
    return RobotGraph(n_positions, succ, cell, heading, goal_cell[cell], initial)


@dataclass(frozen=True, eq=False)
class MoverGraph:
    """A VC's world graph as a row-stochastic ``(F, F)`` transition matrix over free cells.

    ``degree[i]`` is the number of free 4-neighbours of cell ``i``; ``initial[k]`` is the
    start cell index of the ``k``-th mover of the scenario.
    """

    transition: sp.csr_array
    degree: np.ndarray
    initial: tuple[int, ...]

    def adjacency(self) -> sp.csr_array:
        """Return the bool ``(F, F)`` adjacency of free 4-neighbours (no self-loops)."""
        coo = self.transition.tocoo()
        keep = coo.row != coo.col
        n = self.transition.shape[0]
        data = np.ones(int(keep.sum()), dtype=bool)
        return sp.csr_array((data, (coo.row[keep], coo.col[keep])), shape=(n, n))

    def distances(self) -> np.ndarray:
        """Return the ``(F, F)`` int64 graph distances between free cells (-1: unreachable).

        Dense: memory grows as ``F**2``, meant for the grids the multi-step refinement
        handles. Computed once (breadth-first, `scipy.sparse.csgraph`) and cached read-only.
        """
        cached = self.__dict__.get("_distances")
        if cached is not None:
            return cached
        dist = csgraph.shortest_path(self.adjacency(), directed=False, unweighted=True)
        out = np.where(np.isfinite(dist), dist, -1).astype(np.int64)
        out.setflags(write=False)
        object.__setattr__(self, "_distances", out)
        return out

    def diameter(self) -> int:
        """Return the largest finite graph distance between two free cells."""
        return int(self.distances().max(initial=0))


def mover_graph(scenario: Scenario, grid: GridIndex) -> MoverGraph:
    """Return the VCs' world graph on ``grid`` and the movers' start cells."""
    n_free = grid.n_free
    nb = grid.neighbours
    has = nb >= 0
    degree = has.sum(axis=1).astype(np.int64)

    rows = np.repeat(np.arange(n_free, dtype=np.int64), 4)[has.ravel()]
    cols = nb[has]
    probs = 1.0 / degree[rows]
    # A VC with no free neighbour stays put (docs/semantics.md section 2).
    isolated = np.flatnonzero(degree == 0)
    rows = np.concatenate([rows, isolated])
    cols = np.concatenate([cols, isolated])
    probs = np.concatenate([probs, np.ones(isolated.shape[0])])
    transition = sp.csr_array((probs, (rows, cols)), shape=(n_free, n_free), dtype=np.float64)
    transition.sort_indices()
    initial = tuple(grid.index(m.start) for m in scenario.movers)
    return MoverGraph(transition, degree, initial)
