"""R's shortest routes in its own world graph: the naive baseline (docs/semantics.md section 8).

The paper's "ignore the VC" strategy: R drives a shortest route to the goal in its world
graph as if there were no movers. It belongs to the world layer because it needs nothing
but R's world graph; every engine evaluates it on its own world POMDP.
"""

from __future__ import annotations

import numpy as np

from symgame.world import World


def naive_actions(world: World) -> np.ndarray:
    """Return the naive baseline's movement per R position: a shortest route ignoring movers.

    Distances to the goal are BFS distances in R's world graph (docs/semantics.md section 8).
    Ties are broken in the fixed order of ``world.robot.actions`` (fwd, left, right, or
    for a compass robot N, E, S, W: the first action that decreases the distance). Positions
    that cannot reach the goal, and goal positions, get ``left`` (a compass robot: its first
    enabled move); their choice does not matter for the value. Slip does not change the
    route: a slipped move is retried from the same position.
    """
    succ = world.robot.succ
    P = world.robot.n_positions
    dist = robot_distances(world)
    # default: a heading robot's ``left``; a compass robot's first enabled move (N, E, S, W)
    if world.robot.moving.all():
        enabled = succ >= 0
        action = np.where(enabled.any(axis=1), np.argmax(enabled, axis=1), 0).astype(np.int64)
    else:
        action = np.full(P, 1, dtype=np.int64)
    chosen = np.zeros(P, dtype=bool)
    for m in range(world.robot.n_actions):
        ok = succ[:, m] >= 0
        better = ok & ~chosen & (dist > 0) & (dist[np.where(ok, succ[:, m], 0)] == dist - 1)
        action[better] = m
        chosen |= better
    return action


def robot_distances(world: World) -> np.ndarray:
    """Return per R position the number of movements to a goal position ignoring movers (-1: none).

    BFS distances in R's world graph, the ones of the naive baseline and of the shield's
    progress rule (`symgame.explicit.shield`).
    """
    succ = world.robot.succ
    P = world.robot.n_positions
    dist = np.full(P, -1, dtype=np.int64)
    dist[world.robot.goal] = 0
    frontier = world.robot.goal.copy()
    level = 0
    # backward BFS, one layer per iteration: a position enters when a movement leads into the layer
    while frontier.any():
        level += 1
        into = np.zeros(P, dtype=bool)
        for m in range(world.robot.n_actions):
            ok = succ[:, m] >= 0
            into |= ok & frontier[np.where(ok, succ[:, m], 0)]
        new = into & (dist < 0)
        dist[new] = level
        frontier = new
    return dist
