"""Shared explicit-engine checks of the test families (docs/semantics.md sections 5-8).

`explicit_bounds` gives the three numbers of the soundness chain game <= lifted <= MDP from
the explicit builders solved tightly; `assert_matches_oracle` compares the explicit game with
the literal reference game of `oracle_game` (counts exactly, value to 1e-7).
"""

from __future__ import annotations

from collections.abc import Iterable

import pytest
from oracle_game import build_oracle

from symgame.explicit.game import build_abstract_game
from symgame.explicit.lifting import block_actions, build_lifted_chain
from symgame.explicit.mdp import build_world_mdp
from symgame.model import Refinement, Scenario
from symgame.solving import reach_probabilities, solve_game
from symgame.world import build_world
from symgame.world.cells import cell_tables


def explicit_bounds(scenario: Scenario, refinement: Refinement) -> tuple[float, float, float]:
    """Return (game, lifted, MDP) values of ``scenario`` from the explicit builders at 1e-12."""
    w = build_world(scenario)
    t = cell_tables(w)
    a = build_abstract_game(w, t, refinement)
    sol = solve_game(a.game, tolerance=1e-12, method="gauss-seidel")
    lifted = build_lifted_chain(w, t, a, block_actions(a, sol.player1_strategy))
    lv = float(reach_probabilities(lifted.chain, tolerance=1e-12, method="jacobi")[lifted.chain.initial])
    mdp = build_world_mdp(w)
    mv = float(solve_game(mdp.game, tolerance=1e-12, method="gauss-seidel").values[mdp.game.initial])
    return float(sol.values[a.game.initial]), lv, mv


def assert_matches_oracle(scenario: Scenario, refinements: Iterable[Refinement]) -> None:
    """Assert the explicit game of each refinement has the reference game's counts and value."""
    w = build_world(scenario)
    t = cell_tables(w)
    for refinement in refinements:
        ref = build_oracle(scenario, refinement=refinement.value)
        a = build_abstract_game(w, t, refinement)
        c = a.counts
        assert (c.player1_states, c.player2_states, c.choices, c.transitions) == (
            ref.player1_states, ref.player2_states, ref.choices, ref.transitions), refinement
        value = solve_game(a.game, tolerance=1e-12, method="gauss-seidel").values[0]
        assert value == pytest.approx(ref.value, abs=1e-7), refinement
