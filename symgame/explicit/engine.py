"""The explicit engine: the explicit builder with the sparse checker.

The builder (`ExplicitBuilder`) makes every model of docs/semantics.md sections 5-8 as sparse
matrices with the constructions of this package; `symgame.pipeline` drives the phases and
solves them with its `SparseChecker` (interval iteration to the requested precision at the
initial state, `symgame.solving.interval`). It is the regression oracle for the symbolic
engine. `BlockStrategy` is its strategy (`symgame.strategy.Strategy`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from symgame.world.cells import CellTables, cell_tables
from symgame.explicit.explore import TooManyStates, index_of_keys
from symgame.explicit.game import AbstractGame, build_abstract_game, is_absorbing
from symgame.explicit.controllers import controller_from_lifted, evaluate_controller
from symgame.explicit.lifting import LiftedChain, block_actions, build_lifted_chain
from symgame.world.routes import naive_actions
from symgame.controller import ControllerTables
from symgame.explicit.mdp import build_fixed_policy_chain, build_world_mdp
from symgame.model import Refinement
from symgame.pipeline import Built, PipelineEngine, SparseChecker
from symgame.results import InternalError, ModelTooLarge, UnsupportedError, SolveOptions
from symgame.strategy import ObservationStrategy
from symgame.world import World
from symgame.world.history import make_history


@dataclass(eq=False)
class BlockStrategy:
    """A Player-1 strategy of the explicit abstract game: one action label per block."""

    abstract: AbstractGame
    actions: np.ndarray
    world: World
    tables: CellTables
    lifted: LiftedChain | None = None

    @property
    def refinement(self) -> Refinement:
        """Return the refinement of the game the strategy was synthesised on."""
        return self.abstract.refinement

    def observation_table(self, scenario_name: str | None = None) -> ObservationStrategy:
        """Return the strategy as a table keyed by observation (memoryless refinements only)."""
        return observation_strategy(self, scenario_name)

    def controller(self) -> ControllerTables:
        """Return the finite-memory controller of this strategy (memory: the block)."""
        lifted = self.lifted or build_lifted_chain(self.world, self.tables, self.abstract, self.actions)
        return controller_from_lifted(self.world, self.tables, lifted, self.actions, self.abstract)

    def evaluate(self) -> float:
        """Return the exact safety of the controller on the world POMDP (`evaluate_controller`)."""
        return evaluate_controller(self.world, self.tables, self.controller())


def without_matrices(abstract: AbstractGame) -> AbstractGame:
    """Return ``abstract`` without its `SparseGame` and Player-2 tables (``game`` is None).

    What a solved game's strategy needs of its game is the blocks: `build_lifted_chain`,
    `controller_from_lifted` and `observation_strategy` read ``space``, ``block_keys``,
    ``refinement`` and ``history``. The matrices (about 180 bytes per game state at SC1
    100 x 100) are dropped; code that would still read them fails loudly on None
    (docs/performance.md, lifted chain).
    """
    return replace(abstract, game=None, p2_block=np.zeros(0, np.int64), p2_action=np.zeros(0, np.int64))


def _refinement_args(options: SolveOptions) -> dict:
    """Return the keyword options of `build_abstract_game` that ``options`` sets."""
    return {"history_cap": options.history_cap} if options.history_cap is not None else {}


@dataclass(eq=False)
class ExplicitContext:
    """The world of a solve and its cell tables, shared by the explicit models."""

    world: World
    tables: CellTables


class ExplicitBuilder:
    """Build every model as sparse matrices (`symgame.explicit`), for `symgame.pipeline.run`."""

    def context(self, world: World, options: SolveOptions) -> ExplicitContext:
        """Return the world with its cell tables."""
        return ExplicitContext(world, cell_tables(world))

    def game(self, ctx: ExplicitContext, options: SolveOptions) -> Built:
        """Return the abstract game; `ModelTooLarge` as soon as its blocks pass ``options.max_states``."""
        try:
            # Player-2 states come on top of the blocks, so the blocks alone already bound the size
            abstract = build_abstract_game(ctx.world, ctx.tables, options.refinement, max_blocks=options.max_states,
                                           **_refinement_args(options))
        except TooManyStates:
            raise ModelTooLarge(f"the {options.refinement.value} game has more than {options.max_states:,} "
                                f"Player-1 states, more than the limit of {options.max_states:,} states") from None
        c = abstract.counts
        return Built(model=abstract, states=c.states, choices=c.choices, transitions=c.transitions,
                     details={"player1_states": c.player1_states, "player2_states": c.player2_states,
                              "stored_choices": c.stored_choices, "stored_transitions": c.stored_transitions},
                     sparse=abstract.game, block_actions=lambda player1: block_actions(abstract, player1))

    def strategy(self, ctx: ExplicitContext, game: Built, raw: np.ndarray) -> BlockStrategy:
        """Return the block strategy of the action labels ``raw`` (one per block).

        The strategy keeps the game's blocks (their keys, space, refinement and history:
        all that lifting, controllers and tables read) but not its matrices
        (`without_matrices`), so that the game can be freed before the lifted chain is built.
        """
        return BlockStrategy(abstract=without_matrices(game.model), actions=raw, world=ctx.world, tables=ctx.tables)

    def lifted(self, ctx: ExplicitContext, strategy: BlockStrategy) -> Built:
        """Return the lifted chain of ``strategy`` (kept on the strategy for its controller)."""
        lifted = build_lifted_chain(ctx.world, ctx.tables, strategy.abstract, strategy.actions)
        strategy.lifted = lifted
        return Built(model=lifted, states=lifted.chain.n_states, choices=None, transitions=lifted.chain.n_transitions,
                     sparse=lifted.chain)

    def mdp(self, ctx: ExplicitContext) -> Built:
        """Return the fully observable world MDP."""
        g = build_world_mdp(ctx.world).game
        return Built(model=g, states=g.n_states, choices=g.n_choices, transitions=g.n_transitions, sparse=g)

    def naive(self, ctx: ExplicitContext) -> Built:
        """Return the chain of the naive shortest-route strategy."""
        g = build_fixed_policy_chain(ctx.world, naive_actions(ctx.world)).game
        return Built(model=g, states=g.n_states, choices=None, transitions=g.n_transitions, sparse=g)

    def far_values(self, ctx: ExplicitContext, game: Built, values: np.ndarray) -> np.ndarray:
        """Return per R position the lower value of its far block (`far_blocks`), NaN where unreached."""
        blocks = far_blocks(ctx.world, ctx.tables, game.model)
        return np.where(blocks >= 0, np.asarray(values)[np.maximum(blocks, 0)], np.nan)


def far_blocks(world: World, tables: CellTables, abstract: AbstractGame) -> np.ndarray:
    """Return, per R position, its block at R's turn with every mover far (least informed history), -1 if unreached.

    docs/semantics.md sections 6-7: each mover's status is far with the history of a mover
    that starts hidden from R's cell (`History.initial_info`).
    """
    space = abstract.space
    history = abstract.history or make_history(world, tables, abstract.refinement)
    p = np.arange(world.robot.n_positions, dtype=np.int64)
    cell = world.robot.cell[p]
    info = np.array([history.initial_info(int(c)) for c in range(world.grid.n_free)], dtype=np.int64)[cell]
    status = np.repeat((space.far + info)[:, None], space.n_movers, axis=1)
    keys = space.encode(p, np.zeros(p.size, np.int64), status)
    return index_of_keys(abstract.block_keys, keys)


class ExplicitEngine(PipelineEngine):
    """Build every model explicitly with numpy/scipy and solve it numerically."""

    name = "explicit"

    def __init__(self) -> None:
        super().__init__(ExplicitBuilder(), SparseChecker())


def observation_strategy(strategy: BlockStrategy, scenario_name: str | None = None) -> ObservationStrategy:
    """Return the strategy as a table keyed by observation (R's turn, non-absorbing blocks)."""
    abstract, world = strategy.abstract, strategy.world
    if not abstract.refinement.memoryless:
        raise UnsupportedError(f"a table keyed by observation needs a memoryless strategy (refinement none or "
                               f"one-step), not {abstract.refinement.value}: export a controller instead")
    space = abstract.space
    p, t, status = space.decode(abstract.block_keys)
    goal, collision = is_absorbing(world, space, p, status)
    sel = np.flatnonzero((t == 0) & ~goal & ~collision)
    if np.any((status[sel] >= space.n_cells) & (status[sel] < space.far)):
        raise InternalError("a known-invisible status at R's turn cannot be keyed by observation")
    cells = world.grid.free_cells
    rxy = cells[world.robot.cell[p[sel]]]
    actions = world.robot.actions
    table: dict = {}
    for k, b in enumerate(sel):  # output formatting only: one dict entry per decision
        movers = tuple("far" if s == space.far else (int(cells[s, 0]), int(cells[s, 1])) for s in status[b])
        robot = (int(rxy[k, 0]), int(rxy[k, 1]), world.robot.heading_name(int(p[sel[k]])))
        table[(robot, movers)] = actions[int(strategy.actions[b])]
    return ObservationStrategy(table=table, refinement=abstract.refinement.value, scenario=scenario_name,
                               movements=actions)
