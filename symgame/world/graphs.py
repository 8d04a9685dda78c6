"""World graphs of the robot R and of the moving obstacles (VCs).

Implements docs/semantics.md section 2 (the paper's Definition "World Graph") and section 10.2
(robot movement and slip): R's positions are (cell, heading) pairs with the movements
``fwd``, ``left`` and ``right``, or, for a compass robot, cells with the actions ``N``,
``E``, ``S``, ``W`` (see `RobotGraph` for the table's contract); a VC's positions are the
free cells and it moves to a uniformly chosen free 4-neighbour (staying put with
probability 1 only when it has none).

These graphs are the world tables: R's move table (`RobotGraph.actions`, `succ`, `fail`, `moving`, `slip`, `edge`, `ahead`)
and the VCs' move distribution (`MoverGraph.moves`, the flat `move_src/move_dst/move_prob`
and `MoverGraph.steps`) are computed here once; the engines, the history rules, the
exporters, the simulator and the controller checks read them, and nothing else derives a
movement rule from the grid's neighbours.

Mover movement models (docs/semantics.md section 10.1) give each mover its own `MoveTable`
(`move_tables`): the uniform model's table delegates to the `MoverGraph` arrays (so the
default worlds keep today's arrays bit for bit), movers with equal models share one
table, and only ``chase``/``avoid`` movers get a table keyed by (R cell, mover cell).
Probabilities are exact: every entry is ``num / den`` with integers, and ``prob`` is that
fraction rounded to a float.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from symgame.errors import UnsupportedError
from symgame.model import Mover, MoverRule, Movement, Scenario
from symgame.world.grid import GridIndex

HEADING_ACTIONS: tuple[str, ...] = ("fwd", "left", "right")
"""The actions of a robot that ``moves heading`` (the default, docs/semantics.md section 2)."""

COMPASS_ACTIONS: tuple[str, ...] = ("N", "E", "S", "W")
"""The actions of a robot that ``moves compass`` (section 10.2); action ``a`` steps along heading ``a``."""

MOVEMENTS: tuple[str, ...] = HEADING_ACTIONS
"""The heading robot's actions (kept for old callers); engines read `RobotGraph.actions`."""

FWD, LEFT, RIGHT = 0, 1, 2
"""Action indices of a heading robot."""

HEADING_NAMES: tuple[str, ...] = ("N", "E", "S", "W")
NO_HEADING = "-"
"""How observations, strategy files and controllers spell the heading of a robot without one."""


@dataclass(frozen=True, eq=False)
class RobotGraph:
    """R's world graph: positions, actions, and what each action does (docs/semantics.md 2, 10.2).

    The table every engine, exporter, simulator and controller reads (nothing else derives
    R's moves from the grid):

    - ``actions``: the action names; an action's index in this tuple is its label in every
      array (choice labels, strategies, controllers, the PRISM ``act`` variable).
    - ``succ[p, a]``: the position reached when action ``a`` *succeeds* from position ``p``
      (-1: ``a`` is disabled at ``p``).
    - ``fail[p, a]``: the position R is in when the moving action ``a`` slips (-1 where
      ``succ`` is -1; equal to ``succ`` for an action that does not move). It is ``p``
      except for a compass robot with a heading, which takes the chosen direction as its
      heading in both outcomes.
    - ``moving[a]``: whether ``a`` takes R to another cell (``fwd`` and compass moves; not the
      turns). Only moving actions slip.
    - ``slip`` (float) / ``slip_exact`` (`fractions.Fraction`): the probability that a
      moving action leaves R's cell unchanged. So action ``a`` from ``p`` leads to
      ``succ[p, a]`` with probability ``1 - slip`` and to ``fail[p, a]`` with ``slip``
      when ``moving[a]``, else to ``succ[p, a]`` with probability 1; `outcomes` lists these.
    - ``cell[p]``: R's free-cell index at ``p``; ``heading[p]``: its heading (0..3 = N, E, S,
      W), -1 when the state has no heading (a compass robot without field of view).
    - ``edge[p, a]``: the step a successful moving action takes, as the *edge id*
      ``cell * 4 + direction`` (-1 for a turn or a disabled action). ``ahead[e]`` is the cell
      at the end of edge ``e``; the cell tables (`symgame.world.cells`) and history rules are
      indexed by edge ids, so they are shared by all robots that step between 4-neighbours.

    Position layouts: a heading robot has ``p = cell * 4 + heading``; a compass robot without
    a field of view has one position per free cell (``p = cell``, no heading); a compass
    robot with a heading (``fov < 360``, section 10.3) has ``p = cell * 4 + heading``, the
    heading being the direction of its last chosen move. A future general graph world keeps
    the same contract: ``actions`` are its edge labels, ``succ`` the labelled edges, and it
    numbers its edges ``node * width + label`` with its own ``ahead``.
    """

    actions: tuple[str, ...]
    succ: np.ndarray
    fail: np.ndarray
    moving: np.ndarray
    edge: np.ndarray
    cell: np.ndarray
    heading: np.ndarray
    goal: np.ndarray
    initial: int
    n_edges: int
    slip_exact: Fraction = Fraction(0)
    edge_width: int = 4
    """Edge ids are ``cell * edge_width + k``: 4 (directions) on a grid, the number of labels
    on a graph world (docs/semantics.md section 10.4)."""

    @property
    def n_positions(self) -> int:
        """Return the number of R positions."""
        return int(self.cell.size)

    @property
    def n_actions(self) -> int:
        """Return the number of R's actions (the columns of ``succ``)."""
        return len(self.actions)

    @property
    def slip(self) -> float:
        """Return the slip probability as a float (the exact value is ``slip_exact``)."""
        return float(self.slip_exact)

    @property
    def has_heading(self) -> bool:
        """Return whether R's positions carry a heading."""
        return bool(self.heading.size) and bool(self.heading[0] >= 0)

    @property
    def ahead(self) -> np.ndarray:
        """Return the ``(n_edges,)`` cell at the end of each edge id (-1: no such step).

        For R on the grid ``n_edges = 4F`` and ``ahead.reshape(F, 4)[c, d]`` is the cell one
        step from ``c`` along direction ``d`` when some action of R takes that step; every
        user of R's steps reads this table instead of the grid's neighbours. On a graph
        world ``n_edges = F * edge_width`` and ``k`` is the label of R's edge.
        """
        cached = self.__dict__.get("_ahead")
        if cached is not None:
            return cached
        out = np.full(self.n_edges, -1, dtype=np.int64)
        ok = self.edge >= 0
        out[self.edge[ok]] = self.cell[self.succ[ok]]
        out.setflags(write=False)
        object.__setattr__(self, "_ahead", out)
        return out

    def position_of(self, cell: np.ndarray | int, heading: np.ndarray | int) -> np.ndarray:
        """Return the position of R at free-cell index ``cell`` with ``heading`` (ignored without headings)."""
        cell = np.asarray(cell, dtype=np.int64)
        return cell * 4 + np.asarray(heading, dtype=np.int64) if self.has_heading else cell

    def heading_name(self, p: int) -> str:
        """Return the heading letter of position ``p`` as observations spell it (``"-"``: no heading)."""
        h = int(self.heading[p])
        return HEADING_NAMES[h] if h >= 0 else NO_HEADING

    def forward_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(e, p, q)``: R's steps, edge id ``e = p * edge_width + d`` from cell ``p`` to cell ``q``."""
        ahead = self.ahead
        e = np.flatnonzero(ahead >= 0)
        return e, e // self.edge_width, ahead[e]

    def outcomes(self, p: np.ndarray, a: np.ndarray | int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(row, position, prob)``: the successor positions of action(s) ``a`` at positions ``p``.

        Disabled pairs give no row. A moving action gives its success ``succ`` with
        ``1 - slip`` and, when ``slip > 0``, its slip ``fail`` with ``slip``; any other gives
        ``succ`` with probability 1. Rows come success first, then the slips (so with
        ``slip = 0`` the rows are exactly the enabled pairs, in order).
        """
        p = np.asarray(p, dtype=np.int64)
        a = np.broadcast_to(np.asarray(a, dtype=np.int64), p.shape)
        nxt = self.succ[p, a]
        rows = np.flatnonzero(nxt >= 0)
        mv = self.moving[a[rows]]
        if self.slip_exact == 0:
            return rows, nxt[rows], np.ones(rows.size)
        q = self.slip
        prob = np.where(mv, 1.0 - q, 1.0)
        srows = rows[mv]
        return (np.concatenate([rows, srows]), np.concatenate([nxt[rows], self.fail[p[srows], a[srows]]]),
                np.concatenate([prob, np.full(srows.size, q)]))


def robot_graph(scenario: Scenario, grid: GridIndex, *, compass_heading: bool = False) -> RobotGraph:
    """Return R's world graph on ``grid`` with ``scenario``'s goal cells, start, movement and slip.

    ``compass_heading`` gives a compass robot the heading layout ``cell * 4 + heading`` (for
    fields of view below 360, docs/semantics.md section 10.3); without it a compass robot has
    one position per free cell.
    """
    n_free = grid.n_free
    robot = scenario.robot
    start = grid.index(robot.start)
    if robot.movement is Movement.COMPASS:
        actions = COMPASS_ACTIONS
        d = np.arange(4, dtype=np.int64)
        if compass_heading:
            positions = np.arange(4 * n_free, dtype=np.int64)
            cell, heading = positions // 4, positions % 4
            initial = start * 4 + int(robot.heading)
        else:
            cell = np.arange(n_free, dtype=np.int64)
            heading = np.full(n_free, -1, dtype=np.int64)
            initial = start
        nb = grid.neighbours[cell]  # (P, 4): the cell one step along each direction
        if compass_heading:
            succ = np.where(nb >= 0, nb * 4 + d[None, :], -1)
            fail = np.where(nb >= 0, cell[:, None] * 4 + d[None, :], -1)
        else:
            succ = nb.astype(np.int64, copy=True)
            fail = np.where(nb >= 0, cell[:, None], -1)
        edge = np.where(nb >= 0, cell[:, None] * 4 + d[None, :], -1)
        moving = np.ones(4, dtype=bool)
    else:
        actions = HEADING_ACTIONS
        positions = np.arange(4 * n_free, dtype=np.int64)
        cell, heading = positions // 4, positions % 4
        succ = np.empty((positions.size, 3), dtype=np.int64)
        ahead = grid.neighbours[cell, heading]
        succ[:, FWD] = np.where(ahead >= 0, ahead * 4 + heading, -1)
        succ[:, LEFT] = cell * 4 + (heading - 1) % 4
        succ[:, RIGHT] = cell * 4 + (heading + 1) % 4
        fail = succ.copy()
        fail[:, FWD] = np.where(ahead >= 0, positions, -1)  # a slip keeps cell and heading
        edge = np.full(succ.shape, -1, dtype=np.int64)
        edge[:, FWD] = np.where(ahead >= 0, positions, -1)  # edge id cell * 4 + heading
        moving = np.array([True, False, False])
        initial = start * 4 + int(robot.heading)

    goal_cell = np.zeros(n_free, dtype=bool)
    goal_cell[[grid.index(g) for g in robot.goals]] = True
    return RobotGraph(actions, succ, fail, moving, edge, cell, heading, goal_cell[cell], int(initial),
                      4 * n_free, robot.slip)


@dataclass(frozen=True, eq=False)
class MoverGraph:
    """A VC's world graph as a row-stochastic ``(F, F)`` transition matrix over free cells.

    ``degree[i]`` is the number of free 4-neighbours of cell ``i`` (of neighbours, on a
    graph world); ``initial[k]`` is the start cell index of the ``k``-th mover of the scenario.
    """

    transition: sp.csr_array
    degree: np.ndarray
    initial: tuple[int, ...]
    moves: np.ndarray
    """``(F, D)`` int64: the cells a VC at cell ``c`` may move to (-1 padding; ``D = 4`` on a
    grid, the largest degree on a graph world); a VC whose row is empty stays put (``stuck``)."""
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

    def steps(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(row, new_cell, prob)``: every move of a VC from each entry of ``cells``.

        The moves of the rows in row order, then the stays of the stuck rows (so the sparse
        matrices built from it keep their entry order, and sums their rounding).
        """
        cells = np.asarray(cells, dtype=np.int64)
        nbr = self.moves[cells]  # (N, D)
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

    rows = np.repeat(np.arange(n_free, dtype=np.int64), nb.shape[1])[has.ravel()]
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


MAX_ROBOT_DEPENDENT_CELLS = 1500
"""Largest number of free cells for which a ``chase``/``avoid`` table, ``F * F`` rows of at
most 5 moves (about ``F * F * 50`` bytes while it is built), is made (docs/limits.md)."""


class MoverModelError(UnsupportedError):
    """A mover model the world layer refuses (an R-dependent table above `MAX_ROBOT_DEPENDENT_CELLS`)."""


@dataclass(frozen=True, eq=False)
class MoveTable:
    """One mover model's move distribution over free cells (docs/semantics.md sections 2, 10.1).

    Rows are mover cells, or ``rcell * F + cell`` when the table is ``robot_dependent``
    (``chase``/``avoid``: the distribution depends on R's cell at the mover's turn). Row
    ``k`` lists ``dst[ptr[k]:ptr[k + 1]]`` with float ``prob`` and the exact ``num / den``
    (reduced). The table of the uniform model delegates to its `MoverGraph` (``uniform``),
    so its entries are today's, in today's order.
    """

    n_cells: int
    robot_dependent: bool
    may_stay: bool
    uniform: MoverGraph | None
    ptr: np.ndarray
    dst: np.ndarray
    prob: np.ndarray
    num: np.ndarray
    den: np.ndarray
    support: sp.csr_array
    """bool ``(F, F)``: the moves ``c -> c2`` with positive probability for some R cell."""

    def _rows(self, cells: np.ndarray, rcells: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        cells = np.asarray(cells, dtype=np.int64)
        if self.robot_dependent:
            if rcells is None:
                raise ValueError("this mover's moves depend on R's cell: pass rcells")
            key = np.broadcast_to(np.asarray(rcells, dtype=np.int64), cells.shape) * self.n_cells + cells
        else:
            key = cells
        counts = self.ptr[key + 1] - self.ptr[key]
        row = np.repeat(np.arange(cells.size, dtype=np.int64), counts)
        offset = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)
        return row, np.repeat(self.ptr[key], counts) + offset

    def steps(self, cells: np.ndarray, rcells: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(row, new_cell, prob)``: every move of the mover from each entry of ``cells``.

        ``rcells`` (R's cell per entry) is needed by a ``robot_dependent`` table only.
        """
        if self.uniform is not None:
            return self.uniform.steps(cells)
        row, k = self._rows(cells, rcells)
        return row, self.dst[k], self.prob[k]

    def exact_steps(self, cells: np.ndarray, rcells: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(row, new_cell, num, den)``: `steps` with exact probabilities ``num / den``."""
        if self.uniform is not None:
            cells = np.asarray(cells, dtype=np.int64)
            row, new, _ = self.uniform.steps(cells)
            den = np.maximum(self.uniform.degree[cells[row]], 1)
            return row, new, np.ones(row.size, dtype=np.int64), den.astype(np.int64)
        row, k = self._rows(cells, rcells)
        return row, self.dst[k], self.num[k], self.den[k]


def _uniform_table(graph: MoverGraph) -> MoveTable:
    """Return the table of the uniform model: the `MoverGraph` itself (section 2)."""
    F = graph.degree.shape[0]
    support = sp.csr_array(graph.transition, dtype=bool)
    empty = np.zeros(0, dtype=np.int64)
    return MoveTable(F, False, False, graph, np.zeros(F + 1, dtype=np.int64), empty, np.zeros(0), empty, empty, support)


def _model_table(mover: Mover, graph: MoverGraph, grid: GridIndex) -> MoveTable:
    """Return the table of a non-uniform model (docs/semantics.md section 10.1), exact integers throughout.

    All masses share the denominator ``D = 12 * lcm(den(s), den(p))``: the uniform and the
    directed mass split over at most 4 cells, and 12 is divisible by 1, 2, 3 and 4. On a
    graph world with up to ``K > 4`` neighbours the 12 is ``lcm(1, ..., K)``.
    """
    F = graph.degree.shape[0]
    nb = graph.moves
    K = nb.shape[1]
    has = nb >= 0
    deg = graph.degree
    stay = mover.stay
    weight = mover.weight if mover.rule is not None else 0
    weight = Fraction(weight)
    split = 12 if K <= 4 else math.lcm(*range(1, K + 1))
    D = split * math.lcm(stay.denominator, weight.denominator)
    S, P = int(stay * D), int(weight * D)
    U = D - S - P
    base = np.zeros((F, K + 1), dtype=np.int64)
    base[:, :K] = np.where(has, U // np.maximum(deg, 1)[:, None], 0)
    base[:, K] = S + np.where(deg == 0, U, 0)
    dependent = mover.robot_dependent
    if P == 0:
        total = base
    else:
        if dependent and F > MAX_ROBOT_DEPENDENT_CELLS:
            raise MoverModelError(
                f"mover {mover.name!r} {mover.rule.value if mover.rule else ''}s R: its move table has F x F = "  # type: ignore[union-attr]
                f"{F} x {F} rows (R cell, mover cell); at most {MAX_ROBOT_DEPENDENT_CELLS} free cells are supported "
                "for chase/avoid (docs/limits.md)")
        dist = graph.distances()
        if dependent:
            targets = np.arange(F, dtype=np.int64)
        else:
            assert mover.target is not None
            targets = np.array([grid.index(mover.target)], dtype=np.int64)
        d_self = dist[:, targets].T  # (T, F): distance from each cell to target t
        d_nb = np.where(has[None], dist[np.where(has, nb, 0)][:, :, targets].transpose(2, 0, 1), -1)  # (T, F, K)
        valid = has[None] & (d_nb >= 0)
        if mover.rule is MoverRule.AVOID:
            best = np.where(valid, d_nb, -1).max(axis=2)
            strict = (d_self >= 0) & (best > d_self)
        else:
            big = np.iinfo(np.int64).max
            best = np.where(valid, d_nb, big).min(axis=2)
            strict = (d_self >= 0) & (best < d_self)
        chosen = valid & (d_nb == best[:, :, None]) & strict[:, :, None]
        k = chosen.sum(axis=2)
        total = np.repeat(base[None], targets.size, axis=0)
        total[:, :, :K] += np.where(chosen, P // np.maximum(k, 1)[:, :, None], 0)
        total[:, :, K] += np.where(k == 0, P, 0)
        total = total.reshape(-1, K + 1)
    n_rows = total.shape[0]
    rows, cols = np.nonzero(total > 0)
    cell = rows % F
    dst = np.where(cols < K, nb[cell, np.minimum(cols, K - 1)], cell).astype(np.int64)
    num = total[rows, cols]
    g = np.gcd(num, D)
    ptr = np.zeros(n_rows + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n_rows), out=ptr[1:])
    support = sp.csr_array((np.ones(rows.size, dtype=bool), (cell, dst)), shape=(F, F))
    support.sum_duplicates()
    return MoveTable(F, dependent, True, None, ptr, dst, num / D, num // g, D // g, support)


def move_tables(scenario: Scenario, grid: GridIndex, graph: MoverGraph) -> tuple[MoveTable, ...]:
    """Return one move table per mover of ``scenario``; movers with equal models share one table."""
    shared: dict[tuple, MoveTable] = {}
    out = []
    for mover in scenario.movers:
        key = mover.model_key
        if key not in shared:
            shared[key] = _uniform_table(graph) if mover.uniform else _model_table(mover, graph, grid)
        out.append(shared[key])
    return tuple(out)


def history_moves(graph: MoverGraph, tables: tuple[MoveTable, ...]) -> sp.csr_array:
    """Return the bool ``(F, F)`` moves the refinements' history rules read (docs/semantics.md 10.1).

    The uniform moves of section 2, plus a stay on every cell when some mover may stay: a
    history is shared by all movers, so it allows what any of them can do.
    """
    support = sp.csr_array(graph.transition, dtype=bool)
    if any(t.may_stay for t in tables):
        F = support.shape[0]
        support = sp.csr_array(support + sp.eye_array(F, dtype=bool, format="csr"), dtype=bool)
    support.sort_indices()
    return support
