"""The explicit engine: sparse-matrix construction and numeric solving of every model.

Implements the `symgame.solver.Engine` interface with the constructions of this package
(docs/semantics.md sections 5-8) and the algorithms of `symgame.solving`. It is the regression
oracle for the symbolic engine. Every model is solved by interval iteration to the
requested precision at its initial state (`symgame.solving.interval`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symgame.world.cells import CellTables, cell_tables
from symgame.explicit.explore import TooManyStates
from symgame.explicit.game import AbstractGame, build_abstract_game, is_absorbing
from symgame.explicit.controllers import controller_from_lifted
from symgame.explicit.lifting import LiftedChain, block_actions, build_lifted_chain
from symgame.world.routes import naive_actions
from symgame.controller import ControllerTables
from symgame.explicit.mdp import build_fixed_policy_chain, build_world_mdp
from symgame.model import Scenario
from symgame.progress import Progress
from symgame.solver import InternalError, ModelResult, ModelTooLarge, UnsupportedError, SolveOptions, SolveResult, check_bounds
from symgame.strategy import ObservationStrategy
from symgame.solving import solve_game
from symgame.solving.numeric import certified_game
from symgame.solving.markov import ChainSolution, certify_chain
from symgame.world import World, build_world


@dataclass(eq=False)
class BlockStrategy:
    """A Player-1 strategy of the explicit abstract game: one action label per block."""

    abstract: AbstractGame
    actions: np.ndarray
    world: World
    tables: CellTables
    lifted: LiftedChain | None = None

    def controller(self) -> ControllerTables:
        """Return the finite-memory controller of this strategy (memory: the block)."""
        lifted = self.lifted or build_lifted_chain(self.world, self.tables, self.abstract, self.actions)
        return controller_from_lifted(self.world, self.tables, lifted, self.actions, self.abstract)


def chain_details(solution: ChainSolution) -> dict[str, int]:
    """Return the sweep counts of a certified chain solution, for `ModelResult.details`."""
    return {"iterations": int(solution.iterations), "upper_iterations": int(solution.upper_iterations)}


def _refinement_args(options: SolveOptions) -> dict:
    """Return the keyword options of `build_abstract_game` that ``options`` sets."""
    return {"history_cap": options.history_cap} if options.history_cap is not None else {}


class ExplicitEngine:
    """Build every model explicitly with numpy/scipy and solve it numerically."""

    name = "explicit"

    def solve(self, scenario: Scenario, options: SolveOptions, progress: Progress) -> SolveResult:
        """Return game, lifted, MDP and naive results for ``scenario``."""
        result = SolveResult(engine=self.name, engine_reason="", refinement=options.refinement)
        with progress.phase("world"):
            world = build_world(scenario)
            tables = cell_tables(world)
        with progress.phase("build game"):
            try:
                # Player-2 states come on top of the blocks, so the blocks alone already bound the size
                abstract = build_abstract_game(world, tables, options.refinement, max_blocks=options.max_states,
                                               **_refinement_args(options))
            except TooManyStates:
                raise ModelTooLarge(f"the {options.refinement.value} game has more than {options.max_states:,} "
                                    f"Player-1 states, more than the limit of {options.max_states:,} states") from None
        if options.max_states is not None and abstract.counts.states > options.max_states:
            raise ModelTooLarge(f"the {options.refinement.value} game has {abstract.counts.states:,} states, "
                                f"more than the limit of {options.max_states:,}")
        with progress.phase("solve game"):
            certified = certified_game(abstract.game, precision=options.precision)
            sol = certified.solution
        result.stopping_rule = certified.stopping_rule
        c = abstract.counts
        lo, hi = certified.lower, certified.upper
        result.game = ModelResult(
            states=c.states, choices=c.choices, transitions=c.transitions, value=lo, lower=lo, upper=hi,
            build_seconds=progress.times["build game"], solve_seconds=progress.times["solve game"],
            details={"player1_states": c.player1_states, "player2_states": c.player2_states,
                     "stored_choices": c.stored_choices, "stored_transitions": c.stored_transitions,
                     "iterations": int(sol.iterations), "upper_iterations": int(sol.upper_iterations)},
        )
        actions = block_actions(abstract, certified.player1)
        strategy = BlockStrategy(abstract=abstract, actions=actions, world=world, tables=tables)
        result.strategy = strategy
        if options.lift:
            with progress.phase("build lifted"):
                lifted = build_lifted_chain(world, tables, abstract, actions)
            with progress.phase("solve lifted"):
                lv = certify_chain(lifted.chain, options.precision)
            strategy.lifted = lifted
            lo, hi = lv.interval(lifted.chain.initial)
            result.lifted = ModelResult(
                states=lifted.chain.n_states, choices=None, transitions=lifted.chain.n_transitions,
                value=lo, lower=lo, upper=hi,
                build_seconds=progress.times["build lifted"], solve_seconds=progress.times["solve lifted"],
                details=chain_details(lv),
            )
        if options.mdp:
            with progress.phase("build mdp"):
                mdp = build_world_mdp(world)
            with progress.phase("solve mdp"):
                ms = solve_game(mdp.game, precision=options.precision, method="gauss-seidel", at_initial=True)
            lo, hi = ms.interval(mdp.game.initial)
            result.mdp = ModelResult(
                states=mdp.game.n_states, choices=mdp.game.n_choices, transitions=mdp.game.n_transitions,
                value=hi, lower=lo, upper=hi,
                build_seconds=progress.times["build mdp"], solve_seconds=progress.times["solve mdp"],
                details={"iterations": int(ms.iterations), "upper_iterations": int(ms.upper_iterations)},
            )
        if options.naive:
            with progress.phase("build naive"):
                naive = build_fixed_policy_chain(world, naive_actions(world))
            with progress.phase("solve naive"):
                nv = certify_chain(naive.game, options.precision)
            lo, hi = nv.interval(naive.game.initial)
            result.naive = ModelResult(
                states=naive.game.n_states, choices=None, transitions=naive.game.n_transitions,
                value=lo, lower=lo, upper=hi,
                build_seconds=progress.times["build naive"], solve_seconds=progress.times["solve naive"],
                details=chain_details(nv),
            )
        result.times = dict(progress.times)
        check_bounds(result)
        return result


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
