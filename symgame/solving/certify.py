"""The rounds of a certified game solution, shared by the sparse and the MTBDD checker.

docs/semantics.md section 8 (the game value is a guaranteed lower bound: the reported lower
end must be what the returned Player-1 strategy guarantees). Both checkers solve the game
by interval iteration to a precision ``eps``, then look for a strategy that provably
guarantees the lower iterate (safe progress choices); where none is found they take the
strategy of the usual tie rule, solve the game with Player 1 fixed to it (to
``precision / 2``) and report its lower bound; if the interval is then wider than
``precision`` the game is solved again ten times tighter, up to ``max_rounds``.
`certify_rounds` is that loop over the checker's own solve, strategy and evaluation
functions (sparse arrays or diagrams); its `Certified` result says in words how it ended.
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
class Certified(Generic[Run, Sigma]):
    """A game's value interval whose lower end is the guarantee of the returned strategy.

    ``run`` is the game solved by interval iteration (its ``upper`` bounds the game's
    value). ``strategy`` is Player 1's strategy, certified to guarantee ``lower`` at the
    initial state: either because it guarantees the lower iterate everywhere
    (``evaluation`` None) or by ``evaluation``: the game with Player 1 fixed to it, solved
    by interval iteration, whose lower bound is then ``lower``. ``rounds`` counts the
    precisions tried; ``stopping_rule`` says in words how the interval was obtained.
    """

    run: Run
    strategy: Sigma
    evaluation: Run | None
    lower: float
    upper: float
    rounds: int
    stopping_rule: str


def certify_rounds(precision: float, max_rounds: int, *,
                   solve: Callable[[float], Run],
                   bounds: Callable[[Run], tuple[float, float]],
                   guarantee: Callable[[Run, float], Sigma | None],
                   tie: Callable[[Run, float], Sigma],
                   evaluate: Callable[[Sigma], Run],
                   describe: Callable[[Run], tuple[str, int, int]],
                   iterate: str) -> Certified[Run, Sigma]:
    """Return the certified interval of a game (the loop of the module docstring).

    ``solve(eps)`` runs interval iteration to ``eps``; ``bounds(run)`` gives ``(lower,
    upper)`` at the initial state; ``guarantee(run, eps)`` a strategy guaranteeing the
    lower iterate or None; ``tie(run, eps)`` the tie-rule strategy; ``evaluate(sigma)``
    the interval iteration of the game with Player 1 fixed to ``sigma``; ``describe(run)``
    a run's stopping rule and its lower and upper sweeps; ``iterate`` names the lower
    iterate in the stopping rule ("lower iterate", "lower ADD").
    """
    eps = precision
    rounds = 0
    while True:
        rounds += 1
        run = solve(eps)
        lower, upper = bounds(run)
        sigma = guarantee(run, eps)
        if sigma is not None:
            return Certified(run=run, strategy=sigma, evaluation=None, lower=lower, upper=upper, rounds=rounds,
                             stopping_rule=stopping_rule(describe(run)[0], iterate, None, rounds))
        sigma = tie(run, eps)
        ev = evaluate(sigma)
        lower = bounds(ev)[0]
        if upper - lower <= precision or rounds >= max_rounds:
            _, low_sweeps, up_sweeps = describe(ev)
            return Certified(run=run, strategy=sigma, evaluation=ev, lower=lower, upper=upper, rounds=rounds,
                             stopping_rule=stopping_rule(describe(run)[0], iterate, (low_sweeps, up_sweeps), rounds))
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
