"""Test helper: a grid scenario written as a general world graph (docs/semantics.md section 10.4).

`grid_as_graph` turns a grid scenario with a compass robot into the equivalent graph
scenario: nodes = the free cells in row-major order (named ``c<x>_<y>``, at their
coordinates), mover links = the 4-neighbour pairs, R's edges = the moves ``N``, ``E``,
``S``, ``W`` to free neighbours, visibility = the grid's line-of-sight relation written as
explicit ``sees`` lists. Both must give the same values.
"""

from __future__ import annotations

import dataclasses

from symgame.model import Heading, Movement, Region, Robot, Scenario, WorldGraph
from symgame.world import build_world


def grid_as_graph(scenario: Scenario) -> Scenario:
    """Return ``scenario`` (a grid with a compass robot, ``fov 360``) as a graph scenario."""
    assert scenario.graph is None and scenario.robot.movement is Movement.COMPASS and scenario.fov == 360
    world = build_world(scenario)
    grid = world.grid
    xy = [tuple(int(v) for v in c) for c in grid.free_cells]
    n = len(xy)
    names = tuple(f"c{x}_{y}" for x, y in xy)
    links = sorted({(min(i, int(j)), max(i, int(j))) for i in range(n) for j in grid.neighbours[i] if j >= 0})
    steps = tuple((i, d, int(grid.neighbours[i, d])) for i in range(n) for d in range(4) if grid.neighbours[i, d] >= 0)
    vis = world.visible.tocsr()
    sees = tuple(frozenset(int(c) for c in vis.indices[vis.indptr[i]:vis.indptr[i + 1]]) for i in range(n))
    graph = WorldGraph(names, tuple(xy), tuple(links), ("N", "E", "S", "W"), steps, sees)

    def node(cell):
        return (grid.index(cell), 0)

    robot = scenario.robot
    movers = tuple(dataclasses.replace(m, start=node(m.start), target=None if m.target is None else node(m.target))
                   for m in scenario.movers)
    regions = tuple(Region(r.name, frozenset(node(c) for c in r.cells if scenario.is_free(c)))
                    for r in scenario.regions)
    return dataclasses.replace(
        scenario, width=n, height=1, obstacles=frozenset(), graph=graph, view_range=3,  # unused: `sees` is explicit
        robot=Robot(node(robot.start), Heading.E, frozenset(node(g) for g in robot.goals), robot.name,
                    Movement.GRAPH, robot.slip),
        movers=movers, cameras=frozenset(node(c) for c in scenario.cameras), regions=regions)


def compass(scenario: Scenario) -> Scenario:
    """Return ``scenario`` with a compass robot (same start, goals and slip)."""
    return dataclasses.replace(scenario, robot=dataclasses.replace(scenario.robot, movement=Movement.COMPASS))


__all__ = ["compass", "grid_as_graph"]
