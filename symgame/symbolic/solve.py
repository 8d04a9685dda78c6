"""The MTBDD checker's certified game: a strategy and the interval whose lower end it guarantees.

docs/certified.md, "The symbolic engine" (paper section 5): `certified_symbolic_game` runs
the one certification loop of `symgame.solving.certify` with the symbolic interval
iteration (`symgame.symbolic.interval_iteration`), the guaranteeing and tie rules
(`symgame.symbolic.strategy_choice`) and the evaluation with Player 1 fixed. The operator
lives in `symgame.symbolic.operator`, plain value iteration in
`symgame.symbolic.value_iteration`.
"""

from __future__ import annotations

from symgame.solving.certify import Certified, certify_rounds
from symgame.symbolic.interval_iteration import SymbolicInterval, interval_symbolic
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.qualitative import Function
from symgame.symbolic.strategy_choice import fix_player1, guaranteeing_strategy, optimal_strategy
from symgame.symbolic.value_iteration import DEFAULT_MAX_ITERATIONS

__all__ = ["certified_symbolic_game"]


def certified_symbolic_game(
    model: SymbolicModel, *, precision: float, max_rounds: int = 4, max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> Certified[SymbolicInterval, Function]:
    """Return a Player-1 strategy and an interval of width ``<= precision`` at the initial states
    whose lower end the strategy guarantees: `symgame.solving.numeric.certified_game` with
    `interval_symbolic`, `guaranteeing_strategy` and, where that finds none, the tie rule of
    `optimal_strategy` evaluated with Player 1 fixed (`fix_player1`)."""
    from symgame.solving.interval import ROUNDING_PER_SWEEP

    return certify_rounds(
        precision, max_rounds, iterate="lower ADD",
        describe=lambda run: (run.stopping_rule, run.lower_sweeps, run.upper_sweeps),
        solve=lambda eps: interval_symbolic(model, precision=eps, max_iterations=max_iterations),
        bounds=lambda run: (run.lower, run.upper),
        guarantee=lambda run, eps: guaranteeing_strategy(model, run.view, run.lower_values, run.positive,
                                                     run.almost_sure, eps, ROUNDING_PER_SWEEP, run.player2),
        tie=lambda run, eps: optimal_strategy(model, run.view, run.lower_values, run.positive, run.almost_sure, eps,
                                              run.player2),
        evaluate=lambda tie: interval_symbolic(fix_player1(model, tie), precision=precision / 2,
                                               max_iterations=max_iterations))
