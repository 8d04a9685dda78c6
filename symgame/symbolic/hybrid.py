"""The hybrid engine: symbolic construction, sparse matrices, numeric solving.

Implements the `symgame.solver.Engine` interface (docs/semantics.md sections 5-8): every model
(abstract game, lifted chain, world MDP, naive chain) is built symbolically by
`symgame.symbolic.construct` (BDD relations, reachability by image computation, sizes by
minterm counting), converted to a `SparseGame` by `symgame.symbolic.sparse_convert`, and
solved by `symgame.solving` exactly like the explicit engine's models. The game's
Player-1 strategy goes back to a BDD over (block, action), from which the lifted chain is
built symbolically.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from symgame.model import Heading, Refinement, Scenario
from symgame.progress import Progress
from symgame.solver import ModelResult, ModelTooLarge, SolveOptions, SolveResult, UnsupportedError, check_bounds
from symgame.explicit.engine import chain_details
from symgame.solving import solve_game
from symgame.solving.numeric import certified_game
from symgame.solving.markov import certify_chain
from symgame.strategy import ObservationStrategy
from symgame.symbolic.construct import (
    SymbolicWorld,
    build_lifted_chain,
    build_naive_chain,
    build_world_mdp,
    model_counts,
    prepare_game,
)
from symgame.symbolic.encoding import FAR, KNOWN, MAX_KEY_BITS, STAY
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.sparse_convert import StateIndex, chain_to_sparse, game_to_sparse, mdp_to_sparse, strategy_bdd
from symgame.world import World
from symgame.world.graphs import MOVEMENTS
from symgame.world.routes import naive_actions


@dataclass(frozen=True, eq=False)
class SymbolicStrategy:
    """A Player-1 strategy as a BDD over (block variables, action), with its world."""

    bdd: Any
    sw: SymbolicWorld
    states: StateIndex
    actions: np.ndarray
    """The action per block of ``states`` (the same strategy as arrays)."""
    refinement: Refinement

    @property
    def world(self) -> World:
        """Return the world the strategy plays in."""
        return self.sw.world

    def observation_strategy(self, scenario_name: str | None = None) -> ObservationStrategy:
        """Return the strategy as a table keyed by observation (R's turn, non-absorbing blocks).

        Only a memoryless strategy (refinement ``none`` or ``one-step``) is such a table; the
        history refinements' strategies need their memory (a controller).
        """
        if not self.refinement.memoryless:
            raise UnsupportedError(f"a {self.refinement.value} strategy keeps a history and is not a table "
                                   f"keyed by observation")
        st = self.states
        t = st.decode("t")
        sel = t == 0
        sel &= self.actions != STAY
        n = self.sw.n_movers
        kinds = np.stack([st.decode(f"k{j}") for j in range(n)], axis=1)
        if np.any(kinds[sel] == KNOWN):
            raise UnsupportedError("a known-invisible status at R's turn cannot be keyed by observation")
        rx, ry, rh = st.decode("rx"), st.decode("ry"), st.decode("rh")
        mx = np.stack([st.decode(f"mx{j}") for j in range(n)], axis=1)
        my = np.stack([st.decode(f"my{j}") for j in range(n)], axis=1)
        table: dict = {}
        for b in np.flatnonzero(sel):  # output formatting only: one dict entry per decision
            movers = tuple("far" if kinds[b, j] == FAR else (int(mx[b, j]), int(my[b, j])) for j in range(n))
            robot = (int(rx[b]), int(ry[b]), Heading(int(rh[b])).name)
            table[(robot, movers)] = MOVEMENTS[int(self.actions[b])]
        return ObservationStrategy(table=table, refinement=self.refinement.value, scenario=scenario_name)


def _nodes(model: SymbolicModel) -> dict[str, int]:
    """Return the BDD and ADD node counts worth reporting for ``model``."""
    return {"bdd_nodes": int(model.relation.dag_size), "reachable_nodes": int(model.reachable.dag_size),
            "add_nodes": int(model.transitions.dag_size()), "layers": int(model.layers)}


CONVERSION_LIMIT = 100_000_000
"""Most sparse transition entries the engine converts (measured peak: about 100 bytes each)."""


def _convertible(what: str, entries: int, limit: int) -> None:
    """Raise `ModelTooLarge` when a model would need more than ``limit`` sparse entries."""
    if entries > limit:
        raise ModelTooLarge(f"the {what} would need {entries:,} sparse transition entries, more than the "
                            f"hybrid engine's limit of {limit:,} (the explicit engine builds its models "
                            f"without this conversion)")


class HybridEngine:
    """Build every model symbolically (BDD/ADD), convert to sparse matrices, solve numerically.

    ``conversion_limit`` bounds the sparse size of every converted model: a larger game or
    lifted chain raises `ModelTooLarge`; a larger MDP (an optional bound) is skipped with a
    note in ``SolveResult.checks``.
    """

    name = "hybrid"

    def __init__(self, order: str = "axis", conversion_limit: int = CONVERSION_LIMIT) -> None:
        self.order = order
        self.conversion_limit = conversion_limit

    def _chain(self, phase: str, what: str, build, progress: Progress, precision: float) -> ModelResult:
        """Return the result of a chain: built symbolically, converted (within the limit), solved numerically.

        ``phase`` names the progress phases ``build <phase>`` and ``solve <phase>``.
        """
        with progress.phase(f"build {phase}"):
            chain = build()
            counts = model_counts(chain)
            _convertible(what, counts.transitions, self.conversion_limit)
            view = chain_to_sparse(chain)
        with progress.phase(f"solve {phase}"):
            solution = certify_chain(view.game, precision)
        lo, hi = solution.interval(view.game.initial)
        return ModelResult(
            states=counts.states, choices=None, transitions=counts.transitions, value=lo, lower=lo, upper=hi,
            build_seconds=progress.times[f"build {phase}"], solve_seconds=progress.times[f"solve {phase}"],
            details={**chain_details(solution), **_nodes(chain)})

    def solve(self, scenario: Scenario, options: SolveOptions, progress: Progress) -> SolveResult:
        """Return game, lifted, MDP and naive results for ``scenario``."""
        prepared = prepare_game(scenario, options, progress, self.order, MAX_KEY_BITS)
        world, sw, game, counts = prepared.world, prepared.sw, prepared.game, prepared.counts
        result = SolveResult(engine=self.name, engine_reason="", refinement=options.refinement)
        _convertible("game", counts.player1_states + (counts.merged_choices or 0) + (counts.merged_transitions or 0),
                     self.conversion_limit)
        with progress.phase("convert game"):
            view = game_to_sparse(game)
        with progress.phase("solve game"):
            certified = certified_game(view.game, precision=options.precision)
            sol = certified.solution
        result.stopping_rule = certified.stopping_rule
        lo, hi = certified.lower, certified.upper
        result.game = ModelResult(
            states=counts.states, choices=counts.choices, transitions=counts.transitions,
            value=lo, lower=lo, upper=hi,
            build_seconds=progress.times["build game"] + progress.times["convert game"],
            solve_seconds=progress.times["solve game"],
            details={"player1_states": counts.player1_states, "player2_states": counts.player2_states,
                     "stored_choices": view.game.n_choices, "stored_transitions": view.game.n_transitions,
                     "iterations": int(sol.iterations), "upper_iterations": int(sol.upper_iterations),
                     **_nodes(game)},
        )
        actions = view.block_actions(certified.player1)
        deciding = (view.states.decode("t") == 0) & (actions != STAY)
        sigma = strategy_bdd(sw.enc, view.states, actions, select=deciding)
        result.strategy = SymbolicStrategy(bdd=sigma, sw=sw, states=view.states, actions=actions,
                                           refinement=options.refinement)
        if options.lift:
            result.lifted = self._chain("lifted", "lifted chain", lambda: build_lifted_chain(sw, sigma, options.refinement),
                                        progress, options.precision)
        mview = None
        if options.mdp:
            with progress.phase("build mdp"):
                mdp = build_world_mdp(sw)
                mc = model_counts(mdp)
                if mc.transitions <= self.conversion_limit:
                    mview = mdp_to_sparse(mdp)
                else:
                    result.checks.append(f"mdp not solved: {mc.states:,} states and {mc.transitions:,} "
                                         f"transitions exceed the hybrid engine's conversion limit")
        if mview is not None:
            with progress.phase("solve mdp"):
                ms = solve_game(mview.game, precision=options.precision, method="gauss-seidel", at_initial=True)
            lo, hi = ms.interval(mview.game.initial)
            result.mdp = ModelResult(
                states=mc.states, choices=mc.choices, transitions=mc.transitions, value=hi, lower=lo, upper=hi,
                build_seconds=progress.times["build mdp"], solve_seconds=progress.times["solve mdp"],
                details={"iterations": int(ms.iterations), "upper_iterations": int(ms.upper_iterations),
                         **_nodes(mdp)})
        if options.naive:
            result.naive = self._chain("naive", "naive chain", lambda: build_naive_chain(sw, naive_actions(world)),
                                       progress, options.precision)
        result.times = dict(progress.times)
        check_bounds(result)
        return result
