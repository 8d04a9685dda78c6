"""RGB frames of a world state, drawn with numpy only (for ``render_mode="rgb_array"``).

A small stand-in drawing in the MiniGrid style: one square tile per cell with a thin grid
line, grey walls for static obstacles, a green goal, the cells R sees now lightened
(docs/semantics.md section 4), movers as discs (pale when R does not see them) and R as a
triangle pointing along its heading (section 1: N is towards row 0).
"""

from __future__ import annotations

import numpy as np

TILE = 24
"""Side of one cell in pixels."""

_FLOOR = np.array([30, 30, 30], np.uint8)
_SEEN = np.array([80, 80, 80], np.uint8)
_WALL = np.array([128, 128, 128], np.uint8)
_GOAL = np.array([40, 160, 60], np.uint8)
_LINE = np.array([0, 0, 0], np.uint8)
_ROBOT = np.array([220, 40, 40], np.uint8)
_MOVER = np.array([60, 120, 230], np.uint8)
_MOVER_HIDDEN = np.array([50, 70, 110], np.uint8)

# tile-local pixel centres in [0, 1]
_U = (np.arange(TILE) + 0.5) / TILE
_X, _Y = np.meshgrid(_U, _U)


def _triangle(heading: int) -> np.ndarray:
    """Return the tile mask of R's triangle for heading ``heading`` (0 N, 1 E, 2 S, 3 W)."""
    # the east-pointing triangle (0.15, 0.2), (0.15, 0.8), (0.85, 0.5), rotated to the heading
    x, y = _X - 0.5, _Y - 0.5
    k = (heading - 1) % 4  # quarter turns clockwise from E
    for _ in range(k):
        x, y = y, -x  # rotate the sampling point anticlockwise = the shape clockwise
    return (x >= -0.35) & (np.abs(y) <= 0.3 * (0.35 - x) / 0.7)


_DISC = (_X - 0.5) ** 2 + (_Y - 0.5) ** 2 <= 0.32 ** 2
_BORDER = (_X < 1 / TILE) | (_Y < 1 / TILE)


def draw_frame(width: int, height: int, obstacles: np.ndarray, goals: np.ndarray, seen: np.ndarray,
               robot: tuple[int, int, int], movers: list[tuple[int, int, bool]]) -> np.ndarray:
    """Return an ``(height * TILE, width * TILE, 3)`` uint8 image of one state.

    ``obstacles``, ``goals`` and ``seen`` are ``(height, width)`` bool masks; ``robot`` is
    ``(x, y, heading)``; each mover is ``(x, y, visible)``.
    """
    colour = np.where(seen[..., None], _SEEN, _FLOOR)
    colour = np.where(goals[..., None], _GOAL, colour)
    colour = np.where(obstacles[..., None], _WALL, colour)
    img = np.repeat(np.repeat(colour, TILE, axis=0), TILE, axis=1)
    grid = np.tile(_BORDER, (height, width))
    img[grid] = _LINE
    for x, y, visible in movers:
        tile = img[y * TILE:(y + 1) * TILE, x * TILE:(x + 1) * TILE]
        tile[_DISC] = _MOVER if visible else _MOVER_HIDDEN
    x, y, h = robot
    img[y * TILE:(y + 1) * TILE, x * TILE:(x + 1) * TILE][_triangle(h)] = _ROBOT
    return img
