"""The world layer: grid indexing, world graphs and visibility (docs/semantics.md sections 1, 2, 4, 10.3).

`build_world` turns a checked `symgame.model.Scenario` into the arrays every engine needs:
the free-cell numbering (`GridIndex`), R's and the VCs' world graphs (`RobotGraph`,
`MoverGraph`) and the visibility relation between R's cell and a VC's cell. Two modules
build on a `World` and are shared by the explicit and the symbolic engine:
`symgame.world.cells` (tables over cells derived from visibility: newly visible cells per
step of R, boundaries and connected components of invisible areas) and
`symgame.world.history` (the refinements' far-mover histories and their update rules,
docs/semantics.md section 7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from symgame.model import Movement, Scenario
from symgame.world.graphs import (
    MOVEMENTS,
    MoverGraph,
    MoveTable,
    RobotGraph,
    history_moves,
    move_tables,
    mover_graph,
    robot_graph,
)
from symgame.world.graph_world import graph_index, graph_robot, graph_visibility
from symgame.world.grid import GridIndex, WorldError, grid_index
from symgame.errors import UnsupportedError
from symgame.world.visibility import (
    blocking_offsets,
    in_field_of_view,
    is_visible,
    line_of_sight,
    view_rows,
    visibility,
)

__all__ = [
    "MOVEMENTS",
    "GridIndex",
    "MoveTable",
    "MoverGraph",
    "RobotGraph",
    "World",
    "WorldError",
    "blocking_offsets",
    "build_world",
    "grid_index",
    "in_field_of_view",
    "is_visible",
    "line_of_sight",
    "mover_graph",
    "robot_graph",
    "view_rows",
    "visibility",
]


@dataclass(frozen=True, eq=False)
class World:
    """Everything the engines need about a scenario's world, indexed by free-cell number.

    ``visible[v, c]`` is true iff a VC at free cell ``c`` is visible from R in view row ``v``;
    R at position ``p`` is in view row ``view_of[p]`` (docs/semantics.md section 10.3): its
    free cell ``p // 4`` with ``fov 360`` (so ``visible`` is the ``(F, F)`` relation of
    section 4), its position ``p`` with a smaller field of view (``visible`` is ``(4F, F)``).
    Every user of the visibility relation looks it up by view row.
    """

    scenario: Scenario
    grid: GridIndex
    robot: RobotGraph
    mover: MoverGraph
    visible: sp.csr_array
    view_of: np.ndarray

    @property
    def n_views(self) -> int:
        """Return the number of view rows (rows of ``visible``)."""
        return int(self.visible.shape[0])

    @property
    def is_graph(self) -> bool:
        """Return whether the world is a general world graph (docs/semantics.md section 10.4)."""
        return self.scenario.graph is not None

    @property
    def heading_view(self) -> bool:
        """Return whether visibility depends on R's heading (``fov < 360``), so turns change it."""
        return self.scenario.fov != 360

    def view_steps(self) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(src, dst)``: the view rows before and after each of R's steps (-1: disabled).

        The steps that can change what R sees, indexed by *edge*: with ``fov 360`` R's moving
        steps, as the edge ids ``e = cell * 4 + direction`` of `RobotGraph.edge` (``cell * L +
        label`` on a graph world, docs/semantics.md section 10.4; turns and
        slips keep R's cell and its view); with a smaller field of view every action, as
        ``e = position * A + a`` (``A`` actions, turns included; a heading robot's slip keeps
        the pose), and for a compass robot that slips (`slip_turns`) also every slip outcome,
        as ``e = n_positions * A + position * A + a`` (`slip_edge`).
        `step_edge` maps (position, action) to its edge.
        """
        robot = self.robot
        if not self.heading_view:
            return np.arange(robot.n_edges, dtype=np.int64) // robot.edge_width, robot.ahead.astype(np.int64)
        succ = robot.succ
        src = np.repeat(self.view_of, succ.shape[1])
        nxt = succ.reshape(-1)
        if self.slip_turns:
            # a compass robot's slip turns it (docs/semantics.md 10.2): the slip outcomes are
            # steps too, numbered after the successes (`slip_edge`)
            src = np.concatenate([src, src])
            nxt = np.concatenate([nxt, np.where(robot.moving[None, :], robot.fail, -1).reshape(-1)])
        dst = np.where(nxt >= 0, self.view_of[np.maximum(nxt, 0)], -1)
        return src, dst.astype(np.int64)

    @property
    def slip_turns(self) -> bool:
        """Return whether a slip can change R's view row: a compass robot with ``fov < 360`` and slip.

        Such a robot takes the chosen direction as its heading when it slips too
        (docs/semantics.md section 10.2), so its slip outcome is a step of `view_steps`
        (`slip_edge`), not a repetition of R's view.
        """
        return self.heading_view and self.robot.slip_exact != 0 and self.scenario.robot.movement is Movement.COMPASS

    def slip_edge(self, position: np.ndarray, movement: int | np.ndarray) -> np.ndarray:
        """Return the edge (`view_steps`) of the *slip* outcome of ``movement`` from ``position``.

        Only for a world whose slips turn R (`slip_turns`): ``n_positions * A + position * A + movement``.
        """
        if not self.slip_turns:
            raise ValueError("slip_edge: R's slips keep its view in this world")
        A = self.robot.succ.shape[1]
        return self.robot.n_positions * A + np.asarray(position, dtype=np.int64) * A + movement

    def step_edge(self, position: np.ndarray, movement: int) -> np.ndarray:
        """Return the edge (`view_steps`) of action ``movement`` from R's ``position``, -1 if it keeps R's view."""
        position = np.asarray(position, dtype=np.int64)
        if self.heading_view:
            return position * self.robot.succ.shape[1] + movement
        return self.robot.edge[position, movement].astype(np.int64)

    def changes_view(self, movement: int) -> bool:
        """Return whether R's action ``movement`` (a column of ``robot.succ``) can change its view row."""
        return self.heading_view or bool(self.robot.moving[movement])

    def require_cell_view(self, what: str) -> None:
        """Raise `UnsupportedError` when ``what`` cannot handle a heading-dependent view yet.

        For the users of the visibility relation that still key it by R's cell: they refuse
        a scenario with ``fov < 360`` rather than give a wrong answer.
        """
        if self.heading_view:
            raise UnsupportedError(f"{what} does not support a field of view below 360 degrees yet "
                                   f"(the scenario has fov {self.scenario.fov}); use the explicit engine")

    moves: tuple[MoveTable, ...] = ()
    """One move table per mover (docs/semantics.md section 10.1); `build_world` fills it."""
    history_moves: sp.csr_array | None = None
    """The moves the refinements' history rules read (`symgame.world.graphs.history_moves`)."""

    def move_table(self, mover: int) -> MoveTable:
        """Return mover ``mover``'s move table."""
        return self.moves[mover]

    @property
    def robot_dependent(self) -> bool:
        """Return whether some mover's moves depend on R's cell (``chase`` or ``avoid``)."""
        return any(t.robot_dependent for t in self.moves)


def build_world(scenario: Scenario) -> World:
    """Return the grid index, world graphs and visibility relation of ``scenario``.

    A scenario with a world graph (docs/semantics.md section 10.4) gets the same tables from
    `symgame.world.graph_world`: its nodes are the free cells.
    """
    if scenario.graph is not None:
        grid = graph_index(scenario)
        robot = graph_robot(scenario, grid)
        mover = mover_graph(scenario, grid)
        tables = move_tables(scenario, grid, mover)
        return World(scenario=scenario, grid=grid, robot=robot, mover=mover,
                     visible=graph_visibility(scenario), view_of=view_rows(scenario, robot.cell),
                     moves=tables, history_moves=history_moves(mover, tables))
    grid = grid_index(scenario)
    # docs/semantics.md 10.3: with a field of view a compass robot looks along its last move,
    # so its positions carry that heading (`cell * 4 + heading`)
    robot = robot_graph(scenario, grid, compass_heading=scenario.fov != 360)
    mover = mover_graph(scenario, grid)
    tables = move_tables(scenario, grid, mover)
    return World(
        scenario=scenario,
        grid=grid,
        robot=robot,
        mover=mover,
        visible=visibility(scenario, grid),
        view_of=view_rows(scenario, robot.cell),
        moves=tables,
        history_moves=history_moves(mover, tables),
    )
