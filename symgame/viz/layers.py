"""What the pictures show: the game's values per cell and R's strategy (no drawing here, no matplotlib).

Both come from any engine's solve (docs/semantics.md sections 6 to 8). `value_map` gives the
game's lower value per R cell (best heading, every mover far away) from the engine's
`symgame.results.SolveResult.far_values` (asked for with ``SolveOptions.far_values``, read
by the engine's builder from its checker's values). `strategy_arrows` draws any engine's
strategy (`symgame.strategy.Strategy`): R's move per cell and heading at the observation
"no mover seen" (for the none and one-step refinements the memoryless strategy's table
there; for the others the controller's move where all its memories at that observation
agree).
"""

from __future__ import annotations

import numpy as np

from symgame.strategy import Strategy
from symgame.viz.frame import ARROW_NONE, TURN
from symgame.world import World
from symgame.world.graphs import FWD, LEFT


def value_map(world: World, far_values: np.ndarray) -> np.ndarray:
    """Return ``(height, width)``: per R cell the best over headings of ``far_values``, NaN where none.

    ``far_values`` is any engine's `symgame.results.SolveResult.far_values`: per R position,
    the game's lower value at its block with every mover far (NaN where unreached).
    """
    finite = np.where(np.isnan(far_values), -np.inf, far_values)
    v = np.full(world.grid.n_free, -np.inf)
    np.maximum.at(v, world.robot.cell, finite)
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
