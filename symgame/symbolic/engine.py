"""The symbolic engine: BDD construction and MTBDD value iteration, end to end.

Implements `symgame.solver.Engine` with the symbolic constructions of
`symgame.symbolic.construct` (docs/semantics.md sections 5-8: world MDP, abstract game, lifted
chain, naive chain) and the symbolic solvers of `symgame.symbolic.solve` (BDD fixpoints for
the qualitative sets, ADD value iteration ``V(s) = max_a min_c sum_s' P(s,a,c,s') V(s')``,
the strategy as a BDD; every model by interval iteration with a lower and an upper ADD,
`symgame.symbolic.solve.interval_symbolic`). No model is ever enumerated state by state: sizes are minterm
counts. Pure MTBDD iteration is fast when values compress and slow when they do not; the
hybrid engine (`symgame.symbolic.hybrid`) converts to sparse matrices instead.
"""

from __future__ import annotations

from symgame.model import Scenario
from symgame.progress import Progress
from symgame.solver import ModelResult, SolveOptions, SolveResult, check_bounds
from symgame.symbolic.construct import build_lifted_chain, build_naive_chain, build_world_mdp, model_counts, prepare_game
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.solve import certified_symbolic_game, certify_chain, interval_symbolic
from symgame.world.routes import naive_actions


def node_counts(model: SymbolicModel) -> dict[str, int]:
    """Return the DAG sizes of a model's transition ADD and reachable-state BDD."""
    return {"add_nodes": int(model.transitions.dag_size()), "bdd_nodes": int(model.reachable.dag_size)}


def _chain(phase: str, build, progress: Progress, precision: float) -> ModelResult:
    """Return the result of a chain built and certified symbolically (phases ``build/solve <phase>``).

    A lower and an upper ADD are iterated until ``precision`` apart at the initial state
    (`certify_chain`).
    """
    with progress.phase(f"build {phase}"):
        chain = build()
        counts = model_counts(chain)
    with progress.phase(f"solve {phase}"):
        bounds = certify_chain(chain, precision=precision)
    return ModelResult(
        states=counts.states, choices=None, transitions=counts.transitions, value=bounds.lower,
        lower=bounds.lower, upper=bounds.upper,
        build_seconds=progress.times[f"build {phase}"], solve_seconds=progress.times[f"solve {phase}"],
        details={"iterations": int(bounds.iterations), "upper_iterations": int(bounds.iterations),
                 **node_counts(chain)})


class SymbolicEngine:
    """Build every model as BDDs/ADDs and solve it with MTBDD value iteration."""

    name = "symbolic"

    def __init__(self, order: str = "axis") -> None:
        self.order = order

    def solve(self, scenario: Scenario, options: SolveOptions, progress: Progress) -> SolveResult:
        """Return game, lifted, MDP and naive results for ``scenario``."""
        prepared = prepare_game(scenario, options, progress, self.order)
        world, sw, game, counts = prepared.world, prepared.sw, prepared.game, prepared.counts
        result = SolveResult(engine=self.name, engine_reason="", refinement=options.refinement)
        with progress.phase("solve game"):
            cert = certified_symbolic_game(game, precision=options.precision)
        result.stopping_rule = cert.stopping_rule
        run = cert.run
        result.game = ModelResult(
            states=counts.states, choices=counts.choices, transitions=counts.transitions,
            value=cert.lower, lower=cert.lower, upper=cert.upper,
            build_seconds=progress.times["build game"], solve_seconds=progress.times["solve game"],
            details={"player1_states": counts.player1_states, "player2_states": counts.player2_states,
                     "iterations": int(run.lower_sweeps), "upper_iterations": int(run.upper_sweeps),
                     "value_add_nodes": int(run.lower_values.dag_size()), **node_counts(game)},
        )
        result.strategy = cert.strategy
        if options.lift:
            result.lifted = _chain("lifted", lambda: build_lifted_chain(sw, cert.strategy, options.refinement),
                                   progress, options.precision)
        if options.mdp:
            with progress.phase("build mdp"):
                mdp = build_world_mdp(sw)
                mc = model_counts(mdp)
            with progress.phase("solve mdp"):
                ms = interval_symbolic(mdp, precision=options.precision)
            result.mdp = ModelResult(
                states=mc.states, choices=mc.choices, transitions=mc.transitions, value=ms.upper,
                lower=ms.lower, upper=ms.upper,
                build_seconds=progress.times["build mdp"], solve_seconds=progress.times["solve mdp"],
                details={"iterations": int(ms.lower_sweeps), "upper_iterations": int(ms.upper_sweeps),
                         **node_counts(mdp)})
        if options.naive:
            result.naive = _chain("naive", lambda: build_naive_chain(sw, naive_actions(world)), progress,
                                  options.precision)
        result.times = dict(progress.times)
        # every model has a lower and an upper ADD: the checks compare certified intervals
        check_bounds(result)
        return result
