"""The symbolic game's far blocks: R at each position, its turn, every mover far.

docs/semantics.md sections 6 and 7: the block of R position ``p`` with every mover far
has, per mover, the status far, the canonical cell (0, 0) and the history of a mover that
starts hidden from R's view (`SymbolicHistory.initial`, the least informative), as the
initial block of `symgame.symbolic.construct` has for a hidden mover. `far_values` reads
the game's lower values there, from the MTBDD checker's value ADD or from the sparse
checker's value array (hybrid engine); ``symgame render --values`` draws them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from symgame.results import InternalError
from symgame.symbolic.add import ADD
from symgame.symbolic.construct import R_CELL, SymbolicWorld
from symgame.symbolic.encoding import FAR
from symgame.symbolic.model import SymbolicModel


def far_block_set(sw: SymbolicWorld, game: SymbolicModel) -> Any:
    """Return the BDD of the reachable blocks at R's turn with every mover far, least informed.

    The history part is one BDD per R view (a loop over R's cells or poses, not states),
    and only for the history refinements; the memoryless ones have no history variables.
    """
    enc, rel, world, history = sw.enc, sw.rel, sw.world, sw.history
    u = game.reachable & enc.eq("t", 0)
    for j in range(sw.n_movers):
        u = u & enc.eq(f"k{j}", FAR) & rel.cell_is((f"mx{j}", f"my{j}"), (0, 0))
    if not any(history.vars(j) for j in range(sw.n_movers)):
        return u
    robot, xy = world.robot, world.grid.free_cells
    informed = enc.false
    done: set[int] = set()
    for p in range(robot.n_positions):  # one BDD per view row: R's cell, or its pose (section 10.3)
        view = int(world.view_of[p])
        if view in done:
            continue
        done.add(view)
        at = rel.cell_is(R_CELL, tuple(xy[int(robot.cell[p])]))
        if world.heading_view:
            at = at & enc.eq("rh", max(int(robot.heading[p]), 0))
        for j in range(sw.n_movers):
            at = at & history.initial(j, view)
        informed = informed | at
    return u & informed


def far_values(sw: SymbolicWorld, game: SymbolicModel, values: Any, states: Any = None) -> np.ndarray:
    """Return per R position the game's lower value at its far block, NaN where the game never reaches it.

    ``values`` is the lower value ADD over the state bits (MTBDD checker) or, with
    ``states`` (the conversion's `StateIndex`), the sparse checker's values, blocks first.
    """
    enc, world = sw.enc, sw.world
    x_vars = tuple(game.x_vars)
    blocks = far_block_set(sw, game)
    listed = enc.enumerate(blocks, [x_vars])
    keys = listed.key(0)
    if isinstance(values, ADD):
        nonzero = enc.enumerate(values * enc.to_add(blocks), [x_vars])
        order = np.argsort(keys, kind="stable")
        at = order[np.searchsorted(keys, nonzero.key(0), sorter=order)]
        v = np.zeros(keys.size)
        v[at] = nonzero.values
    else:
        v = np.asarray(values, dtype=float)[states.index(keys)]
    robot = world.robot
    p = robot.position_of(world.grid.index_of[listed.decode("ry"), listed.decode("rx")], listed.decode("rh"))
    if np.unique(p).size != p.size:
        raise InternalError("two far blocks of one R position in the symbolic game")
    out = np.full(robot.n_positions, np.nan)
    out[p] = v
    return out
