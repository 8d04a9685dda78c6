"""Both engines break ties alike on compass + fov worlds (docs/symbolic.md, "Ties";
docs/certified.md, "What may differ between engines"; tests/test_compass_fov_slip.py).

The smallest world found (a search over 2x2 .. 3x3 grids, one mover, compass robot, view 1,
fov 90 / 180 / 270, with and without slip): a 3 x 2 grid, R at (0, 0) facing S, goal (1, 1),
the mover at (2, 0), hidden at the start. In the initial block ``E`` and ``S`` are tied in
the game (both 1/2: the adversary may put the far mover next to the goal either way), so
the strategy comes from the tie rule of `symgame.solving.strategy`: among the safe choices,
one that lowers the rank of the attractor towards the value-1 blocks, the lowest action
among those within the tolerance of the best.

* The explicit engine ranks the *uncollapsed* game: ``E`` reveals cells with two outcomes,
  so its row goes to a Player-2 state, which is a layer of its own; that state has the
  block's own rank, so ``E`` is no progress and ``S`` (one outcome, a row straight to
  blocks of a lower rank) is taken.
* Ranked on the *collapsed* game (a Player-2 state ``(x, a)`` no layer of its own), as the
  symbolic engine did before, both ``E`` and ``S`` reach the lower layer in one step, and
  the lowest encoding, ``E``, would be taken.

Both strategies are optimal in the game, but not equally good on the POMDP: after ``S``
the real mover cannot reach the goal cell before R (lifted 1), after ``E`` R stands next
to it (lifted 1/2). The symbolic engine now layers its fixpoints by the explicit engine's
stored Player-2 states (`symgame.symbolic.qualitative.stored_player2`), so it takes ``S``
too and lifts the same chain.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import lang
from symgame.engines import get_engine
from symgame.explicit.game import build_abstract_game
from symgame.model import Refinement
from symgame.progress import silent
from symgame.results import SolveOptions
from symgame.solving import solve_game
from symgame.solving.numeric import ROUNDING_PER_SWEEP
from symgame.solving.qualitative import ChoiceGraph, attractor
from symgame.world import build_world
from symgame.world.cells import cell_tables

WORLD = "grid 3 x 2; robot at (0, 0) facing S moves compass; goal (1, 1); mover V at (2, 0); view 1 fov 180;"


def test_a_tie_between_a_selector_action_and_a_direct_one_is_broken_alike() -> None:
    s = lang.load_string(WORLD)
    world = build_world(s)
    abstract = build_abstract_game(world, cell_tables(world), Refinement.NONE)
    game = abstract.game
    sol = solve_game(game, precision=1e-9, method="gauss-seidel", at_initial=True)
    graph = ChoiceGraph.of(game)
    q = sp.csr_array(game.matrix) @ sol.values
    safe = q >= sol.values[graph.owner] - ROUNDING_PER_SWEEP
    rank = attractor(graph, sol.almost_sure, blocked=~sol.positive, allowed=safe | ~graph.existential[graph.owner])
    m = game.matrix.tocsr()
    init = game.initial
    rows = {world.robot.actions[game.choice_label[r]]: r for r in range(game.row_start[init], game.row_start[init + 1])}
    assert set(rows) == {"E", "S"}
    assert q[rows["E"]] == pytest.approx(0.5, abs=1e-9) and q[rows["S"]] == pytest.approx(0.5, abs=1e-9)  # tied
    east = m.indices[m.indptr[rows["E"]]:m.indptr[rows["E"] + 1]]
    south = m.indices[m.indptr[rows["S"]]:m.indptr[rows["S"] + 1]]
    assert east.size == 1 and east[0] >= abstract.n_blocks  # E: a Player-2 state (two outcomes)
    assert np.all(south < abstract.n_blocks)  # S: straight to blocks
    assert rank[east[0]] == rank[init] and rank[south].min() < rank[init]  # only S is progress here
    # every choice of E's Player-2 state meets a lower rank: in the collapsed game E is progress too
    p2 = east[0]
    for r in range(game.row_start[p2], game.row_start[p2 + 1]):
        assert rank[m.indices[m.indptr[r]:m.indptr[r + 1]]].min() < rank[init]

    options = SolveOptions(refinement=Refinement.NONE, naive=False, precision=1e-9, mdp=False)
    explicit = get_engine("explicit").solve(s, options, silent())
    symbolic = get_engine("symbolic").solve(s, options, silent())
    key = ((0, 0, "S"), ("far",))
    assert explicit.strategy.observation_table().table[key] == "S"
    assert symbolic.strategy.observation_table().table[key] == "S"
    assert explicit.strategy.observation_table().table == symbolic.strategy.observation_table().table
    assert explicit.game.value == pytest.approx(symbolic.game.value, abs=1e-9)
    assert (explicit.lifted.states, explicit.lifted.transitions) == (symbolic.lifted.states, symbolic.lifted.transitions)
    assert (explicit.lifted.value, symbolic.lifted.value) == pytest.approx((1.0, 1.0), abs=1e-9)
