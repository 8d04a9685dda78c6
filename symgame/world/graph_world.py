"""The world tables of a general world graph (docs/semantics.md section 10.4).

The graph counterpart of `symgame.world.grid` (numbering and neighbours), of R's grid moves
in `symgame.world.graphs.robot_graph` and of the line-of-sight visibility of
`symgame.world.visibility`. It produces the very tables a grid world has, so every engine,
refinement and the cell tables read a graph world unchanged:

- `graph_index`: node ``i`` is free cell ``i`` (the cell ``(i, 0)`` of the scenario's
  ``N x 1`` strip); ``neighbours`` is the movers' adjacency padded to the largest degree
  (``(F, D)``, neighbours in increasing node order, -1 padding).
- `graph_robot`: R's move table (`RobotGraph`): actions are the edge labels in declaration
  order, ``succ[node, label]`` the labelled edge's target (-1: no such edge), edge ids
  ``node * L + label`` with ``L`` labels; R has no heading.
- `graph_visibility`: the visibility relation ``(F, F)``: explicit ``sees`` lists or the
  view shape of range ``r`` on the nodes' coordinates without occlusion, each node seeing
  itself, camera nodes seen from everywhere.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from symgame.model import Scenario, WorldGraph
from symgame.world.graphs import RobotGraph
from symgame.world.grid import GridIndex


def _graph(scenario: Scenario) -> WorldGraph:
    if scenario.graph is None:
        raise ValueError("this scenario has a grid, not a world graph")
    return scenario.graph


def graph_index(scenario: Scenario) -> GridIndex:
    """Return the node numbering of ``scenario``'s world graph with the movers' padded adjacency."""
    graph = _graph(scenario)
    n = graph.n_nodes
    adjacency: list[set[int]] = [set() for _ in range(n)]
    for i, j in graph.links:
        adjacency[i].add(j)
        adjacency[j].add(i)
    width = max(1, max(len(a) for a in adjacency))
    neighbours = np.full((n, width), -1, dtype=np.int64)
    for i, nbrs in enumerate(adjacency):
        row = sorted(nbrs)
        neighbours[i, :len(row)] = row
    free_cells = np.stack([np.arange(n), np.zeros(n, dtype=np.int64)], axis=1).astype(np.int64)
    index_of = np.arange(n, dtype=np.int64)[None, :]
    return GridIndex(n, 1, free_cells, index_of, neighbours)


def graph_robot(scenario: Scenario, grid: GridIndex) -> RobotGraph:
    """Return R's move table on ``scenario``'s world graph (labelled edges, no heading, slip as on grids)."""
    graph = _graph(scenario)
    n, L = graph.n_nodes, len(graph.labels)
    succ = np.full((n, L), -1, dtype=np.int64)
    for src, label, dst in graph.steps:
        succ[src, label] = dst
    cell = np.arange(n, dtype=np.int64)
    ok = succ >= 0
    fail = np.where(ok, cell[:, None], -1)
    edge = np.where(ok, cell[:, None] * L + np.arange(L, dtype=np.int64)[None, :], -1)
    goal = np.zeros(n, dtype=bool)
    goal[[grid.index(g) for g in scenario.robot.goals]] = True
    robot = scenario.robot
    return RobotGraph(graph.labels, succ, fail, np.ones(L, dtype=bool), edge, cell,
                      np.full(n, -1, dtype=np.int64), goal, grid.index(robot.start), n * L, robot.slip,
                      edge_width=L)


def graph_visibility(scenario: Scenario) -> sp.csr_array:
    """Return the bool ``(F, F)`` relation ``[R node, mover node]`` of ``scenario``'s world graph."""
    graph = _graph(scenario)
    n = graph.n_nodes
    if graph.sees is not None:
        seen = np.zeros((n, n), dtype=bool)
        for i, nodes in enumerate(graph.sees):
            seen[i, sorted(nodes)] = True
    else:
        xy = np.array(graph.coords, dtype=np.int64).reshape(n, 2)
        d = xy[None, :, :] - xy[:, None, :]
        dx, dy, r = np.abs(d[..., 0]), np.abs(d[..., 1]), scenario.view_range
        shape = scenario.view_shape.value
        if shape == "square":
            seen = np.maximum(dx, dy) <= r
        elif shape == "diamond":
            seen = dx + dy <= r
        else:
            seen = dx * dx + dy * dy <= r * r
    seen[np.arange(n), np.arange(n)] = True
    for cx, _ in scenario.cameras:
        seen[:, cx] = True
    out = sp.csr_array(seen)
    out.sort_indices()
    return out
