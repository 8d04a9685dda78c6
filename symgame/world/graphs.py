"""World graphs of the robot R and of the moving obstacles (VCs).

Implements docs/semantics.md section 2 (the paper's Definition "World Graph"): R's positions are
(cell, heading) pairs with the movements ``fwd``, ``left`` and ``right``; a VC's positions
are the free cells and it moves to a uniformly chosen free 4-neighbour (staying put with
probability 1 only when it has none).

These graphs are the world tables: R's move table (`RobotGraph.succ`, `RobotGraph.ahead`)
and the VCs' move distribution (`MoverGraph.moves`, the flat `move_src/move_dst/move_prob`
and `MoverGraph.steps`) are computed here once; the engines, the history rules, the
exporters, the simulator and the controller checks read them, and nothing else derives a
movement rule from the grid's neighbours. A new movement model of the VCs changes
`mover_graph` (and the language that names it), nothing else.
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

    @property
    def ahead(self) -> np.ndarray:
        """Return the ``(4F,)`` cell a ``fwd`` from position ``p`` reaches (-1: ``fwd`` disabled).

        Indexed like positions (``cell * 4 + heading``), so ``ahead.reshape(F, 4)[c, h]`` is
        the cell ahead of R at ``c`` facing ``h``; every user of R's forward steps reads this
        table instead of the grid's neighbours.
        """
        fwd = self.succ[:, FWD]
        return np.where(fwd >= 0, fwd // 4, -1)

    def forward_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(e, p, q)``: R's enabled forward steps ``e = p * 4 + h`` from cell ``p`` to ``q``."""
        ahead = self.ahead
        e = np.flatnonzero(ahead >= 0)
        return e, e // 4, ahead[e]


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
    moves: np.ndarray
    """``(F, 4)`` int64: the cells a VC at cell ``c`` may move to (-1 padding); a VC whose
    row is empty stays put (``stuck``)."""
    move_src: np.ndarray
    """Flat move table, one entry per move with positive probability: ``move_src[k] ->
    move_dst[k]`` with ``move_prob[k]``; the moves of ``moves`` row by row, then the stay of
    every stuck cell (the entry order every engine has always used)."""
    move_dst: np.ndarray
    move_prob: np.ndarray

    @property
    def stuck(self) -> np.ndarray:
        """Return the bool ``(F,)``: the cells without a free move (the VC stays put there)."""
        return self.degree == 0

    @property
    def stay_prob(self) -> np.ndarray:
        """Return the ``(F,)`` probability of each single move from cell ``c`` (1 when stuck)."""
        return 1.0 / np.maximum(self.degree, 1)

    def steps(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(row, new_cell, prob)``: every move of a VC from each entry of ``cells``.

        The moves of the rows in row order, then the stays of the stuck rows (so the sparse
        matrices built from it keep their entry order, and sums their rounding).
        """
        cells = np.asarray(cells, dtype=np.int64)
        nbr = self.moves[cells]  # (N, 4)
        deg = self.degree[cells]
        rows, dirs = np.nonzero(nbr >= 0)
        new = nbr[rows, dirs]
        prob = 1.0 / deg[rows]
        stuck = np.flatnonzero(deg == 0)
        if stuck.size:
            rows = np.concatenate([rows, stuck])
            new = np.concatenate([new, cells[stuck]])
            prob = np.concatenate([prob, np.ones(stuck.size)])
        return rows.astype(np.int64), new.astype(np.int64), prob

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
    moves = nb.astype(np.int64, copy=True)
    return MoverGraph(transition, degree, initial, moves, rows.astype(np.int64), cols.astype(np.int64), probs)
