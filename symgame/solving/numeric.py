"""Value iteration for reach-avoid objectives on turn-based stochastic games and MDPs.

Paper section 2 (Definitions "Probabilistic Game" and "PG Strategy"; the specification
``P [ !bad U goal ]``, Player 1 maximises, Player 2 minimises; docs/semantics.md section 3: goal
wins over bad). The value is the least fixpoint of the Bellman operator::

    V(s) = 1                                  s goal
    V(s) = 0                                  s bad, not goal
    V(s) = max_a sum_s' P(s, a, s') V(s')     s a Player-1 state
    V(s) = min_a sum_s' P(s, a, s') V(s')     s a Player-2 state

`solve_game` first decides the value-0 and value-1 states exactly by graph fixpoints
(`symgame.solving.qualitative`), then runs interval iteration on the undecided states
(`symgame.solving.interval`): a lower iterate from 0, increasing to the least fixpoint, and
an upper iterate from 1 with end-component deflation, decreasing to the value, until they
are ``precision`` apart at the initial state. Both are sound bounds at every sweep.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from symgame.solving.bellman import (
    MAX_BLOCKS,
    MIN_BLOCK_STATES,
    BellmanSystem,
    Extrapolation,
    layer_bounds,
    sort_within_blocks,
)
from symgame.solving.certify import Certified, certify_rounds
from symgame.solving.interval import ROUNDING_PER_SWEEP, closed_rows, interval_iteration
from symgame.solving.qualitative import (
    ChoiceGraph,
    SolvingError,
    almost_sure_attractor,
    positive_attractor,
)
from symgame.solving.sparse import PLAYER2, SparseGame
from symgame.solving.strategy import fix_strategies, guaranteeing_strategy, optimal_strategies

METHODS = ("jacobi", "gauss-seidel")
"""Allowed ``method`` values of `solve_game`."""

DEFAULT_MAX_ITERATIONS = 100_000
"""Sweep limit of `solve_game` unless the caller gives one."""

__all__ = ["MAX_BLOCKS", "MIN_BLOCK_STATES", "METHODS", "Analysis", "BellmanSystem", "CertifiedGame", "Extrapolation",
           "GameSolution", "certified_game", "mdp_max_reach", "solve_game"]


@dataclass(frozen=True, eq=False)
class Analysis:
    """What `solve_game` learnt of a game's graph, kept to read strategies off without redoing it:
    the choice graph and the ranks of the almost-sure attractor (`optimal_strategies`)."""

    game: SparseGame
    graph: ChoiceGraph
    almost_sure_ranks: np.ndarray
    relative: bool = False


@dataclass(frozen=True, eq=False)
class GameSolution:
    """The result of `solve_game`.

    ``lower[s] <= value(s) <= upper[s]`` for every state (both exact outside the undecided
    states: 1 on ``almost_sure``, 0 outside ``positive``); ``values`` is ``lower``, the
    guaranteed direction. ``player1_strategy[s]`` is the global choice row Player 1 takes at
    ``s`` (-1 at Player-2 states), chosen from the lower iterate; ``player2_strategy`` the
    same for Player 2. ``iterations`` counts sweeps of the lower iterate, ``upper_iterations``
    those of the upper one (over all Player-2 replies, ``replies``); ``converged`` says whether
    ``upper - lower <= precision`` at the initial state; ``stopping_rule`` says so in words.
    """

    values: np.ndarray
    positive: np.ndarray
    almost_sure: np.ndarray
    iterations: int
    converged: bool
    stopping_rule: str
    seconds: float
    method: str
    upper: np.ndarray | None = None
    upper_iterations: int = 0
    replies: int = 0
    precision: float = 0.0
    analysis: Analysis | None = field(default=None, repr=False)
    """The game and its graph analysis, from which the strategies are read off on first use."""

    @cached_property
    def strategies(self) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(player1_strategy, player2_strategy)`` (`optimal_strategies` of ``values``), computed once."""
        a = self.analysis
        if a is None:
            raise SolvingError("this solution keeps no analysis to read strategies off")
        return optimal_strategies(a.game, self.values, self.positive, self.almost_sure, self.precision,
                                  relative=a.relative, almost_sure_ranks=a.almost_sure_ranks, graph=a.graph)

    @property
    def player1_strategy(self) -> np.ndarray:
        """Return Player 1's strategy: per state the global choice row (-1 at Player-2 states)."""
        return self.strategies[0]

    @property
    def player2_strategy(self) -> np.ndarray:
        """Return Player 2's strategy: per state the global choice row (-1 at Player-1 states)."""
        return self.strategies[1]

    @property
    def lower(self) -> np.ndarray:
        """Return the lower bounds (the same array as ``values``)."""
        return self.values

    def interval(self, state: int) -> tuple[float, float]:
        """Return ``(lower, upper)`` of ``state``."""
        upper = self.values if self.upper is None else self.upper
        return float(self.values[state]), float(upper[state])


def solve_game(
    game: SparseGame,
    *,
    precision: float | None = None,
    tolerance: float | None = None,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    method: str = "jacobi",
    relative: bool = False,
    blocks: int | None = None,
    at_initial: bool = False,
) -> GameSolution:
    """Return certified bounds on the values of ``P [ !bad U goal ]`` and strategies of both players.

    Value-0 and value-1 states are decided by graph fixpoints; on the undecided states a
    lower iterate from 0 and an upper iterate from 1 (with end-component deflation and, in a
    game, a Player-2 reply to the lower iterate: `symgame.solving.interval`) run until
    ``upper - lower <= precision`` at every undecided state (``at_initial``: at the initial
    state only, what the engines certify), or ``max_iterations`` sweeps.
    ``tolerance`` is the old name of ``precision`` (default 1e-8). ``relative`` makes the
    strategies' tie rule relative to the value (`optimal_strategies`); the stopping rule
    is always absolute.

    ``method="jacobi"``: every sweep computes all states from the previous iterate.
    ``method="gauss-seidel"``: block Gauss-Seidel -- the undecided states are ordered by
    their distance (attractor rank) to goal and cut into blocks, by default one per rank
    layer (small layers merged, `symgame.solving.bellman.layer_bounds`), or into ``blocks``
    consecutive blocks of equal size; each block is updated from the newest values of the
    blocks before it, so values propagate outwards from goal within a sweep. Both iterates
    are monotone (lower increasing, upper decreasing) under either method.
    """
    start = time.perf_counter()
    if precision is None:
        precision = 1e-8 if tolerance is None else tolerance
    if method not in METHODS:
        raise SolvingError(f"unknown method {method!r}, allowed are {METHODS}")
    if not precision > 0:
        raise SolvingError(f"precision must be > 0, got {precision}")
    if max_iterations < 0:
        raise SolvingError(f"max_iterations must be >= 0, got {max_iterations}")
    if blocks is not None and blocks < 1:
        raise SolvingError(f"blocks must be >= 1, got {blocks}")
    graph = ChoiceGraph.of(game)
    positive = positive_attractor(game, graph)
    almost_sure = almost_sure_attractor(game, graph, positive.states)
    values = almost_sure.states.astype(np.float64)
    upper = values.copy()
    undecided = positive.states & ~almost_sure.states
    states = np.flatnonzero(undecided)
    if method == "gauss-seidel":
        # goal-near states first: their values feed the later blocks within the same sweep
        states = states[np.argsort(positive.ranks[states], kind="stable")]
    lower_sweeps = upper_sweeps = replies = 0
    if states.size == 0:
        converged = True
        rule = "no undecided states: every value was decided exactly by graph analysis"
    else:
        bounds = None
        if method == "gauss-seidel":
            if blocks is None:
                bounds = layer_bounds(positive.ranks[states])
            else:
                count = min(blocks, states.size)
                bounds = np.linspace(0, states.size, count + 1).round().astype(np.int64)
            states = sort_within_blocks(states, bounds, graph.row_start[states + 1] - graph.row_start[states])
        system = BellmanSystem.build(game, states, almost_sure.states, graph)
        where = np.flatnonzero(states == game.initial)
        # an initial state decided by the graph analysis is exact already; then every state
        # is watched instead, so that the strategy still comes from a converged lower iterate
        watch = int(where[0]) if where.size and at_initial else None
        run = interval_iteration(system, bounds, closed_rows(graph, states, undecided), watch, precision,
                                 max_iterations)
        values[states] = run.lower
        upper[states] = run.upper
        lower_sweeps, upper_sweeps, replies = run.lower_sweeps, run.upper_sweeps, run.replies
        converged = run.converged
        at = "the initial state" if watch is not None else "every undecided state"
        if converged:
            rule = (f"interval iteration: stopped when upper - lower = {run.gap:.3g} <= {precision:g} at {at} "
                    f"({lower_sweeps} lower sweeps, {upper_sweeps} upper sweeps, {replies} Player-2 "
                    f"repl{'y' if replies == 1 else 'ies'}); both bounds are sound")
        else:
            rule = (f"not converged: upper - lower = {run.gap:.3g} > {precision:g} at {at} after "
                    f"{lower_sweeps} sweeps (the limit); both bounds are still sound")
    # the strategies (`optimal_strategies`) are read off when first asked for: `certified_game`
    # usually needs only the guaranteeing strategy (docs/performance.md)
    return GameSolution(
        values=values,
        positive=positive.states,
        almost_sure=almost_sure.states,
        iterations=lower_sweeps,
        converged=converged,
        stopping_rule=rule,
        seconds=time.perf_counter() - start,
        method=method,
        upper=upper,
        upper_iterations=upper_sweeps,
        replies=replies,
        precision=precision,
        analysis=Analysis(game=game, graph=graph, almost_sure_ranks=almost_sure.ranks, relative=relative),
    )


def mdp_max_reach(mdp: SparseGame, **options: object) -> GameSolution:
    """Return `solve_game` of an MDP (a game without Player-2 states): ``Pmax [ !bad U goal ]``."""
    if np.any(np.asarray(mdp.player) == PLAYER2):
        s = int(np.flatnonzero(np.asarray(mdp.player) == PLAYER2)[0])
        raise SolvingError(f"state {s} belongs to Player 2; an MDP has Player-1 states only")
    return solve_game(mdp, **options)  # type: ignore[arg-type]


CertifiedGame = Certified
"""`certified_game`'s result: ``run`` a `GameSolution`, ``strategy`` Player 1's action per state."""


def certified_game(
    game: SparseGame, *, precision: float, method: str = "gauss-seidel", max_rounds: int = 4,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> CertifiedGame:
    """Return a strategy for Player 1 and an interval of width ``<= precision`` at the initial
    state whose lower end that strategy is certified to guarantee.

    The game is solved by interval iteration to ``precision``. A strategy read off the
    lower iterate by the usual tie rule can guarantee less than the iterate (choices that
    look tied are not), so `guaranteeing_strategy` picks safe progress choices, which
    provably guarantee the lower iterate. Where that rule finds no strategy, the usual one
    is evaluated instead: the game with Player 1 fixed to it is solved by interval
    iteration, and its lower bound is reported (``strategy value <= game value <=
    upper``); if the interval is then wider than ``precision``, the game is solved again
    ten times tighter, up to ``max_rounds``.
    """
    def bounds(sol: GameSolution) -> tuple[float, float]:
        return float(sol.values[game.initial]), float(sol.upper[game.initial])

    def guarantee(sol: GameSolution, eps: float) -> np.ndarray | None:
        # `rounding`: the float64 error of evaluating P lower once (the iterate itself was
        # already widened downwards by the rounding allowance of its sweeps)
        # the graph analysis of the solve is reused (the same graph and ranks would be recomputed)
        a = sol.analysis
        return guaranteeing_strategy(game, sol.values, sol.positive, sol.almost_sure, eps, rounding=ROUNDING_PER_SWEEP,
                                     almost_sure_ranks=a.almost_sure_ranks, graph=a.graph)

    return certify_rounds(
        precision, max_rounds, bounds=bounds, guarantee=guarantee, iterate="lower iterate",
        describe=lambda sol: (sol.stopping_rule, sol.iterations, sol.upper_iterations),
        solve=lambda eps: solve_game(game, precision=eps, method=method, at_initial=True,
                                     max_iterations=max_iterations),
        tie=lambda sol, eps: sol.player1_strategy,
        evaluate=lambda sigma: solve_game(fix_strategies(game, player1=sigma), precision=precision / 2, method=method,
                                          at_initial=True, max_iterations=max_iterations))
