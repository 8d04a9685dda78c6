"""What the pictures show: the game's values per cell and R's strategy (no drawing here, no matplotlib).

`solve_for_pictures` builds and solves the explicit abstract game of docs/semantics.md
sections 6 and 7 and keeps what `symgame solve` throws away: the value of every block.
From it, `value_map` gives the game's lower value per R cell (best heading, every mover
far away). `strategy_arrows` draws any engine's strategy (`symgame.strategy.Strategy`):
R's move per cell and heading at the observation "no mover seen" (for the none and
one-step refinements the memoryless strategy's table there; for the others the
controller's move where all its memories at that observation agree).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symgame.explicit.explore import index_of_keys
from symgame.explicit.game import AbstractGame, build_abstract_game
from symgame.model import Refinement, Scenario
from symgame.solving import solve_game
from symgame.strategy import Strategy
from symgame.viz.frame import ARROW_NONE, TURN
from symgame.world import World, build_world
from symgame.world.cells import CellTables, cell_tables
from symgame.world.graphs import FWD, LEFT
from symgame.world.history import make_history


@dataclass(eq=False)
class SolvedGame:
    """The solved explicit game: its blocks' values."""

    world: World
    tables: CellTables
    abstract: AbstractGame
    block_values: np.ndarray

    @property
    def value(self) -> float:
        """Return the game value of the initial block."""
        return float(self.block_values[self.abstract.game.initial])


def solve_for_pictures(scenario: Scenario, refinement: Refinement, history_cap: int | None = None,
                       tolerance: float = 1e-8) -> SolvedGame:
    """Return the explicit abstract game of ``scenario`` under ``refinement``, solved."""
    world = build_world(scenario)
    tables = cell_tables(world)
    extra = {} if history_cap is None else {"history_cap": history_cap}
    abstract = build_abstract_game(world, tables, refinement, **extra)
    sol = solve_game(abstract.game, tolerance=tolerance, method="gauss-seidel")
    return SolvedGame(world, tables, abstract, np.asarray(sol.values[: abstract.n_blocks]))


def far_blocks(solved: SolvedGame) -> np.ndarray:
    """Return, per R position ``p = cell * 4 + heading``, the block at R's turn with every mover far
    (least informed history), or -1 when the game never reaches it."""
    world, space = solved.world, solved.abstract.space
    history = solved.abstract.history or make_history(world, solved.tables, solved.abstract.refinement)
    p = np.arange(world.robot.n_positions, dtype=np.int64)
    cell = world.robot.cell[p]
    info = np.array([history.initial_info(int(c)) for c in range(world.grid.n_free)], dtype=np.int64)[cell]
    status = np.repeat((space.far + info)[:, None], space.n_movers, axis=1)
    keys = space.encode(p, np.zeros(p.size, np.int64), status)
    return index_of_keys(solved.abstract.block_keys, keys)


def value_map(solved: SolvedGame) -> np.ndarray:
    """Return ``(height, width)``: the best value over headings of R's far blocks, NaN where none."""
    world = solved.world
    blocks = far_blocks(solved)  # per position (cell and heading, or cell alone for a compass robot)
    v = np.full(world.grid.n_free, -np.inf)
    np.maximum.at(v, world.robot.cell, np.where(blocks >= 0, solved.block_values[np.maximum(blocks, 0)], -np.inf))
    out = np.full((world.scenario.height, world.scenario.width), np.nan)
    xy = world.grid.free_cells
    out[xy[:, 1], xy[:, 0]] = np.where(np.isfinite(v), v, np.nan)
    return out


def far_actions(world: World, strategy: Strategy) -> np.ndarray:
    """Return, per R position, R's action (an index into ``world.robot.actions``) with every mover far, -1 if none.

    Any engine's strategy, through the `symgame.strategy.Strategy` protocol: a memoryless
    one by its table at the observation "R at this position, every mover far"; a history
    refinement's by its controller, where every memory the controller can be in at that
    observation picks the same action (-1 where they differ, or where none is reached).
    Goal positions have none.
    """
    robot, xy = world.robot, world.grid.free_cells
    n = len(world.scenario.movers)
    p = np.arange(robot.n_positions)
    pose = [(int(xy[c, 0]), int(xy[c, 1]), robot.heading_name(int(q))) for q, c in zip(p, robot.cell[p])]
    index = {name: k for k, name in enumerate(robot.actions)}
    out = np.full(p.size, -1, dtype=np.int64)
    if strategy.refinement.memoryless:
        table = strategy.observation_table().table
        for q in p:  # output formatting only: one dict lookup per position
            act = table.get((pose[q], ("far",) * n))
            out[q] = -1 if act is None else index[act]
    else:
        ctrl = strategy.controller()
        obs_of = {(o.robot, o.movers): k for k, o in enumerate(ctrl.observations) if o.turn == 0}
        after: dict[int, set[int]] = {}
        for (m, o), m2 in ctrl.update.items():  # the memories the controller has at each observation
            after.setdefault(o, set()).add(m2)
        for q in p:
            o = obs_of.get((pose[q], ("far",) * n))
            acts = {ctrl.action.get(m, -1) for m in after.get(o, ())} if o is not None else set()
            if len(acts) == 1:
                out[q] = acts.pop()
    out[robot.goal[p]] = -1
    return out


def strategy_arrows(world: World, strategy: Strategy) -> np.ndarray:
    """Return ``(height, width, 4)`` arrow codes (`symgame.viz.frame`) of R's move with every mover far.

    The moves are `far_actions`. A heading robot's slot is its heading; a compass robot's
    move N, E, S or W is a forward arrow in the slot of that direction.
    """
    p = np.arange(world.robot.n_positions)
    heading = world.robot.heading[p]
    act = far_actions(world, strategy)
    # fwd keeps the heading; left turns to heading - 1, right to heading + 1 (mod 4)
    turned = np.where(act == LEFT, (heading - 1) % 4, (heading + 1) % 4)
    code = np.where(act == FWD, heading, np.where(act > FWD, TURN + turned, ARROW_NONE))
    if not world.robot.has_heading:
        # a compass robot: the arrow of its move's direction, drawn in that direction's slot
        heading = np.maximum(act, 0)
        code = act
    code = np.where(act < 0, ARROW_NONE, code)
    out = np.full((world.scenario.height, world.scenario.width, 4), ARROW_NONE, dtype=np.int64)
    xy = world.grid.free_cells[world.robot.cell[p]]
    out[xy[:, 1], xy[:, 0], heading] = code
    return out
