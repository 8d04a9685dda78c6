"""The world layer: grid indexing, world graphs and visibility (docs/semantics.md sections 1, 2, 4).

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

import scipy.sparse as sp

from symgame.model import Scenario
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
from symgame.world.grid import GridIndex, WorldError, grid_index
from symgame.world.visibility import blocking_offsets, is_visible, line_of_sight, visibility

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
    "is_visible",
    "line_of_sight",
    "mover_graph",
    "robot_graph",
    "visibility",
]


@dataclass(frozen=True, eq=False)
class World:
    """Everything the engines need about a scenario's world, indexed by free-cell number.

    ``visible[p, c]`` is true iff a VC at free cell ``c`` is visible from R at free cell ``p``.
    """

    scenario: Scenario
    grid: GridIndex
    robot: RobotGraph
    mover: MoverGraph
    visible: sp.csr_array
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
    """Return the grid index, world graphs and visibility relation of ``scenario``."""
    grid = grid_index(scenario)
    mover = mover_graph(scenario, grid)
    tables = move_tables(scenario, grid, mover)
    return World(
        scenario=scenario,
        grid=grid,
        robot=robot_graph(scenario, grid),
        mover=mover,
        visible=visibility(scenario, grid),
        moves=tables,
        history_moves=history_moves(mover, tables),
    )
