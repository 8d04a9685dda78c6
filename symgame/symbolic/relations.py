"""Cell-level relations of the world as BDDs and ADDs (docs/semantics.md sections 1, 2 and 4).

Everything here is built from the arrays of `symgame.world` (free cells, R's successor
table, the movers' neighbour table, the sparse visibility matrix) with
`Encoding.relation`, a vectorised tuples -> BDD routine: the tuples are cells, positions
or visible cell pairs (at most ``F * (2r + 1)**2`` of them), never states. The state-level
transition relations of `symgame.symbolic.construct` are conjunctions of these.

Each relation is built once per variable pairing and cached: e.g. the visibility relation
between R's view (its cell ``(rx, ry)``, or with ``fov < 360`` its position ``(rx, ry, rh)``,
docs/semantics.md section 10.3) and the choice cell ``(cx0, cy0)`` and the one between R's
next cell ``(rx', ry')`` and the same choice cell are two BDDs over different variables.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from symgame.symbolic.add import ADD
from symgame.symbolic.encoding import Encoding
from symgame.world import World

Cell = tuple[str, str]
"""A pair of variable references holding a cell: ``("rx", "ry")``, ``("cx0", "cy0")``."""

Position = tuple[str, str, str]
"""R's position variables ``(x, y, heading)``, current or next."""

View = Cell | Position
"""R's *view* variables (docs/semantics.md section 10.3): its cell ``(x, y)`` when visibility
does not depend on the heading (``fov 360``), its position ``(x, y, heading)`` otherwise.
Every relation that takes R's view reads a view row of the world's tables from them."""


class WorldRelations:
    """The world's relations over arbitrary variable pairings of one `Encoding`."""

    def __init__(self, world: World, enc: Encoding) -> None:
        self.world, self.enc = world, enc
        grid = world.grid
        self._xy = grid.free_cells  # (F, 2): x, y of free cell i
        # the uniform move table (every free 4-neighbour, or its own cell when it has none)
        self._move_src = world.mover.move_src
        self._move_dst = world.mover.move_dst
        # the moves the history rules read: the uniform ones, plus stays when a mover may stay
        hm = sp.coo_array(world.history_moves) if world.history_moves is not None else None
        self._adj_src = self._move_src if hm is None else hm.row.astype(np.int64)
        self._adj_dst = self._move_dst if hm is None else hm.col.astype(np.int64)
        self._move_deg = np.maximum(world.mover.degree, 1).astype(np.int64)
        vis = sp.coo_array(world.visible)
        self._vis_p = vis.row.astype(np.int64)
        self._vis_c = vis.col.astype(np.int64)
        self._cache: dict[tuple, Any] = {}

    def columns(self, cell: Cell, idx: np.ndarray) -> dict[str, np.ndarray]:
        """Return the x and y columns of free cells ``idx`` under ``cell``'s variables (for `Encoding.relation`)."""
        return {cell[0]: self._xy[idx, 0], cell[1]: self._xy[idx, 1]}

    def view_columns(self, view: View, rows: np.ndarray) -> dict[str, np.ndarray]:
        """Return the columns of view rows ``rows`` (`World.view_of`) under R's ``view`` variables.

        A 2-variable view holds R's cell (view row = free cell, ``fov 360``); a 3-variable
        view R's position (view row = ``cell * 4 + heading``).
        """
        rows = np.asarray(rows, dtype=np.int64)
        if len(view) == 2:
            return self.columns(view, rows)
        return {**self.columns(view[:2], rows // 4), view[2]: rows % 4}

    def view_free(self, view: View) -> Any:
        """Return the BDD of R's valid views over ``view``: free cells, or free cells with a heading."""
        return self.free(view) if len(view) == 2 else self.position(view)

    def same_view(self, a: View, b: View) -> Any:
        """Return the BDD of ``a == b`` over R's view variables."""
        if len(a) == 2:
            return self.same_cell(a, b)
        return self.cached(("same_view", a, b), lambda: self.same_cell(a[:2], b[:2]) & self.enc.eq_vars(a[2], b[2]))

    def cached(self, key: tuple, build) -> Any:
        """Return the diagram cached under ``key``, built by ``build()`` the first time."""
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    # -- sets of cells and positions -------------------------------------------

    def free(self, cell: Cell) -> Any:
        """Return the BDD of free cells over ``cell``."""
        return self.cached(("free", cell), lambda: self.enc.relation(
            self.columns(cell, np.arange(self.world.grid.n_free))))

    def position(self, pos: Position) -> Any:
        """Return the BDD of R's positions (free cell, any heading) over ``pos``."""
        def build() -> Any:
            heading = self.enc.in_range(pos[2]) if self.world.robot.has_heading else self.enc.eq(pos[2], 0)
            return self.free(pos[:2]) & heading
        return self.cached(("position", pos), build)

    def goal(self, cell: Cell) -> Any:
        """Return the BDD of R's goal cells over ``cell``."""
        def build() -> Any:
            goals = np.array(sorted(self.world.scenario.robot.goals), dtype=np.int64).reshape(-1, 2)
            return self.enc.relation({cell[0]: goals[:, 0], cell[1]: goals[:, 1]})
        return self.cached(("goal", cell), build)

    def same_cell(self, a: Cell, b: Cell) -> Any:
        """Return the BDD of ``a == b`` (both cells, no freeness implied)."""
        return self.cached(("same", a, b), lambda: self.enc.eq_vars(a[0], b[0]) & self.enc.eq_vars(a[1], b[1]))

    def cell_is(self, cell: Cell, xy: tuple[int, int]) -> Any:
        """Return the BDD of ``cell == xy``."""
        return self.enc.eq(cell[0], int(xy[0])) & self.enc.eq(cell[1], int(xy[1]))

    # -- R's movements ---------------------------------------------------------

    def _robot_heading(self, p: np.ndarray) -> np.ndarray:
        """Return the value of the heading variable at positions ``p`` (0 for a robot without heading)."""
        return np.maximum(self.world.robot.heading[p], 0)

    def _robot_triples(self, slips: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(src, action, dst, prob)``: R's moves from the world's table, slips included if asked."""
        robot = self.world.robot
        A = robot.n_actions
        src = np.repeat(np.arange(robot.n_positions), A)
        mov = np.tile(np.arange(A), robot.n_positions)
        dst = robot.succ.reshape(-1)
        ok = dst >= 0
        src, mov, dst = src[ok], mov[ok], dst[ok]
        prob = np.ones(src.size)
        if slips and robot.slip_exact != 0:
            mv = robot.moving[mov]
            prob[mv] = 1.0 - robot.slip
            fail = robot.fail[src[mv], mov[mv]]
            src, mov, dst = np.concatenate([src, src[mv]]), np.concatenate([mov, mov[mv]]), np.concatenate([dst, fail])
            prob = np.concatenate([prob, np.full(fail.size, robot.slip)])
        return src, mov, dst, prob

    def _robot_columns(self, pos: Position, nxt: Position, src: np.ndarray, dst: np.ndarray) -> dict:
        robot = self.world.robot
        sc, dc = robot.cell[src], robot.cell[dst]
        return {pos[0]: self._xy[sc, 0], pos[1]: self._xy[sc, 1], pos[2]: self._robot_heading(src),
                nxt[0]: self._xy[dc, 0], nxt[1]: self._xy[dc, 1], nxt[2]: self._robot_heading(dst)}

    def robot_step(self, pos: Position, action: str, nxt: Position, *, slips: bool = True) -> Any:
        """Return the BDD of ``(pos, action, nxt)``: action ``action`` leads from pos to nxt.

        The actions and their outcomes are the world's table (`symgame.world.graphs.RobotGraph`):
        with slip (docs/semantics.md section 10.2) a moving action also leads to its slip
        position, unless ``slips`` is false (the successful outcomes only).
        """
        def build() -> Any:
            src, mov, dst, _ = self._robot_triples(slips)
            return self.enc.relation({**self._robot_columns(pos, nxt, src, dst), action: mov})
        return self.cached(("robot_step", pos, action, nxt, slips), build)

    def robot_slip_step(self, pos: Position, action: str, nxt: Position) -> Any:
        """Return the BDD of ``(pos, action, nxt)``: a slip of the moving action ``action`` leaves R on ``nxt``.

        Only the slip outcomes (docs/semantics.md section 10.2); a compass robot with a field
        of view below 360 degrees turns to the chosen direction there.
        """
        def build() -> Any:
            robot = self.world.robot
            A = robot.n_actions
            src = np.repeat(np.arange(robot.n_positions), A)
            mov = np.tile(np.arange(A), robot.n_positions)
            ok = (robot.succ.reshape(-1) >= 0) & robot.moving[mov]
            src, mov = src[ok], mov[ok]
            dst = robot.fail[src, mov]
            return self.enc.relation({**self._robot_columns(pos, nxt, src, dst), action: mov})
        return self.cached(("robot_slip_step", pos, action, nxt), build)

    def robot_step_probability(self, pos: Position, nxt: Position) -> ADD | None:
        """Return the ADD of ``P(pos -> nxt)`` of R's step, or ``None`` when R never slips (all 1).

        A function of the two positions alone: a changed cell is a success (``1 - q``), the
        same position a slip (``q``), the same cell with another heading a turn or a compass
        robot's slip that takes the chosen heading (1 or ``q``, read off the table).
        """
        robot = self.world.robot
        if robot.slip_exact == 0:
            return None

        def build() -> ADD:
            src, _, dst, prob = self._robot_triples(True)
            pairs, first = np.unique(src * robot.n_positions + dst, return_index=True)
            return self.enc.add_relation(self._robot_columns(pos, nxt, src[first], dst[first]), prob[first])
        return self.cached(("robot_step_p", pos, nxt), build)

    def robot_policy(self, pos: Position, action: str, per_position: np.ndarray) -> Any:
        """Return the BDD of ``(pos, action)`` with ``action == per_position[position]``."""
        robot = self.world.robot
        p = np.arange(robot.n_positions)
        c = robot.cell[p]
        return self.enc.relation({pos[0]: self._xy[c, 0], pos[1]: self._xy[c, 1],
                                  pos[2]: self._robot_heading(p), action: np.asarray(per_position)})

    def cell_step(self, pos: View, nxt: View) -> Any:
        """Return the BDD of view pairs R can move between in one step (or stay); cells with ``fov 360``."""
        def build() -> Any:
            n_views = self.world.n_views
            src, dst = self.world.view_steps()  # R's steps that change its view, or it stays
            ok = dst >= 0
            src = np.concatenate([src[ok], np.arange(n_views)])
            dst = np.concatenate([dst[ok], np.arange(n_views)])
            return self.enc.relation({**self.view_columns(pos, src), **self.view_columns(nxt, dst)})
        return self.cached(("cell_step", pos, nxt), build)

    # -- movers ------------------------------------------------------------------

    def adjacent(self, src: Cell, dst: Cell) -> Any:
        """Return the BDD of the history moves ``src -> dst`` (self-loop when stuck, or when a mover may stay).

        For uniform movers these are exactly their moves; `mover_support` gives one mover's own.
        """
        return self.cached(("adjacent", src, dst), lambda: self.enc.relation(
            {**self.columns(src, self._adj_src), **self.columns(dst, self._adj_dst)}))

    def uniform_moves(self, src: Cell, dst: Cell) -> Any:
        """Return the BDD of the uniform moves ``src -> dst`` of section 2."""
        return self.cached(("uniform_moves", src, dst), lambda: self.enc.relation(
            {**self.columns(src, self._move_src), **self.columns(dst, self._move_dst)}))

    def _model_columns(self, mover: int, robot: Cell, src: Cell, dst: Cell) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Return the relation columns and probabilities of a non-uniform mover's table."""
        table = self.world.move_table(mover)
        F = self.world.grid.n_free
        key = np.repeat(np.arange(table.ptr.size - 1, dtype=np.int64), np.diff(table.ptr))
        cols = {**self.columns(src, key % F), **self.columns(dst, table.dst)}
        if table.robot_dependent:
            cols.update(self.columns(robot, key // F))
        return cols, table.prob

    def mover_support(self, mover: int, robot: Cell, src: Cell, dst: Cell) -> Any:
        """Return the BDD of mover ``mover``'s moves ``src -> dst`` with positive probability (R on ``robot``).

        The uniform model's is `adjacent`; a ``chase``/``avoid`` model's depends on ``robot``.
        """
        table = self.world.move_table(mover)
        if table.uniform is not None:
            return self.uniform_moves(src, dst)
        return self.cached(("support", id(table), robot, src, dst), lambda: self.enc.relation(
            self._model_columns(mover, robot, src, dst)[0]))

    def mover_probability(self, mover: int, robot: Cell, src: Cell, dst: Cell) -> ADD:
        """Return the ADD of mover ``mover``'s ``P(src -> dst)`` with R on ``robot`` (section 10.1)."""
        table = self.world.move_table(mover)
        if table.uniform is not None:
            return self.move_probability(src, dst)
        return self.cached(("mover_p", id(table), robot, src, dst), lambda: self.enc.add_relation(
            *self._model_columns(mover, robot, src, dst)))

    def visible_mass(self, mover: int, robot: Cell, src: Cell, tmp: Cell, view: View | None = None) -> ADD:
        """Return the ADD: the probability that mover ``mover`` on ``src`` moves to a cell R sees.

        R is on cell ``robot`` (what a ``chase``/``avoid`` model depends on) and sees from its
        view ``view`` (its cell by default; its pose with ``fov < 360``, section 10.3):
        ``sum_tmp P(src -> tmp | robot) * [tmp visible from view]``.
        """
        view = robot if view is None else view
        def build() -> ADD:
            a = self.mover_probability(mover, robot, src, tmp) * self.enc.to_add(self.visible(view, tmp))
            return a.exist(self.enc.bits(*tmp))
        return self.cached(("vis_mass", id(self.world.move_table(mover)), robot, view, src, tmp), build)

    def mover_can_hide(self, mover: int, robot: Cell, src: Cell, tmp: Cell, view: View | None = None) -> Any:
        """Return the BDD of ``(view, src)``: mover ``mover`` on ``src`` may move to a cell hidden from R.

        ``robot`` and ``view`` as in `visible_mass`: ``exists tmp. support(src -> tmp | robot)
        & ~visible(view, tmp)``, restricted to R's valid views.
        """
        view = robot if view is None else view
        table = self.world.move_table(mover)
        if table.uniform is not None:
            return self.can_hide(view, src, tmp)
        def build() -> Any:
            hidden_target = self.mover_support(mover, robot, src, tmp) & ~self.visible(view, tmp)
            return self.view_free(view) & self.enc.exist(tmp, hidden_target)
        return self.cached(("mover_can_hide", id(table), robot, view, src, tmp), build)

    def move_probability(self, src: Cell, dst: Cell) -> ADD:
        """Return the ADD of a mover's move probability ``P(src -> dst)`` (docs/semantics.md section 2)."""
        return self.cached(("move_p", src, dst), lambda: self.enc.add_relation(
            {**self.columns(src, self._move_src), **self.columns(dst, self._move_dst)},
            1.0 / self._move_deg[self._move_src]))

    def inverse_degree(self, cell: Cell) -> ADD:
        """Return the ADD ``1 / (number of move targets)`` over free cells, 0 elsewhere."""
        F = self.world.grid.n_free
        return self.cached(("inv_deg", cell), lambda: self.enc.add_relation(
            self.columns(cell, np.arange(F)), 1.0 / self._move_deg))

    # -- visibility --------------------------------------------------------------

    def visible(self, robot: View, mover: Cell) -> Any:
        """Return the BDD of ``mover`` visible from R's view ``robot`` (sections 4 and 10.3)."""
        return self.cached(("visible", robot, mover), lambda: self.enc.relation(
            {**self.view_columns(robot, self._vis_p), **self.columns(mover, self._vis_c)}))

    def hidden(self, robot: View, mover: Cell) -> Any:
        """Return the BDD of free ``mover`` cells invisible from R's valid views ``robot``."""
        def build() -> Any:
            return self.view_free(robot) & self.free(mover) & ~self.visible(robot, mover)
        return self.cached(("hidden", robot, mover), build)

    def visible_count(self, robot: View, src: Cell, tmp: Cell) -> ADD:
        """Return the ADD: how many move targets of a mover on ``src`` ``robot`` sees.

        ``tmp`` is a pair of variables free for use (summed out).
        """
        def build() -> ADD:
            a = self.enc.to_add(self.uniform_moves(src, tmp) & self.visible(robot, tmp))
            return a.exist(self.enc.bits(*tmp))
        return self.cached(("vis_count", robot, src, tmp), build)

    def can_hide(self, robot: View, src: Cell, tmp: Cell) -> Any:
        """Return the BDD of ``(robot, src)``: a mover on ``src`` can move to a cell hidden from ``robot``."""
        def build() -> Any:
            hidden_target = self.uniform_moves(src, tmp) & ~self.visible(robot, tmp)
            return self.view_free(robot) & self.enc.exist(tmp, hidden_target)
        return self.cached(("can_hide", robot, src, tmp), build)

    def can_appear(self, robot: View, src: Cell, tmp: Cell) -> Any:
        """Return the BDD of ``(robot, src)``: a mover on ``src`` can move to a cell visible from ``robot``."""
        def build() -> Any:
            return self.enc.exist(tmp, self.uniform_moves(src, tmp) & self.visible(robot, tmp))
        return self.cached(("can_appear", robot, src, tmp), build)
