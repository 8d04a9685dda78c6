"""Tests of grid indexing and the world graphs of R and the VCs (SEMANTICS.md sections 1-2).

Expected values are worked out by hand on tiny grids or recomputed independently (a plain
Python breadth-first search, the model's own `Scenario.is_free`).
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symgame.model import Cell, Heading, Mover, Robot, Scenario
from symgame.world import (
    MOVEMENTS,
    WorldError,
    build_world,
    grid_index,
    mover_graph,
    robot_graph,
)

N, E, S, W = Heading.N, Heading.E, Heading.S, Heading.W


def make_scenario(
    width: int,
    height: int,
    obstacles: set[Cell] | frozenset[Cell] = frozenset(),
    start: Cell | None = None,
    heading: Heading = Heading.E,
    goals: set[Cell] | None = None,
    movers: tuple[Cell, ...] | None = None,
) -> Scenario:
    free = [(x, y) for y in range(height) for x in range(width) if (x, y) not in obstacles]
    return Scenario(
        width=width,
        height=height,
        obstacles=frozenset(obstacles),
        robot=Robot(
            start=start if start is not None else free[0],
            heading=heading,
            goals=frozenset(goals if goals is not None else {free[-1]}),
        ),
        movers=tuple(
            Mover(f"vc{k}", c) for k, c in enumerate(movers if movers is not None else (free[-1],))
        ),
        view_range=1,
    )


# The 3x3 grid with an obstacle in the centre:
#   (0,0) (1,0) (2,0)
#   (0,1)  ###  (2,1)
#   (0,2) (1,2) (2,2)
RING = make_scenario(3, 3, {(1, 1)}, start=(0, 0), heading=E, goals={(2, 2)}, movers=((2, 2),))


# --- grid indexing ----------------------------------------------------------------------


def test_free_cells_row_major() -> None:
    g = grid_index(RING)
    expected = [(0, 0), (1, 0), (2, 0), (0, 1), (2, 1), (0, 2), (1, 2), (2, 2)]
    assert g.n_free == 8
    assert [tuple(c) for c in g.free_cells.tolist()] == expected
    assert g.free_cells.dtype == np.int64 and g.index_of.dtype == np.int64
    for i, c in enumerate(expected):
        assert g.index(c) == i and g.cell(i) == c and g.index_of[c[1], c[0]] == i
    assert g.index_of[1, 1] == -1


def test_grid_index_non_square_orientation() -> None:
    # 3 columns, 2 rows: index_of is (height, width) = (2, 3), indexed [y, x].
    g = grid_index(make_scenario(3, 2, {(2, 0)}))
    assert g.index_of.shape == (2, 3)
    assert g.index_of.tolist() == [[0, 1, -1], [2, 3, 4]]


def test_index_errors() -> None:
    g = grid_index(RING)
    with pytest.raises(WorldError, match=r"\(1, 1\).*obstacle"):
        g.index((1, 1))
    with pytest.raises(WorldError, match=r"\(3, 0\).*off the grid"):
        g.index((3, 0))
    with pytest.raises(WorldError, match=r"\(0, -1\)"):
        g.index((0, -1))
    with pytest.raises(WorldError, match="8"):
        g.cell(8)


def test_neighbours_by_hand() -> None:
    g = grid_index(RING)
    i = g.index

    def nb(c: Cell) -> list[Cell | None]:
        return [None if k < 0 else g.cell(int(k)) for k in g.neighbours[i(c)]]

    # Order N, E, S, W.
    assert nb((0, 0)) == [None, (1, 0), (0, 1), None]
    assert nb((1, 0)) == [None, (2, 0), None, (0, 0)]  # S is the obstacle
    assert nb((2, 1)) == [(2, 0), None, (2, 2), None]  # W is the obstacle, E off grid
    assert nb((1, 2)) == [None, (2, 2), None, (0, 2)]


# --- R's world graph --------------------------------------------------------------------


def pos(grid, cell: Cell, h: Heading) -> int:
    return grid.index(cell) * 4 + int(h)


def test_robot_positions_layout() -> None:
    g = grid_index(RING)
    rg = robot_graph(RING, g)
    assert MOVEMENTS == ("fwd", "left", "right")
    assert rg.n_positions == 32 and rg.succ.shape == (32, 3)
    assert rg.cell.tolist() == [c for c in range(8) for _ in range(4)]
    assert rg.heading.tolist() == [0, 1, 2, 3] * 8
    assert rg.initial == pos(g, (0, 0), E)
    assert np.flatnonzero(rg.goal).tolist() == [pos(g, (2, 2), h) for h in (N, E, S, W)]


def test_robot_forward_by_hand() -> None:
    g = grid_index(RING)
    succ = robot_graph(RING, g).succ
    fwd = {
        # (cell, heading): expected cell ahead or None (off grid / obstacle)
        ((0, 0), N): None,
        ((0, 0), E): (1, 0),
        ((0, 0), S): (0, 1),
        ((0, 0), W): None,
        ((1, 0), S): None,  # into the obstacle
        ((1, 0), E): (2, 0),
        ((0, 1), E): None,  # into the obstacle
        ((0, 1), N): (0, 0),
        ((0, 1), S): (0, 2),
        ((2, 1), W): None,  # into the obstacle
        ((2, 1), E): None,  # off the grid
        ((2, 2), S): None,
        ((2, 2), W): (1, 2),
        ((1, 2), N): None,  # into the obstacle
    }
    for (cell, h), ahead in fwd.items():
        expected = -1 if ahead is None else pos(g, ahead, h)
        assert succ[pos(g, cell, h), 0] == expected, (cell, h)


def test_robot_turns() -> None:
    g = grid_index(RING)
    succ = robot_graph(RING, g).succ
    left = {N: W, W: S, S: E, E: N}
    right = {N: E, E: S, S: W, W: N}
    for c in range(g.n_free):
        cell = g.cell(c)
        for h in Heading:
            p = pos(g, cell, h)
            assert succ[p, 1] == pos(g, cell, left[h])
            assert succ[p, 2] == pos(g, cell, right[h])
    assert np.all(succ[:, 1:] >= 0)  # turning is always enabled


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_robot_forward_matches_model(data: st.DataObject) -> None:
    w, h = data.draw(st.integers(1, 6)), data.draw(st.integers(1, 6))
    cells = [(x, y) for y in range(h) for x in range(w)]
    obstacles = set(data.draw(st.lists(st.sampled_from(cells), max_size=len(cells))))
    obstacles.discard((0, 0))
    s = make_scenario(w, h, obstacles)
    g = grid_index(s)
    succ = robot_graph(s, g).succ
    for p in range(4 * g.n_free):
        (x, y), hd = g.cell(p // 4), Heading(p % 4)
        ahead = (x + hd.delta[0], y + hd.delta[1])
        expected = pos(g, ahead, hd) if s.is_free(ahead) else -1
        assert succ[p, 0] == expected


# --- the VCs' world graph ---------------------------------------------------------------


def test_mover_transition_ring() -> None:
    g = grid_index(RING)
    mg = mover_graph(RING, g)
    t = mg.transition.toarray()
    assert mg.transition.dtype == np.float64 and t.shape == (8, 8)
    # On the ring every cell has exactly 2 free neighbours: 1/2 each, no self-loops.
    assert mg.degree.tolist() == [2] * 8
    assert np.allclose(t.sum(axis=1), 1.0)
    assert np.all(np.diag(t) == 0)
    assert t[g.index((0, 0)), g.index((1, 0))] == 0.5
    assert t[g.index((0, 0)), g.index((0, 1))] == 0.5
    assert mg.initial == (g.index((2, 2)),)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_mover_transition_uniform_over_free_neighbours(data: st.DataObject) -> None:
    w, h = data.draw(st.integers(1, 6)), data.draw(st.integers(1, 6))
    cells = [(x, y) for y in range(h) for x in range(w)]
    obstacles = set(data.draw(st.lists(st.sampled_from(cells), max_size=len(cells))))
    obstacles.discard((0, 0))
    s = make_scenario(w, h, obstacles)
    g = grid_index(s)
    mg = mover_graph(s, g)
    t = mg.transition.toarray()
    assert np.allclose(t.sum(axis=1), 1.0)
    for i in range(g.n_free):
        x, y = g.cell(i)
        nbrs = [c for c in ((x, y - 1), (x + 1, y), (x, y + 1), (x - 1, y)) if s.is_free(c)]
        assert mg.degree[i] == len(nbrs)
        expected = np.zeros(g.n_free)
        if nbrs:
            for c in nbrs:
                expected[g.index(c)] = 1.0 / len(nbrs)
        else:
            expected[i] = 1.0  # isolated: stays put
        assert np.array_equal(t[i], expected), (x, y)


def test_isolated_cells_self_loop() -> None:
    # 3x1 with the middle blocked: both end cells are isolated.
    s = make_scenario(3, 1, {(1, 0)}, start=(0, 0), goals={(2, 0)}, movers=((2, 0), (0, 0)))
    mg = mover_graph(s, grid_index(s))
    assert mg.degree.tolist() == [0, 0]
    assert mg.transition.toarray().tolist() == [[1.0, 0.0], [0.0, 1.0]]
    assert mg.initial == (1, 0)
    assert mg.distances().tolist() == [[0, -1], [-1, 0]]
    assert mg.diameter() == 0


def test_distances_ring_by_hand() -> None:
    g = grid_index(RING)
    mg = mover_graph(RING, g)
    d = mg.distances()
    i = g.index
    assert d[i((0, 0)), i((2, 2))] == 4  # half way round the ring of 8 cells
    assert d[i((0, 0)), i((2, 0))] == 2  # around the top, not through the obstacle
    assert d[i((1, 0)), i((1, 2))] == 4  # opposite edge midpoints
    assert d[i((2, 1)), i((2, 1))] == 0
    assert mg.diameter() == 4
    assert np.array_equal(d, d.T)


def test_distances_empty_grid_manhattan() -> None:
    s = make_scenario(5, 3)
    g = grid_index(s)
    mg = mover_graph(s, g)
    cells = g.free_cells
    manhattan = np.abs(cells[:, None, :] - cells[None, :, :]).sum(axis=2)
    assert np.array_equal(mg.distances(), manhattan)
    assert mg.diameter() == 5 + 3 - 2


def bfs_distances(s: Scenario, g) -> np.ndarray:
    out = np.full((g.n_free, g.n_free), -1, dtype=np.int64)
    for src in range(g.n_free):
        out[src, src] = 0
        queue = deque([g.cell(src)])
        while queue:
            x, y = queue.popleft()
            for c in ((x, y - 1), (x + 1, y), (x, y + 1), (x - 1, y)):
                if s.is_free(c) and out[src, g.index(c)] < 0:
                    out[src, g.index(c)] = out[src, g.index((x, y))] + 1
                    queue.append(c)
    return out


@settings(max_examples=50, deadline=None)
@given(st.data())
def test_distances_match_python_bfs(data: st.DataObject) -> None:
    w, h = data.draw(st.integers(1, 7)), data.draw(st.integers(1, 7))
    cells = [(x, y) for y in range(h) for x in range(w)]
    obstacles = set(data.draw(st.lists(st.sampled_from(cells), max_size=len(cells))))
    obstacles.discard((0, 0))
    s = make_scenario(w, h, obstacles)
    g = grid_index(s)
    mg = mover_graph(s, g)
    expected = bfs_distances(s, g)
    assert np.array_equal(mg.distances(), expected)
    assert mg.diameter() == expected.max()


def test_build_world_consistent() -> None:
    world = build_world(RING)
    assert world.scenario is RING
    assert world.grid.n_free == 8
    assert world.robot.n_positions == 32
    assert world.mover.transition.shape == (8, 8)
    assert world.visible.shape == (8, 8) and world.visible.dtype == bool


def test_start_on_obstacle_rejected() -> None:
    s = make_scenario(3, 3, {(1, 1)}, start=(1, 1))
    with pytest.raises(WorldError, match="obstacle"):
        build_world(s)


# -- the world tables every engine reads (issue 10) ------------------------------------


@pytest.mark.parametrize("name", ["tiny_3x3.sg", "sc2_cross.sg", "sc4_rooms.sg"])
def test_move_tables_agree_with_the_transition_matrix(name):
    """The flat move table, `MoverGraph.steps` and the transition matrix are one distribution."""
    import lang
    from symgame.world import build_world

    world = build_world(lang.load_file(Path(__file__).resolve().parent.parent / "examples" / name))
    mg, F = world.mover, world.grid.n_free
    flat = sp.csr_array((mg.move_prob, (mg.move_src, mg.move_dst)), shape=(F, F)).toarray()
    np.testing.assert_array_equal(flat, mg.transition.toarray())
    rows, new, prob = mg.steps(np.arange(F))
    stepped = sp.csr_array((prob, (rows, new)), shape=(F, F)).toarray()
    np.testing.assert_array_equal(stepped, mg.transition.toarray())
    np.testing.assert_array_equal(mg.stuck, mg.transition.diagonal() == 1.0)
    # R's forward table: every enabled fwd keeps the heading and lands on `ahead`
    e, p, q = world.robot.forward_edges()
    np.testing.assert_array_equal(world.robot.succ[e, 0], q * 4 + e % 4)
    assert np.all(world.robot.succ[world.robot.ahead < 0, 0] == -1)
    assert np.all(p == world.robot.cell[e])


def test_memoryless_refinements():
    from symgame.model import Refinement

    assert {r for r in Refinement if r.memoryless} == {Refinement.NONE, Refinement.ONE_STEP}


def test_only_the_world_reads_grid_neighbours():
    """docs/architecture.md: movement rules come from the world tables, not from the grid."""
    pkg = Path(__file__).resolve().parent.parent / "symgame"
    readers = sorted(str(f.relative_to(pkg)) for f in pkg.rglob("*.py")
                     if ".neighbours" in f.read_text() and f.parent.name != "world")
    assert readers == []
