"""The symbolic engine: the symbolic builder with the MTBDD checker.

`SymbolicBuilder` makes every model of docs/semantics.md sections 5-8 (world MDP, abstract
game, lifted chain, naive chain) as BDDs/ADDs with `symgame.symbolic.construct`; the hybrid
engine (`symgame.symbolic.hybrid`) uses it too. `MtbddChecker` solves them with
`symgame.symbolic.qualitative` (BDD fixpoints for the qualitative sets) and
`symgame.symbolic.interval_iteration` (every model by interval iteration with a lower and an
upper ADD of ``V(s) = max_a min_c sum_s' P(s,a,c,s') V(s')``); `symgame.symbolic.solve`
certifies the game's strategy, a BDD. No model is ever enumerated state by state: sizes are
minterm counts. Pure MTBDD iteration is fast when values compress and slow when they do not;
the hybrid engine converts to sparse matrices instead. `symgame.pipeline` drives the phases.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from symgame.pipeline import Built, Checked, PipelineEngine
from symgame.results import SolveOptions, UnsupportedError
from symgame.symbolic.construct import (
    SymbolicWorld,
    build_game,
    build_lifted_chain,
    build_naive_chain,
    build_world_mdp,
    model_counts,
    symbolic_world,
)
from symgame.symbolic.encoding import STAY, EncodingError
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.interval_iteration import certify_chain, interval_symbolic
from symgame.symbolic.solve import certified_symbolic_game
from symgame.symbolic.strategy import SymbolicBlockStrategy
from symgame.world import World
from symgame.world.routes import naive_actions


def node_counts(model: SymbolicModel) -> dict[str, int]:
    """Return the DAG sizes of a model's transition ADD and reachable-state BDD."""
    return {"add_nodes": int(model.transitions.dag_size()), "bdd_nodes": int(model.reachable.dag_size)}


@dataclass(eq=False)
class SymbolicContext:
    """The symbolic world of a solve: encoding, cell relations and the refinement's history."""

    world: World
    sw: SymbolicWorld
    refinement: Any


class SymbolicBuilder:
    """Build every model as BDDs/ADDs (`symgame.symbolic.construct`), for `symgame.pipeline.run`.

    ``max_state_bits`` refuses (`UnsupportedError`) an encoding whose state needs more bits
    (the hybrid engine packs a state into one int64 key).
    """

    def __init__(self, order: str = "axis", max_state_bits: int | None = None) -> None:
        self.order = order
        self.max_state_bits = max_state_bits

    def context(self, world: World, options: SolveOptions) -> SymbolicContext:
        """Return the encoding and relations of ``world`` under ``options.refinement``."""
        try:
            sw = symbolic_world(world, self.order, options.refinement, options.history_cap)
        except EncodingError as error:
            raise UnsupportedError(str(error)) from error
        bits = len(sw.enc.bits(*sw.enc.state_vars(kinds=True)))
        if self.max_state_bits is not None and bits > self.max_state_bits:
            raise UnsupportedError(
                f"a state of this {options.refinement.value} game needs {bits} bits, more than the "
                f"{self.max_state_bits} the hybrid engine packs into one key (the history variables count "
                f"too); use --engine explicit or symbolic")
        return SymbolicContext(world, sw, options.refinement)

    def game(self, ctx: SymbolicContext, options: SolveOptions) -> Built:
        """Return the reachable abstract game with its minterm counts."""
        game = build_game(ctx.sw, options.refinement)
        c = model_counts(game)
        return Built(model=game, states=c.states, choices=c.choices, transitions=c.transitions,
                     details={"player1_states": c.player1_states, "player2_states": c.player2_states}, counts=c)

    def strategy(self, ctx: SymbolicContext, game: Built, raw: Any) -> SymbolicBlockStrategy:
        """Return the strategy BDD of ``raw``: a BDD (MTBDD checker) or actions per sparse block."""
        if not isinstance(raw, np.ndarray):
            return SymbolicBlockStrategy(bdd=raw, sw=ctx.sw, game=game.model, refinement=ctx.refinement)
        from symgame.symbolic.sparse_convert import strategy_bdd

        # a sparse checker's actions, per block of the conversion
        states = game.view.states
        deciding = (states.decode("t") == 0) & (raw != STAY)
        sigma = strategy_bdd(ctx.sw.enc, states, raw, select=deciding)
        return SymbolicBlockStrategy(bdd=sigma, sw=ctx.sw, game=game.model, refinement=ctx.refinement,
                                     states=states, actions=raw)

    def _model(self, model: SymbolicModel) -> Built:
        c = model_counts(model)
        return Built(model=model, states=c.states, choices=c.choices, transitions=c.transitions, counts=c)

    def lifted(self, ctx: SymbolicContext, strategy: SymbolicBlockStrategy) -> Built:
        """Return the symbolic lifted chain (kept on the strategy for its controller)."""
        strategy.lifted = build_lifted_chain(ctx.sw, strategy.bdd, ctx.refinement)
        return self._model(strategy.lifted)

    def mdp(self, ctx: SymbolicContext) -> Built:
        """Return the symbolic world MDP."""
        return self._model(build_world_mdp(ctx.sw))

    def naive(self, ctx: SymbolicContext) -> Built:
        """Return the symbolic chain of the naive shortest-route strategy."""
        return self._model(build_naive_chain(ctx.sw, naive_actions(ctx.world)))

    def far_values(self, ctx: SymbolicContext, game: Built, values: Any) -> np.ndarray:
        """Return per R position the lower value of its far block (`symgame.symbolic.far_blocks`).

        ``values``: the MTBDD checker's value ADD, or the sparse checker's array over the
        conversion's states (hybrid engine).
        """
        from symgame.symbolic.far_blocks import far_values

        states = None if game.view is None else game.view.states
        return far_values(ctx.sw, game.model, values, states)


class MtbddChecker:
    """Solve symbolic models by MTBDD interval iteration (`symgame.symbolic.interval_iteration`).

    Every model gets a certified interval: a lower and an upper ADD iterated until
    ``upper - lower <= precision`` at the initial state (`interval_symbolic`; games with
    a Player-2 reply read off the lower ADD and end components deflated, docs/certified.md).
    """

    certified = True
    converts = False

    def convert(self, kind: str, built: Built) -> str | None:
        """Nothing to convert: the checker reads the diagrams."""
        return None

    def game(self, built: Built, precision: float) -> Checked:
        """Return the game's certified interval and a strategy BDD that guarantees its lower end."""
        cert = certified_symbolic_game(built.model, precision=precision)
        run = cert.run
        built.nodes = node_counts(built.model)
        return Checked(value=cert.lower, lower=cert.lower, upper=cert.upper,
                       details={"iterations": int(run.lower_sweeps), "upper_iterations": int(run.upper_sweeps),
                                "value_add_nodes": int(run.lower_values.dag_size())},
                       stopping_rule=cert.stopping_rule, strategy=cert.strategy, values=run.lower_values)

    def chain(self, built: Built, precision: float) -> Checked:
        """Return the certified interval of a chain (lower and upper ADD iterated to ``precision``)."""
        bounds = certify_chain(built.model, precision=precision)
        built.nodes = node_counts(built.model)
        return Checked(value=bounds.lower, lower=bounds.lower, upper=bounds.upper,
                       details={"iterations": int(bounds.iterations), "upper_iterations": int(bounds.iterations)})

    def mdp(self, built: Built, precision: float) -> Checked:
        """Return the MDP's certified interval (``value`` is its upper end, the bound on every strategy)."""
        ms = interval_symbolic(built.model, precision=precision)
        built.nodes = node_counts(built.model)
        return Checked(value=ms.upper, lower=ms.lower, upper=ms.upper,
                       details={"iterations": int(ms.lower_sweeps), "upper_iterations": int(ms.upper_sweeps)})


class SymbolicEngine(PipelineEngine):
    """Build every model as BDDs/ADDs and solve it with MTBDD value iteration."""

    name = "symbolic"

    def __init__(self, order: str = "axis") -> None:
        super().__init__(SymbolicBuilder(order), MtbddChecker())
        self.order = order
