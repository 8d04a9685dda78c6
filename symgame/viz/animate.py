"""Animated runs for ``symgame simulate --gif``: one frame per turn of a recorded run.

Each frame (`symgame.viz.frame.draw_frame`) shows the true world: R's pose, the cells R
sees from there (docs/semantics.md section 4), the movers where they really are (filled
discs) and, in blue, the support of R's belief: the cells each mover may be in given
every observation of the run so far (`belief_supports`, from the world's move tables). A
ring marks a mover whose cell R knows (visible, or known but just lost from view), dots
every cell a mover R does not know may be in. The belief depends on the observations
only, so the frames are the same for every controller, synthesised by any engine or read
from a file; a controller's memory keeps at most this much.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symgame.viz import frame as fr
from symgame.viz import require
from symgame.world import World
from symgame.world.cells import CellTables

MAX_FRAMES = 600
"""Longer runs are cut (a time-out of thousands of moves makes no useful animation)."""


def belief_supports(world: World, tables: CellTables, trace) -> list[np.ndarray]:
    """Return, per frame of ``trace``, the cells each mover may be in given R's observations so far.

    ``(movers, F)`` bool per frame: the support of the belief of docs/semantics.md section 4,
    computed forward from the movers' start cells by the world's move tables (a mover's
    cells spread by its move table at its turn, R's cell as the table needs it) and cut by
    each observation (the mover's cell where R sees it, else the cells R does not see). It
    depends on the observations only, so it is the same for every controller of any engine.
    """
    n, F = len(world.scenario.movers), world.grid.n_free
    all_cells = np.arange(F, dtype=np.int64)
    support = np.zeros((n, F), dtype=bool)
    support[np.arange(n), np.array(world.mover.initial, dtype=np.int64)] = True
    out = []
    for i, p in enumerate(trace.positions):
        t, rcell = trace.turn[i], int(world.robot.cell[p])
        for j in range(n):
            if i > 0 and t == (j + 2) % (n + 1):  # mover j has just moved
                src = np.flatnonzero(support[j])
                _, new, _ = world.move_table(j).steps(src, np.full(src.size, rcell))
                support[j] = False
                support[j, new] = True
        seen = tables.visible(np.full(F, int(world.view_of[p])), all_cells)
        cells = np.asarray(trace.cells[i], dtype=np.int64)
        for j in range(n):
            if seen[cells[j]]:
                support[j] = False
                support[j, cells[j]] = True
            else:
                support[j] &= ~seen
        out.append(support.copy())
    return out


def beliefs(world: World, support: np.ndarray) -> tuple[np.ndarray, tuple]:
    """Return ``(belief mask (height, width), known cells)`` of one frame's `belief_supports` row.

    A mover whose support is one cell is known there (a ring); the other movers' supports
    are the dots.
    """
    s = world.scenario
    xy = world.grid.free_cells
    mask = np.zeros((s.height, s.width), dtype=bool)
    known: list[tuple[int, int]] = []
    for row in support:  # one row per mover
        cells = np.flatnonzero(row)
        if cells.size == 1:
            known.append((int(xy[cells[0], 0]), int(xy[cells[0], 1])))
        else:
            mask[xy[cells, 1], xy[cells, 0]] = True
    return mask, tuple(known)


def write_gif(path: str | Path, world: World, tables: CellTables, trace, frame_ms: int = 350) -> int:
    """Write the recorded run ``trace`` as an animated GIF; return the number of frames.

    ``trace`` is a `symgame.simulate.Trace` (read through its fields and ``reached_goal``,
    ``collided``: this module does not import the simulator, which imports it).
    """
    Image = require("PIL.Image")
    ImageDraw = require("PIL.ImageDraw")
    supports = belief_supports(world, tables, trace)
    s = world.scenario
    n = len(s.movers)
    names = [m.name for m in s.movers]
    total = len(trace.positions)
    keep = list(range(min(total, MAX_FRAMES)))
    if total > MAX_FRAMES:
        keep[-1] = total - 1
    images = []
    moves = 0
    for i in range(total):
        t = trace.turn[i]
        if t == 1 % (n + 1) and i > 0:
            moves += 1
        if i not in keep and i != total - 1:
            continue
        p = trace.positions[i]
        rcell = int(world.robot.cell[p])
        cx, cy = (int(v) for v in world.grid.free_cells[rcell])
        pose = fr.Pose(cx, cy, max(int(world.robot.heading[p]), 0))
        cells = trace.cells[i]
        mask, known = beliefs(world, supports[i])
        mover_xy = tuple((int(world.grid.free_cells[c, 0]), int(world.grid.free_cells[c, 1])) for c in cells)
        img = fr.draw_frame(world, view=pose, robot=pose, movers=mover_xy, mover_starts=False,
                            belief=mask, known=known)
        last = i == total - 1
        if last and trace.reached_goal:
            status = "goal reached"
        elif last and trace.collided:
            status = "collision"
        elif last:
            status = "time-out"
        elif i == 0:
            status = "start"
        elif t == 1 % (n + 1):
            status = "after R moved"
        else:
            status = f"after {names[(t - 2) % (n + 1)]} moved"
        # no apostrophes: the default bitmap font draws them as a faint dot
        lines = (f"move {moves} of R: {status}", "disc: mover   blue: where R may think it is   yellow: seen by R")
        full = Image.new("RGB", (img.shape[1], img.shape[0] + 30), (255, 255, 255))
        full.paste(Image.fromarray(img), (0, 0))
        draw = ImageDraw.Draw(full)
        for k, line in enumerate(lines):
            draw.text((4, img.shape[0] + 3 + 13 * k), line, fill=(0, 0, 0))
        images.append(full)
    durations = [frame_ms] * (len(images) - 1) + [1500]
    images[0].save(path, save_all=True, append_images=images[1:], duration=durations, loop=0)
    return len(images)
