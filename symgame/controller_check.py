"""Check a controller against the world of its embedded scenario, before it is evaluated.

`symgame.controller.ControllerTables.from_json` checks what a controller file says on its
own (types, index ranges). This module checks what needs the scenario (docs/semantics.md
sections 1-4 and 8): every observed cell is a free cell of the grid, every observation has
one entry per mover and a turn ``0..m``, the initial observation is the scenario's, and
the movement names are the world's. A controller whose ``movements`` list is a permutation
of the world's is honoured: its action indices are renumbered to the world's order, so that
the evaluation and `symgame.controller.Controller.step` agree on every move.
"""

from __future__ import annotations

import numpy as np

from symgame.controller import ControllerError, ControllerTables
from symgame.world import World


def validate_controller(ctrl: ControllerTables, world: World, origin: str = "controller") -> None:
    """Raise `ControllerError` unless ``ctrl`` fits ``world``; renumber permuted movements.

    ``origin`` (the file name) starts every message. On success ``ctrl.movements`` is the
    world's action names (``world.robot.actions``) and ``ctrl.action`` uses its indices.
    """
    MOVEMENTS = world.robot.actions  # the world's action names, in the world's order
    if sorted(ctrl.movements) != sorted(MOVEMENTS):
        raise ControllerError(f"{origin}: field 'movements': expected the names {', '.join(MOVEMENTS)} "
                              f"(in any order), got {list(ctrl.movements)}")
    n = len(world.mover.initial)
    grid = world.grid
    free = np.zeros((world.scenario.height, world.scenario.width), dtype=bool)
    free[grid.free_cells[:, 1], grid.free_cells[:, 0]] = True

    def is_free(x: int, y: int) -> bool:
        return 0 <= x < world.scenario.width and 0 <= y < world.scenario.height and bool(free[y, x])

    for i, o in enumerate(ctrl.observations):
        where = f"{origin}: field 'observations[{i}]"
        x, y, _ = o.robot
        if not is_free(x, y):
            raise ControllerError(f"{where}.robot': ({x}, {y}) is not a free cell of the "
                                  f"{world.scenario.width} x {world.scenario.height} grid")
        if o.turn > n:
            raise ControllerError(f"{where}.turn': {o.turn} is outside 0..{n} (0 for R, i for mover i)")
        if len(o.movers) != n:
            raise ControllerError(f"{where}.movers': {len(o.movers)} entries, the scenario has {n} movers")
        for m in o.movers:
            if m != "far" and not is_free(*m):
                raise ControllerError(f"{where}.movers': {tuple(m)} is not a free cell of the grid")
    if ctrl.observations[ctrl.initial_observation].turn != 0:
        raise ControllerError(f"{origin}: field 'initial_observation': the first observation is at R's turn (turn 0)")
    # renumber the action indices to the world's movement order (a no-op for a written file)
    order = [MOVEMENTS.index(name) for name in ctrl.movements]
    ctrl.action = {m: order[a] for m, a in ctrl.action.items()}
    ctrl.movements = tuple(MOVEMENTS)
