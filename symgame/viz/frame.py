"""One picture of the world as an ``H x W x 3`` uint8 array, drawn with numpy alone.

This is the pixel layer of `symgame render`, of the animated runs of `symgame simulate`
and of the frames of `symgame.env.ScenarioEnv` (``render_mode="rgb_array"`` returns
`draw_frame`'s array as it is), so it must import without matplotlib. It draws the world
of docs/semantics.md sections 1-4 (grid, static obstacles, goal, cameras, regions, R's
pose, the movers) and optional layers: the cells visible from a pose (section 4, taken
from the world layer's visibility relation, never recomputed here), a value per cell (a
heat map), R's move per cell and heading (arrows), and what a controller's memory
believes about a hidden mover (section 7's blocks).

Geometry, which the pixel tests rely on: cell ``(x, y)`` is the square of ``cell_px``
pixels whose top-left pixel is ``(y * cell_px, x * cell_px)`` (row, column); heading ``N``
points up (towards row 0). Arrows: each cell has four slots, one per heading ``h``, centred
at ``centre + 0.25 * delta(h)`` (in cell units); the arrow of slot ``h`` points the way R
faces after the movement it takes there (``fwd``: along ``h``; ``left``/``right``: the
turned heading), from ``slot - 0.17 d`` to ``slot + 0.17 d``, with a head twice as wide
as the shaft on the tip's half.

Colours have distinct grey levels (free 255, view 220, goal 124, obstacle 45), so a
greyscale print still tells them apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symgame.model import Cell, Heading
from symgame.world import World

RGB = tuple[int, int, int]

FREE: RGB = (255, 255, 255)
GRID_LINE: RGB = (200, 200, 200)
OBSTACLE: RGB = (45, 45, 45)
GOAL: RGB = (70, 160, 80)
VIEW: RGB = (255, 222, 120)
NO_VALUE: RGB = (232, 232, 232)
CAMERA: RGB = (40, 90, 200)
REGION_EDGE: RGB = (90, 90, 90)
ROBOT: RGB = (215, 60, 30)
MOVER: RGB = (140, 50, 160)
BELIEF: RGB = (30, 120, 230)
ARROW_FWD: RGB = (0, 0, 0)
ARROW_TURN: RGB = (120, 120, 120)

ARROW_NONE = -1
"""`arrows` code of a slot without a move (unreachable or absorbing)."""
TURN = 4
"""`arrows` code ``d`` (0-3) is a forward move along heading ``d``; ``TURN + d`` a turn to heading ``d``."""

# the value ramp: dark violet -> teal -> yellow, luminance rising (about 35 -> 105 -> 220)
_RAMP_ANCHORS = np.array([[50, 20, 90], [30, 140, 140], [250, 230, 80]], dtype=np.float64)
VALUE_RAMP: np.ndarray = np.stack(
    [np.interp(np.linspace(0, 1, 256), [0, 0.5, 1], _RAMP_ANCHORS[:, k]) for k in range(3)], axis=1
).round().astype(np.uint8)
"""256 x 3 uint8 colours of values 0 .. 1 (shared with the colour bar of `symgame render`)."""

_DELTA = np.array([Heading(h).delta for h in range(4)], dtype=np.float64)  # (dx, dy) per heading


def default_cell_px(width: int, height: int) -> int:
    """Return a cell size in pixels that keeps the picture near 800 pixels wide (8 to 48)."""
    return int(np.clip(800 // max(width, height, 1), 8, 48))


def _uv(px: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the pixel-centre coordinates ``(u, v)`` of a tile in cell units (u: column, v: row)."""
    c = (np.arange(px) + 0.5) / px
    return np.meshgrid(c, c)


def _convex(px: int, corners: np.ndarray) -> np.ndarray:
    """Return the mask of the pixels of a tile inside the convex polygon ``corners`` ((k, 2): u, v)."""
    u, v = _uv(px)
    sides = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        sides.append((b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0]))
    s = np.stack(sides)
    return np.all(s >= 0, axis=0) | np.all(s <= 0, axis=0)


def _disc(px: int, r_out: float, r_in: float = -1.0) -> np.ndarray:
    u, v = _uv(px)
    d2 = (u - 0.5) ** 2 + (v - 0.5) ** 2
    return (d2 <= r_out ** 2) & (d2 > r_in ** 2 if r_in > 0 else True)


def robot_mask(px: int, heading: int) -> np.ndarray:
    """Return the tile mask of R's triangle pointing along ``heading``."""
    d = _DELTA[heading]
    n = np.array([-d[1], d[0]])
    c = np.array([0.5, 0.5])
    return _convex(px, np.array([c + 0.4 * d, c - 0.3 * d + 0.3 * n, c - 0.3 * d - 0.3 * n]))


def arrow_mask(px: int, slot: int, direction: int) -> np.ndarray:
    """Return the tile mask of the arrow in heading slot ``slot`` pointing along ``direction``."""
    d = _DELTA[direction]
    n = np.array([-d[1], d[0]])
    c = np.array([0.5, 0.5]) + 0.25 * _DELTA[slot]
    tail, neck, tip = c - 0.17 * d, c + 0.01 * d, c + 0.17 * d
    w_shaft, w_head = 0.04, 0.1
    shaft = _convex(px, np.array([tail + w_shaft * n, neck + w_shaft * n, neck - w_shaft * n, tail - w_shaft * n]))
    head = _convex(px, np.array([neck + w_head * n, tip, neck - w_head * n]))
    return shaft | head


def _camera_mask(px: int) -> np.ndarray:
    u, v = _uv(px)
    m = np.maximum(np.abs(u - 0.5), np.abs(v - 0.5))
    return (m <= 0.4) & (m > 0.3)


@dataclass(frozen=True)
class Pose:
    """R's pose for a picture: cell and heading (0-3, N E S W)."""

    x: int
    y: int
    heading: int


def draw_frame(world: World, *, cell_px: int | None = None, view: Pose | None = None,
               values: np.ndarray | None = None, value_range: tuple[float, float] = (0.0, 1.0),
               arrows: np.ndarray | None = None,
               robot: Pose | None = None, movers: tuple[Cell, ...] = (), mover_starts: bool = True,
               belief: np.ndarray | None = None, known: tuple[Cell, ...] = ()) -> np.ndarray:
    """Return the picture of ``world`` with the given layers as an ``(H*px, W*px, 3)`` uint8 array.

    ``view``: shade the cells where a mover would be visible from that pose (the world's
    visibility relation). ``values``: ``(height, width)`` floats in [0, 1], NaN where there is
    none, drawn as a heat map (`VALUE_RAMP` spread over ``value_range``). ``arrows``: ``(height, width, 4)`` codes per
    heading slot (`ARROW_NONE`, a heading ``d`` for a forward move, ``TURN + d`` for a turn
    to ``d``). ``robot``: R's pose (default: the scenario's start, unless ``view`` is given).
    ``movers``: true mover cells (discs); ``mover_starts``: rings on the movers' start cells.
    ``belief``: ``(height, width)`` bool, cells where a controller's memory says a hidden
    mover may be (dots); ``known``: cells where it knows a mover to be (rings).
    """
    s = world.scenario
    W, H = s.width, s.height
    px = cell_px or default_cell_px(W, H)
    img = np.empty((H * px, W * px, 3), dtype=np.uint8)
    tiles = img.reshape(H, px, W, px, 3).swapaxes(1, 2)  # (H, W, px, px, 3), a view of img

    def fill(ys: np.ndarray, xs: np.ndarray, mask: np.ndarray, colour) -> None:
        if ys.size == 0:
            return
        mi, mj = np.nonzero(mask)
        tiles[ys[:, None], xs[:, None], mi[None, :], mj[None, :]] = colour

    obstacle = world.grid.obstacle_mask
    base = np.empty((H, W, 3), dtype=np.uint8)
    base[:] = FREE
    if values is not None:
        v = np.asarray(values, dtype=np.float64)
        ok = np.isfinite(v)
        lo, hi = value_range
        scaled = (v[ok] - lo) / max(hi - lo, 1e-12)
        base[ok] = VALUE_RAMP[np.clip(np.round(scaled * 255), 0, 255).astype(np.int64)]
        base[~ok] = NO_VALUE
    if view is not None:
        p = int(world.view_of[world.grid.index((view.x, view.y)) * 4 + int(view.heading)])  # R's view row
        seen = np.zeros(world.grid.n_free, dtype=bool)
        seen[world.visible.indices[world.visible.indptr[p]:world.visible.indptr[p + 1]]] = True
        xy = world.grid.free_cells[seen]
        base[xy[:, 1], xy[:, 0]] = VIEW
    goals = np.array(sorted(s.robot.goals), dtype=np.int64).reshape(-1, 2)
    base[goals[:, 1], goals[:, 0]] = GOAL
    base[obstacle] = OBSTACLE
    tiles[:] = base[:, :, None, None, :]

    # grid lines on the top and left edge of every tile, and the picture's right and bottom edge
    tiles[:, :, 0, :, :] = GRID_LINE
    tiles[:, :, :, 0, :] = GRID_LINE
    img[-1, :, :] = GRID_LINE
    img[:, -1, :] = GRID_LINE

    if s.regions:
        label = np.full((H, W), -1, dtype=np.int64)
        for k, region in enumerate(s.regions):
            cells = np.array(sorted(region.cells), dtype=np.int64).reshape(-1, 2)
            label[cells[:, 1], cells[:, 0]] = k
        free = ~obstacle
        # a thick line where two free neighbours lie in different regions (or one in none)
        ys, xs = np.nonzero(free[:, 1:] & free[:, :-1] & (label[:, 1:] != label[:, :-1]))
        tiles[ys, xs + 1, :, :2, :] = REGION_EDGE
        ys, xs = np.nonzero(free[1:, :] & free[:-1, :] & (label[1:, :] != label[:-1, :]))
        tiles[ys + 1, xs, :2, :, :] = REGION_EDGE

    if s.cameras:
        cams = np.array(sorted(s.cameras), dtype=np.int64)
        fill(cams[:, 1], cams[:, 0], _camera_mask(px), CAMERA)

    if arrows is not None:
        codes = np.asarray(arrows)
        for slot in range(4):
            for code in range(2 * TURN):
                ys, xs = np.nonzero(codes[:, :, slot] == code)
                colour = ARROW_FWD if code < TURN else ARROW_TURN
                fill(ys, xs, arrow_mask(px, slot, code % TURN), colour)

    if belief is not None:
        ys, xs = np.nonzero(np.asarray(belief, dtype=bool) & ~obstacle)
        fill(ys, xs, _disc(px, 0.13), BELIEF)
    if known:
        k = np.array(known, dtype=np.int64).reshape(-1, 2)
        fill(k[:, 1], k[:, 0], _disc(px, 0.45, 0.36), BELIEF)
    if mover_starts:
        st = np.array([m.start for m in s.movers], dtype=np.int64).reshape(-1, 2)
        fill(st[:, 1], st[:, 0], _disc(px, 0.33, 0.24), MOVER)
    if movers:
        mv = np.array(movers, dtype=np.int64).reshape(-1, 2)
        fill(mv[:, 1], mv[:, 0], _disc(px, 0.3), MOVER)
    pose = robot if robot is not None else view
    if pose is None:
        pose = Pose(s.robot.start[0], s.robot.start[1], int(s.robot.heading))
    fill(np.array([pose.y]), np.array([pose.x]), robot_mask(px, pose.heading), ROBOT)
    return img


def cell_pixel(cell_px: int, x: int, y: int, u: float = 0.5, v: float = 0.5) -> tuple[int, int]:
    """Return the ``(row, column)`` of the pixel at cell-relative position ``(u, v)`` of cell ``(x, y)``."""
    return int(y * cell_px + v * cell_px), int(x * cell_px + u * cell_px)
