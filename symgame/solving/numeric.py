"""Value iteration for reach-avoid objectives on turn-based stochastic games and MDPs.

Paper section 2 (Definitions "Probabilistic Game" and "PG Strategy"; the specification
``P [ !bad U goal ]``, Player 1 maximises, Player 2 minimises; docs/semantics.md section 3: goal
wins over bad). The value is the least fixpoint of the Bellman operator::

    V(s) = 1                                  s goal
    V(s) = 0                                  s bad, not goal
    V(s) = max_a sum_s' P(s, a, s') V(s')     s a Player-1 state
    V(s) = min_a sum_s' P(s, a, s') V(s')     s a Player-2 state

`solve_game` first decides the value-0 and value-1 states exactly by graph fixpoints
(`symgame.solving.qualitative`), then iterates from below (0 on the undecided states), so
the iterates increase monotonically to the least fixpoint: every iterate is a lower bound,
but the stopping rule "small change between sweeps" is not a sound error bound.

Design note for interval iteration (not implemented yet): `BellmanSystem` is the operator on
the undecided states only; an upper iterate started from 1 converges to the value only once
Player 1's end components inside the undecided states are collapsed (or deflated), which
would become a second `BellmanSystem` built from the same submatrix.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from symgame.solving.bellman import (
    MAX_BLOCKS,
    MIN_BLOCK_STATES,
    BellmanSystem,
    Extrapolation,
    change,
    iterate_blocks,
    layer_bounds,
    sort_within_blocks,
)
from symgame.solving.qualitative import (
    ChoiceGraph,
    SolvingError,
    almost_sure_attractor,
    positive_attractor,
)
from symgame.solving.sparse import PLAYER2, SparseGame
from symgame.solving.strategy import optimal_strategies

METHODS = ("jacobi", "gauss-seidel")
"""Allowed ``method`` values of `solve_game`."""

DEFAULT_MAX_ITERATIONS = 100_000
"""Sweep limit of `solve_game` unless the caller gives one."""

__all__ = ["MAX_BLOCKS", "MIN_BLOCK_STATES", "METHODS", "BellmanSystem", "Extrapolation", "GameSolution",
           "mdp_max_reach", "solve_game"]


@dataclass(frozen=True, eq=False)
class GameSolution:
    """The result of `solve_game`.

    ``values[s]`` is the (lower approximation of the) value of ``s``: exactly 1 on
    ``almost_sure``, exactly 0 outside ``positive``. ``player1_strategy[s]`` is the global
    choice row Player 1 takes at ``s`` (-1 at Player-2 states), ``player2_strategy`` the
    same for Player 2. ``iterations`` counts sweeps over the undecided states;
    ``converged`` says whether the stopping rule fired before ``max_iterations``;
    ``stopping_rule`` says in words what was checked.
    """

    values: np.ndarray
    player1_strategy: np.ndarray
    player2_strategy: np.ndarray
    positive: np.ndarray
    almost_sure: np.ndarray
    iterations: int
    converged: bool
    stopping_rule: str
    seconds: float
    method: str

    @property
    def n_undecided(self) -> int:
        """Return the number of states whose value needed numeric iteration."""
        return int((self.positive & ~self.almost_sure).sum())


def solve_game(
    game: SparseGame,
    *,
    tolerance: float = 1e-8,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    method: str = "jacobi",
    relative: bool = False,
    blocks: int | None = None,
) -> GameSolution:
    """Return the values of ``P [ !bad U goal ]`` and optimal strategies of both players.

    Value-0 and value-1 states are decided by graph fixpoints; the undecided states are
    iterated from 0 until the largest change of one sweep is below ``tolerance`` (absolute,
    or relative to the new value if ``relative``), or ``max_iterations`` sweeps.

    ``method="jacobi"``: every sweep computes all states from the previous iterate.
    ``method="gauss-seidel"``: block Gauss-Seidel -- the undecided states are ordered by
    their distance (attractor rank) to goal and cut into blocks, by default one per rank
    layer (small layers merged, `symgame.solving.bellman.layer_bounds`), or into ``blocks``
    consecutive blocks of equal size; each block is updated from the newest values of the
    blocks before it. Each sweep costs about one Jacobi sweep; values propagate outwards from goal within a sweep. Both methods start
    below the least fixpoint and increase monotonically to it (block Gauss-Seidel dominates
    Jacobi sweep by sweep).
    """
    start = time.perf_counter()
    if method not in METHODS:
        raise SolvingError(f"unknown method {method!r}, allowed are {METHODS}")
    if not tolerance > 0:
        raise SolvingError(f"tolerance must be > 0, got {tolerance}")
    if max_iterations < 0:
        raise SolvingError(f"max_iterations must be >= 0, got {max_iterations}")
    if blocks is not None and blocks < 1:
        raise SolvingError(f"blocks must be >= 1, got {blocks}")
    graph = ChoiceGraph.of(game)
    positive = positive_attractor(game, graph)
    almost_sure = almost_sure_attractor(game, graph, positive.states)
    values = almost_sure.states.astype(np.float64)
    undecided = positive.states & ~almost_sure.states
    states = np.flatnonzero(undecided)
    if method == "gauss-seidel":
        # goal-near states first: their values feed the later blocks within the same sweep
        states = states[np.argsort(positive.ranks[states], kind="stable")]
    kind = "absolute" if not relative else "relative to the new value"
    if states.size == 0:
        iterations, converged = 0, True
        rule = "no undecided states: every value was decided exactly by graph analysis"
    else:
        if method == "jacobi":
            system = BellmanSystem.build(game, states, almost_sure.states, graph)
            x, iterations, estimate = _iterate_jacobi(system, tolerance, max_iterations, relative)
        else:
            if blocks is None:
                bounds = layer_bounds(positive.ranks[states])
            else:
                count = min(blocks, states.size)
                bounds = np.linspace(0, states.size, count + 1).round().astype(np.int64)
            states = sort_within_blocks(states, bounds, graph.row_start[states + 1] - graph.row_start[states])
            system = BellmanSystem.build(game, states, almost_sure.states, graph)
            x, iterations, estimate = iterate_blocks(system, bounds, tolerance, max_iterations, relative)
        values[states] = x
        converged = estimate < tolerance
        if converged:
            rule = (f"stopped after {iterations} sweeps when the remaining change, extrapolated "
                    f"geometrically from the last sweeps, was {estimate:.3g} < {tolerance:g} ({kind}); "
                    f"values are lower bounds, the estimate is not a sound bound on their error")
        else:
            rule = (f"not converged: the extrapolated remaining change after sweep {iterations} (the "
                    f"limit) was {estimate:.3g} >= {tolerance:g} ({kind}); values are lower bounds")
    player1, player2 = optimal_strategies(
        game, values, positive.states, almost_sure.states, tolerance, relative=relative,
        almost_sure_ranks=almost_sure.ranks, graph=graph,
    )
    return GameSolution(
        values=values,
        player1_strategy=player1,
        player2_strategy=player2,
        positive=positive.states,
        almost_sure=almost_sure.states,
        iterations=iterations,
        converged=converged,
        stopping_rule=rule,
        seconds=time.perf_counter() - start,
        method=method,
    )


def mdp_max_reach(mdp: SparseGame, **options: object) -> GameSolution:
    """Return `solve_game` of an MDP (a game without Player-2 states): ``Pmax [ !bad U goal ]``."""
    if np.any(np.asarray(mdp.player) == PLAYER2):
        s = int(np.flatnonzero(np.asarray(mdp.player) == PLAYER2)[0])
        raise SolvingError(f"state {s} belongs to Player 2; an MDP has Player-1 states only")
    return solve_game(mdp, **options)  # type: ignore[arg-type]


def _iterate_jacobi(
    system: BellmanSystem, tolerance: float, max_iterations: int, relative: bool
) -> tuple[np.ndarray, int, float]:
    """Return ``(x, sweeps, last change)`` of Jacobi iteration from 0."""
    x = np.zeros(system.states.size)
    stop = Extrapolation(tolerance)
    for sweep in range(1, max_iterations + 1):
        new = system.apply(x)
        largest = change(new, x, relative)
        x = new
        if stop.done(largest):
            return x, sweep, stop.estimate
    return x, max_iterations, stop.estimate
