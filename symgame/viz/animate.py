"""Animated runs for ``symgame simulate --gif``: one frame per turn of a recorded run.

Each frame (`symgame.viz.frame.draw_frame`) shows the true world: R's pose, the cells R
sees from there (docs/semantics.md section 4), the movers where they really are (filled
discs) and, in blue, what the controller's memory believes: for a synthesised controller
the memory is a block of the abstract game (sections 6 and 7), so a ring marks a mover's
known cell (visible, or known but just lost from view) and dots mark every cell the block
allows a far mover to be in. For a controller read from a file the memory cannot be
decoded into a block; its frames show the observation only (dots on every cell hidden
from R while a mover is far).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symgame.viz import frame as fr
from symgame.viz import require
from symgame.world import World
from symgame.world.cells import CellTables
from symgame.world.history import make_history

MAX_FRAMES = 600
"""Longer runs are cut (a time-out of thousands of moves makes no useful animation)."""


def memory_blocks(strategy) -> np.ndarray:
    """Return the block index of every memory state of ``strategy``'s controller.

    The controller's memories are the blocks its lifted chain meets, numbered in sorted
    block order (`symgame.explicit.controllers.controller_from_lifted`).
    """
    from symgame.explicit.controllers import lifted_blocks_and_observations
    from symgame.explicit.lifting import build_lifted_chain

    lifted = strategy.lifted or build_lifted_chain(strategy.world, strategy.tables, strategy.abstract, strategy.actions)
    block, _, _ = lifted_blocks_and_observations(strategy.world, strategy.tables, strategy.abstract, lifted)
    return np.unique(block)


def beliefs(world: World, tables: CellTables, strategy, rcell: int, cells: np.ndarray, memory: int,
            blocks: np.ndarray | None) -> tuple[np.ndarray, tuple]:
    """Return ``(belief mask (height, width), known cells)`` of the controller's memory at R's view row ``rcell``."""
    s = world.scenario
    F = world.grid.n_free
    xy = world.grid.free_cells
    mask = np.zeros((s.height, s.width), dtype=bool)
    known: list[tuple[int, int]] = []
    all_cells = np.arange(F, dtype=np.int64)
    hidden = ~tables.visible(np.full(F, rcell), all_cells)
    if blocks is None:
        for c in cells:  # one entry per mover
            if tables.visible(np.array([rcell]), np.array([c]))[0]:
                known.append((int(xy[c, 0]), int(xy[c, 1])))
            else:
                mask[xy[hidden, 1], xy[hidden, 0]] = True
        return mask, tuple(known)
    space = strategy.abstract.space
    history = strategy.abstract.history or make_history(world, tables, strategy.abstract.refinement)
    _, _, status = space.decode(strategy.abstract.block_keys[blocks[memory]: blocks[memory] + 1])
    for st in status[0]:
        st = int(st)
        if st < 2 * F:  # visible at st, or known but invisible at st - F
            c = st % F
            known.append((int(xy[c, 0]), int(xy[c, 1])))
        else:
            allowed = hidden & history.admits(np.full(F, st - space.far), np.full(F, rcell), all_cells)
            mask[xy[allowed, 1], xy[allowed, 0]] = True
    return mask, tuple(known)


def write_gif(path: str | Path, world: World, tables: CellTables, trace, strategy=None,
              frame_ms: int = 350) -> int:
    """Write the recorded run ``trace`` as an animated GIF; return the number of frames.

    ``trace`` is a `symgame.simulate.Trace` (read through its fields and ``reached_goal``,
    ``collided``: this module does not import the simulator, which imports it).
    """
    Image = require("PIL.Image")
    ImageDraw = require("PIL.ImageDraw")
    blocks = memory_blocks(strategy) if strategy is not None else None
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
        mask, known = beliefs(world, tables, strategy, int(world.view_of[p]), cells, trace.memory[i], blocks)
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
        lines = (f"move {moves} of R: {status}", "disc: mover   blue: belief of the memory   yellow: seen by R")
        full = Image.new("RGB", (img.shape[1], img.shape[0] + 30), (255, 255, 255))
        full.paste(Image.fromarray(img), (0, 0))
        draw = ImageDraw.Draw(full)
        for k, line in enumerate(lines):
            draw.text((4, img.shape[0] + 3 + 13 * k), line, fill=(0, 0, 0))
        images.append(full)
    durations = [frame_ms] * (len(images) - 1) + [1500]
    images[0].save(path, save_all=True, append_images=images[1:], duration=durations, loop=0)
    return len(images)
