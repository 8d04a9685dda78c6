"""Tests of the visibility relation (SEMANTICS.md section 4).

Independent oracles: hand-worked segments, an exact Liang-Barsky clipping of the segment
against each open square with `fractions.Fraction`, and the scalar reference
`is_visible` compared pair by pair with the vectorised `visibility`.
"""

from __future__ import annotations

import random
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings

from strategies import visibility_scenarios
from symgame.model import Cell, Heading, Mover, Robot, Scenario
from symgame.world import (
    WorldError,
    blocking_offsets,
    grid_index,
    is_visible,
    line_of_sight,
    visibility,
)


def make_scenario(
    width: int,
    height: int,
    obstacles: set[Cell] | frozenset[Cell] = frozenset(),
    view_range: int = 3,
    cameras: set[Cell] | frozenset[Cell] = frozenset(),
) -> Scenario:
    """Return a scenario whose robot and mover sit on the first free cell."""
    free = [(x, y) for y in range(height) for x in range(width) if (x, y) not in obstacles]
    start = free[0]
    return Scenario(
        width=width,
        height=height,
        obstacles=frozenset(obstacles),
        robot=Robot(start=start, heading=Heading.E, goals=frozenset({free[-1]})),
        movers=(Mover("vc", free[-1]),),
        view_range=view_range,
        cameras=frozenset(cameras),
    )


# --- an independent exact oracle: Liang-Barsky clipping with Fractions ------------------


def segment_meets_open_square(p: Cell, c: Cell, q: Cell) -> bool:
    """Return whether the closed segment p-c meets the open unit square centred on q.

    Liang-Barsky: the segment is P(t) = p + t (c - p), t in [0, 1] (closed bounds); each
    side of the open square gives a strict bound on t. The intersection is non-empty iff
    the largest lower bound is below the smallest upper bound (equal only if both closed).
    """
    half = Fraction(1, 2)
    d = (c[0] - p[0], c[1] - p[1])
    lo, lo_closed = Fraction(0), True
    hi, hi_closed = Fraction(1), True
    for axis in (0, 1):
        # Strict constraints: p_k t < q_k for the two sides on this axis.
        for pk, qk in (
            (-d[axis], p[axis] - (q[axis] - half)),  # x(t) > q.x - 1/2
            (d[axis], (q[axis] + half) - p[axis]),  # x(t) < q.x + 1/2
        ):
            if pk == 0:
                if qk <= 0:
                    return False
                continue
            bound = Fraction(qk) / pk
            if pk < 0:  # t > bound
                if bound >= lo:
                    lo, lo_closed = bound, False
            elif bound <= hi:  # t < bound
                hi, hi_closed = bound, False
    return lo < hi or (lo == hi and lo_closed and hi_closed)


def oracle_line_of_sight(scenario: Scenario, p: Cell, c: Cell) -> bool:
    """Return whether no obstacle other than the end cells meets the segment (Liang-Barsky)."""
    return not any(
        segment_meets_open_square(p, c, o) for o in scenario.obstacles if o not in (p, c)
    )


def test_oracle_itself_on_hand_cases() -> None:
    # The oracle must be right before it judges anything: (0,0)-(2,2) passes through the
    # centre of (1,1) and only through the corner (1/2, 1/2) of (1,0).
    assert segment_meets_open_square((0, 0), (2, 2), (1, 1))
    assert not segment_meets_open_square((0, 0), (2, 2), (1, 0))
    # A horizontal segment runs along y = 0, inside row 0's squares and on no other row.
    assert segment_meets_open_square((0, 0), (3, 0), (2, 0))
    assert not segment_meets_open_square((0, 0), (3, 0), (1, 1))
    # The closed segment includes its end point: the end cell's own square is met.
    assert segment_meets_open_square((0, 0), (3, 0), (3, 0))
    assert not segment_meets_open_square((0, 0), (3, 0), (4, 0))


# --- blocking_offsets by hand -----------------------------------------------------------


def test_corner_touch_does_not_block() -> None:
    # (0,0) -> (2,2) runs along y = x. The square of (1,0) is (1/2,3/2) x (-1/2,1/2): the
    # line meets its closure only at the corner (1/2, 1/2), so (1,0) does not block; the
    # same for (0,1), (2,1), (1,2). It passes through the centre of (1,1), which blocks.
    assert blocking_offsets(2, 2) == ((1, 1),)
    # (0,0) -> (1,1): only the common corner (1/2,1/2) of (1,0) and (0,1) is touched.
    assert blocking_offsets(1, 1) == ()
    s = make_scenario(3, 3, {(1, 0), (0, 1)})
    assert line_of_sight(s, (0, 0), (1, 1))
    assert line_of_sight(s, (0, 0), (2, 2))
    assert not line_of_sight(make_scenario(3, 3, {(1, 1)}), (0, 0), (2, 2))


def test_interior_blocks() -> None:
    # (0,0) -> (2,1): at x = 1 the segment is at y = 1/2, the edge between (1,0) and (1,1);
    # just before x = 1 it is inside (1,0)'s square (y < 1/2), just after inside (1,1)'s.
    assert set(blocking_offsets(2, 1)) == {(1, 0), (1, 1)}
    assert not line_of_sight(make_scenario(3, 2, {(1, 1)}), (0, 0), (2, 1))
    assert not line_of_sight(make_scenario(3, 2, {(1, 0)}), (0, 0), (2, 1))


def test_horizontal_and_vertical() -> None:
    # Along a row or column every cell strictly between the ends is crossed through its
    # centre; the neighbouring rows/columns are at distance 1/2 (boundary only).
    assert set(blocking_offsets(3, 0)) == {(1, 0), (2, 0)}
    assert set(blocking_offsets(-3, 0)) == {(-1, 0), (-2, 0)}
    assert set(blocking_offsets(0, 2)) == {(0, 1)}
    assert set(blocking_offsets(0, -2)) == {(0, -1)}
    assert blocking_offsets(1, 0) == ()
    assert blocking_offsets(0, 0) == ()
    s = make_scenario(4, 2, {(2, 1)})
    assert line_of_sight(s, (0, 0), (3, 0))  # wall in the row below only touches the edge
    assert not line_of_sight(make_scenario(4, 2, {(2, 0)}), (0, 0), (3, 0))


def test_diagonal() -> None:
    # y = x and y = -x pass through the centres of the diagonal cells only.
    assert set(blocking_offsets(3, 3)) == {(1, 1), (2, 2)}
    assert set(blocking_offsets(-3, 3)) == {(-1, 1), (-2, 2)}
    assert set(blocking_offsets(3, -3)) == {(1, -1), (2, -2)}


def test_knight_like() -> None:
    # (0,0) -> (1,3): x = y / 3. Row y=1 (y in (1/2,3/2)) has x in (1/6, 1/2): inside (0,1)
    # only. Row y=2 (y in (3/2,5/2)) has x in (1/2, 5/6): inside (1,2) only. At y = 3/2,
    # x = 1/2 exactly: the common corner of (0,1), (1,1), (0,2), (1,2), so (1,1) and (0,2)
    # are only touched at a corner and do not block.
    assert set(blocking_offsets(1, 3)) == {(0, 1), (1, 2)}
    assert set(blocking_offsets(3, 1)) == {(1, 0), (2, 1)}
    # (0,0) -> (1,2): x = y/2 is at x = 1/4 on the edge y = 1/2 and x = 3/4 on y = 3/2, so
    # it crosses (0,1) and (1,1) through their interiors.
    assert set(blocking_offsets(1, 2)) == {(0, 1), (1, 1)}


@pytest.mark.parametrize("r", [5])
def test_blocking_offsets_against_liang_barsky(r: int) -> None:
    # Every offset up to range r; candidate blockers in a window one cell wider, so a
    # blocker outside the bounding box would be caught too.
    for dx in range(-r, r + 1):
        for dy in range(-r, r + 1):
            expected = {
                (qx, qy)
                for qx in range(-r - 1, r + 2)
                for qy in range(-r - 1, r + 2)
                if (qx, qy) not in ((0, 0), (dx, dy))
                and segment_meets_open_square((0, 0), (dx, dy), (qx, qy))
            }
            got = blocking_offsets(dx, dy)
            assert set(got) == expected, (dx, dy)
            assert len(got) == len(set(got))


def test_blocking_offsets_reverse_symmetry() -> None:
    # The segment from c back to p is the same set of points: B(-d) = B(d) - d.
    for dx in range(-5, 6):
        for dy in range(-5, 6):
            forward = {(qx - dx, qy - dy) for qx, qy in blocking_offsets(dx, dy)}
            assert forward == set(blocking_offsets(-dx, -dy))


# --- scalar visibility ------------------------------------------------------------------


def test_range_is_l_infinity() -> None:
    s = make_scenario(9, 9, view_range=3)
    assert is_visible(s, (4, 4), (7, 7))  # |dx| = |dy| = 3: corner of the window
    assert is_visible(s, (4, 4), (1, 7))
    assert not is_visible(s, (4, 4), (8, 4))  # 4 > r
    assert not is_visible(s, (4, 4), (5, 8))


def test_own_cell_always_visible() -> None:
    for r in range(0, 3):
        s = make_scenario(3, 3, {(1, 0), (0, 1), (1, 1)}, view_range=r)
        assert is_visible(s, (0, 0), (0, 0))
        vis = visibility(s, grid_index(s)).toarray()
        assert np.all(np.diag(vis))


def test_range_zero_sees_only_own_cell() -> None:
    s = make_scenario(4, 4, view_range=0)
    vis = visibility(s, grid_index(s)).toarray()
    assert np.array_equal(vis, np.eye(16, dtype=bool))


def test_cameras_visible_everywhere() -> None:
    # A wall across column 3 of a 9x3 grid; camera at (8, 1), far beyond range 1 and
    # behind the wall from (0, 0).
    wall = {(3, 0), (3, 1), (3, 2)}
    s = make_scenario(9, 3, wall, view_range=1, cameras={(8, 1)})
    g = grid_index(s)
    assert is_visible(s, (0, 0), (8, 1))
    assert not is_visible(s, (0, 0), (8, 0))
    assert not is_visible(s, (2, 1), (4, 1))  # in range but behind the wall
    vis = visibility(s, g).toarray()
    assert np.all(vis[:, g.index((8, 1))])
    # Cameras make the camera's cell visible, not the camera's surroundings.
    assert not vis[g.index((0, 0)), g.index((8, 0))]


def test_is_visible_rejects_obstacles_and_off_grid() -> None:
    s = make_scenario(3, 3, {(1, 1)})
    with pytest.raises(WorldError, match=r"\(1, 1\)"):
        is_visible(s, (1, 1), (0, 0))
    with pytest.raises(WorldError, match=r"\(5, 0\)"):
        is_visible(s, (0, 0), (5, 0))


def test_line_of_sight_against_oracle_random() -> None:
    rng = random.Random(7)
    for _ in range(40):
        w, h = rng.randint(1, 9), rng.randint(1, 9)
        cells = [(x, y) for y in range(h) for x in range(w)]
        obstacles = {c for c in cells if rng.random() < 0.3}
        free = [c for c in cells if c not in obstacles]
        if not free:
            continue
        s = make_scenario(w, h, obstacles)
        for p in free:
            for c in free:
                assert line_of_sight(s, p, c) == oracle_line_of_sight(s, p, c), (p, c)


# --- vectorised visibility against the scalar reference ---------------------------------


def scalar_matrix(s: Scenario) -> np.ndarray:
    g = grid_index(s)
    cells = [g.cell(i) for i in range(g.n_free)]
    return np.array([[is_visible(s, p, c) for c in cells] for p in cells], dtype=bool)


@settings(max_examples=150, deadline=None)
@given(visibility_scenarios())
def test_visibility_matches_scalar(s: Scenario) -> None:
    g = grid_index(s)
    vis = visibility(s, g)
    assert vis.dtype == bool and vis.shape == (g.n_free, g.n_free)
    assert np.array_equal(vis.toarray(), scalar_matrix(s))


@settings(max_examples=60, deadline=None)
@given(visibility_scenarios())
def test_visibility_symmetric_without_cameras(s: Scenario) -> None:
    s = make_scenario(s.width, s.height, s.obstacles, view_range=s.view_range)
    vis = visibility(s, grid_index(s)).toarray()
    assert np.array_equal(vis, vis.T)


@pytest.mark.parametrize("seed", range(20))
def test_visibility_matches_scalar_full_8x8(seed: int) -> None:
    # Hypothesis favours small grids; this sweep always uses full 8x8 maps.
    rng = random.Random(seed)
    cells = [(x, y) for y in range(8) for x in range(8)]
    obstacles = {c for c in cells[1:] if rng.random() < 0.25}
    free = [c for c in cells if c not in obstacles]
    cameras = set(rng.sample(free, rng.randint(0, 2)))
    s = make_scenario(8, 8, obstacles, view_range=seed % 5, cameras=cameras)
    assert np.array_equal(visibility(s, grid_index(s)).toarray(), scalar_matrix(s))


def random_scenario(size: int, density: float, r: int, seed: int) -> Scenario:
    rng = np.random.default_rng(seed)
    mask = rng.random((size, size)) < density
    mask[0, 0] = False
    ys, xs = np.nonzero(mask)
    obstacles = frozenset(zip(xs.tolist(), ys.tolist()))
    return make_scenario(size, size, obstacles, view_range=r)


def test_visibility_60x60_sampled_against_scalar() -> None:
    s = random_scenario(60, 0.05, 3, seed=1)
    g = grid_index(s)
    vis = visibility(s, g)
    rng = random.Random(3)
    # Every visible pair is in range; a sample of robot cells is checked exhaustively
    # against the scalar reference over its whole window.
    rows, cols = vis.nonzero()
    cheb = np.abs(g.free_cells[rows] - g.free_cells[cols]).max(axis=1)
    assert cheb.max() <= 3
    dense = vis.toarray()
    for i in rng.sample(range(g.n_free), 200):
        p = g.cell(i)
        for dx in range(-4, 5):
            for dy in range(-4, 5):
                c = (p[0] + dx, p[1] + dy)
                if s.is_free(c):
                    assert dense[i, g.index(c)] == is_visible(s, p, c), (p, c)
