"""The rounds of a certified game solution, shared by the sparse and the MTBDD checker.

docs/semantics.md section 8 (the game value is a guaranteed lower bound: the reported lower
end must be what the returned Player-1 strategy guarantees). Both checkers solve the game
by interval iteration to a precision ``eps``, then look for a strategy that provably
guarantees the lower iterate (safe progress choices); where none is found they take the
strategy of the usual tie rule, solve the game with Player 1 fixed to it (to
``precision / 2``) and report its lower bound; if the interval is then wider than
``precision`` the game is solved again ten times tighter, up to ``max_rounds``.
`certify_rounds` is that loop over the checker's own solve, strategy and evaluation
functions (sparse arrays or diagrams); `stopping_rule` says in words how it ended.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

Run = TypeVar("Run")
"""A checker's interval iteration result (`GameSolution`, `SymbolicInterval`)."""
Sigma = TypeVar("Sigma")
"""A checker's Player-1 strategy (an action array, a BDD)."""


@dataclass(frozen=True, eq=False)
class Rounds(Generic[Run, Sigma]):
    """The outcome of `certify_rounds`: the last run, its certified strategy and interval."""

    run: Run
    strategy: Sigma
    evaluation: Run | None
    """None when the strategy guarantees the run's lower iterate, else its own evaluation."""
    lower: float
    upper: float
    rounds: int


def certify_rounds(precision: float, max_rounds: int, *,
                   solve: Callable[[float], Run],
                   bounds: Callable[[Run], tuple[float, float]],
                   guarantee: Callable[[Run, float], Sigma | None],
                   tie: Callable[[Run, float], Sigma],
                   evaluate: Callable[[Sigma], Run]) -> Rounds[Run, Sigma]:
    """Return the certified interval of a game (the loop of the module docstring).

    ``solve(eps)`` runs interval iteration to ``eps``; ``bounds(run)`` gives ``(lower,
    upper)`` at the initial state; ``guarantee(run, eps)`` a strategy guaranteeing the
    lower iterate or None; ``tie(run, eps)`` the tie-rule strategy; ``evaluate(sigma)``
    the interval iteration of the game with Player 1 fixed to ``sigma``.
    """
    eps = precision
    rounds = 0
    while True:
        rounds += 1
        run = solve(eps)
        lower, upper = bounds(run)
        sigma = guarantee(run, eps)
        if sigma is not None:
            return Rounds(run=run, strategy=sigma, evaluation=None, lower=lower, upper=upper, rounds=rounds)
        sigma = tie(run, eps)
        ev = evaluate(sigma)
        lower = bounds(ev)[0]
        if upper - lower <= precision or rounds >= max_rounds:
            return Rounds(run=run, strategy=sigma, evaluation=ev, lower=lower, upper=upper, rounds=rounds)
        eps /= 10


def stopping_rule(run_rule: str, iterate: str, evaluation_sweeps: tuple[int, int] | None, rounds: int) -> str:
    """Return in words how `certify_rounds` ended.

    ``run_rule`` is the run's own stopping rule, ``iterate`` what the lower iterate is
    ("lower iterate", "lower ADD"), ``evaluation_sweeps`` the (lower, upper) sweeps of the
    evaluation (None when the strategy guarantees the iterate).
    """
    tail = "" if rounds == 1 else f" after {rounds} rounds of tighter precision"
    if evaluation_sweeps is None:
        how = f"the strategy read off the {iterate} provably guarantees it (safe progress choices)"
    else:
        how = (f"lower bound = the extracted strategy's certified value (Player 1 fixed: "
               f"{evaluation_sweeps[0]} lower, {evaluation_sweeps[1]} upper sweeps)")
    return f"{run_rule}; {how}{tail}"
