"""Optimal memoryless deterministic strategies of reach-avoid games, and induced chains.

Paper section 2 (Definition "PG Strategy"; memoryless deterministic strategies suffice for
``P [ !bad U goal ]``, Condon 1992). A strategy is an ``int64[n_states]`` array holding, per
state of its player, the GLOBAL row index of the chosen choice in ``game.matrix`` (-1 at the
other player's states).

Choosing a value-maximal choice is not enough for Player 1: on a state of value 1 a
self-loop is "optimal" for the Bellman equation but never reaches goal. `optimal_strategies`
therefore breaks ties by progress (argument in its docstring). For Player 2 any locally
optimal choice is optimal: with Player 2 fixed to value-minimal choices, the value vector
``v`` is still a fixpoint of Player 1's Bellman operator, so Player 1's best reach
probability -- its least fixpoint -- is at most ``v``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from symgame.solving.markov import reach_probabilities
from symgame.solving.qualitative import (
    ChoiceGraph,
    SolvingError,
    almost_sure_attractor,
    attractor,
    first_in_group,
)
from symgame.solving.sparse import PLAYER1, SparseGame

TIE_FACTOR = 10.0
"""A Player-1 choice counts as optimal when within ``TIE_FACTOR * tolerance`` of the best."""


def optimal_strategies(
    game: SparseGame,
    values: np.ndarray,
    positive: np.ndarray,
    almost_sure: np.ndarray,
    tolerance: float,
    *,
    relative: bool = False,
    almost_sure_ranks: np.ndarray | None = None,
    graph: ChoiceGraph | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Return optimal memoryless deterministic strategies ``(player1, player2)``.

    Player 2 takes, per state, the first choice of minimal ``q(a) = P(a) . values``.

    Player 1:

    * value-1 states (``almost_sure``, not goal): a choice with support inside
      ``almost_sure`` that meets a smaller rank of the almost-sure fixpoint
      (``almost_sure_ranks``; recomputed if not given) -- the strategy of the proof in
      `symgame.solving.qualitative.almost_sure_attractor`, exact, no tolerance involved;
    * other positive states: the "optimal" choices are those with
      ``q(a) >= best(s) - TIE_FACTOR * tolerance`` (times ``best(s)`` if ``relative``).
      Ranks of the attractor towards ``almost_sure`` in which Player 1 may only use optimal
      choices (Player 2 any choice) are computed. Among the optimal choices meeting a
      smaller rank, Player 1 takes the first (lowest row, i.e. lowest action) of those
      within ``tolerance`` of the highest ``q``. Not simply the highest: between truly tied
      choices that is decided by rounding noise, so engines that iterate in different
      orders would pick different strategies (with different lifted values) for one game;
    * value-0, goal and bad states: their first choice (nothing to gain).

    Why this attains the value ``v`` (exact values): every state with ``v > 0`` is in the
    restricted attractor. Otherwise let ``M > 0`` be the largest value outside it and ``Z``
    the states outside it with value ``M``: optimal Player-1 choices and some Player-2
    choice of ``Z`` stay in ``Z``, and lowering ``v`` by a small ``eps`` on ``Z`` gives a
    pre-fixpoint of the Bellman operator below ``v`` -- contradicting that ``v`` is its least
    fixpoint. Now fix this strategy and any memoryless Player-2 strategy. ``v`` is
    sub-harmonic on the induced chain (``v <= P v`` off goal/bad), so on a bottom SCC it is
    constant; a bottom SCC without goal/bad and with ``v > 0`` would contain a state of
    minimal rank, whose chosen (Player 1) or every (Player 2) choice leads to a smaller
    rank inside the SCC -- impossible. So almost every play ends in goal, bad or a value-0
    region, and the bounded submartingale ``v(X_t)`` gives ``P(reach goal) >= v(s0)``.

    With floating-point values a truly optimal choice can fall outside the tolerance; a
    positive state that is then missing from the restricted attractor falls back to its
    choice of highest ``q`` (no progress guarantee there).
    """
    graph = ChoiceGraph.of(game) if graph is None else graph
    n = game.n_states
    values = np.asarray(values, dtype=np.float64)
    positive = np.asarray(positive, dtype=bool)
    almost_sure = np.asarray(almost_sure, dtype=bool)
    if values.shape != (n,):
        raise SolvingError(f"values must have shape ({n},), got {values.shape}")
    owner = graph.owner
    is_p1 = graph.existential
    starts = graph.row_start[:-1]
    q = sp.csr_array(game.matrix) @ values
    # per-state best: max for Player 1, min for Player 2 (min = -max of the negation)
    sign = np.where(is_p1, 1.0, -1.0)
    best = sign * np.maximum.reduceat(sign[owner] * q, starts)

    player2 = first_in_group(~is_p1[owner] & (q == best[owner]), owner, n)

    player1 = np.where(is_p1, starts, -1).astype(np.int64)
    goal = np.asarray(game.goal, dtype=bool)

    # value-1 states: stay in the almost-sure set and decrease its rank
    if almost_sure_ranks is None:
        almost_sure_ranks = almost_sure_attractor(game, graph, positive).ranks
    _value_one_choices(graph, goal, almost_sure, almost_sure_ranks, player1)
    big = np.iinfo(np.int64).max

    # other positive states: progress towards the almost-sure set using optimal choices
    undecided = positive & ~almost_sure
    slack = TIE_FACTOR * tolerance * (np.abs(best) if relative else 1.0)
    optimal = q >= (best - slack)[owner]
    allowed = optimal | ~is_p1[owner]
    u_rank = attractor(graph, almost_sure, blocked=~positive, allowed=allowed)
    u_rank = np.where(u_rank >= 0, u_rank, big)
    moves = optimal & (graph.min_successor(u_rank) < u_rank[owner])
    deciders = is_p1 & undecided
    # the first among the progress moves within `tolerance` of the best of them: truly tied
    # moves differ only by rounding noise (far below the tolerance), which must not decide
    score = np.where(moves & deciders[owner], q, -np.inf)
    top = np.maximum.reduceat(score, starts)
    noise = tolerance * (np.abs(top) if relative else 1.0)
    chosen = first_in_group(np.isfinite(score) & (score >= (top - noise)[owner]), owner, n)
    fallback = first_in_group(q == best[owner], owner, n)
    chosen = np.where(chosen >= 0, chosen, fallback)
    player1[deciders] = chosen[deciders]
    return player1, player2


def _value_one_choices(graph: ChoiceGraph, goal: np.ndarray, almost_sure: np.ndarray, almost_sure_ranks: np.ndarray,
                       player1: np.ndarray) -> None:
    """Set ``player1`` on the Player-1 value-1 states that are not goal to their almost-sure choice
    (support inside ``almost_sure``, meeting a smaller rank of the almost-sure fixpoint)."""
    owner = graph.owner
    big = np.iinfo(np.int64).max
    as_rank = np.where(almost_sure, almost_sure_ranks, big)
    stays = ~graph.any_successor_in(~almost_sure)
    progress = stays & (graph.min_successor(as_rank) < as_rank[owner])
    winners = graph.existential & almost_sure & ~goal
    chosen = first_in_group(progress & winners[owner], owner, graph.n_states)
    if np.any(chosen[winners] < 0):
        raise SolvingError("almost_sure is not a fixpoint of the almost-sure attractor")
    player1[winners] = chosen[winners]


def fix_strategies(
    game: SparseGame, player1: np.ndarray | None = None, player2: np.ndarray | None = None
) -> SparseGame:
    """Return ``game`` with the given players restricted to their chosen rows.

    A state of a fixed player keeps only its chosen row; the other player's states keep all
    their choices. Fixing Player 1 gives a game in which only Player 2 still chooses.
    """
    n = game.n_states
    owner = game.choice_owner()
    keep = np.ones(game.n_choices, dtype=bool)
    is_p1 = np.asarray(game.player) == PLAYER1
    for fixed, mine in ((player1, is_p1), (player2, ~is_p1)):
        if fixed is None:
            continue
        fixed = np.asarray(fixed, dtype=np.int64)
        if fixed.shape != (n,):
            raise SolvingError(f"a strategy needs shape ({n},), got {fixed.shape}")
        rows = fixed[mine]
        lo, hi = game.row_start[:-1][mine], game.row_start[1:][mine]
        if np.any((rows < lo) | (rows >= hi)):
            s = int(np.flatnonzero(mine)[np.flatnonzero((rows < lo) | (rows >= hi))[0]])
            raise SolvingError(
                f"strategy picks row {fixed[s]} at state {s}, allowed are rows "
                f"{game.row_start[s]}..{game.row_start[s + 1] - 1}"
            )
        chosen = np.zeros(game.n_choices, dtype=bool)
        chosen[rows] = True
        keep &= ~mine[owner] | chosen
    counts = np.bincount(owner[keep], minlength=n)
    labels = None if game.choice_label is None else np.asarray(game.choice_label)[keep]
    return SparseGame(
        player=np.asarray(game.player).copy(),
        row_start=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        matrix=sp.csr_array(sp.csr_array(game.matrix)[np.flatnonzero(keep)]),
        goal=np.asarray(game.goal, dtype=bool),
        bad=np.asarray(game.bad, dtype=bool),
        initial=game.initial,
        choice_label=labels,
    )


def induced_chain(game: SparseGame, player1: np.ndarray, player2: np.ndarray) -> SparseGame:
    """Return the Markov chain (one row per state) induced by the strategy pair."""
    return fix_strategies(game, player1, player2)


def strategy_value(
    game: SparseGame, player1: np.ndarray, player2: np.ndarray, *, tolerance: float = 1e-12
) -> np.ndarray:
    """Return ``P [ !bad U goal ]`` per state when both players follow the given strategies."""
    return reach_probabilities(induced_chain(game, player1, player2), tolerance=tolerance)


def guaranteeing_strategy(
    game: SparseGame,
    lower: np.ndarray,
    positive: np.ndarray,
    almost_sure: np.ndarray,
    tolerance: float,
    *,
    almost_sure_ranks: np.ndarray | None = None,
    graph: ChoiceGraph | None = None,
    rounding: float = 0.0,
) -> np.ndarray | None:
    """Return a Player-1 strategy that guarantees ``lower`` from every state, or None if this rule finds none.

    ``lower`` must be a lower iterate of value iteration (from 0, so ``lower <= F(lower)``,
    up to ``rounding``). Player 1 plays, on value-1 states, the almost-sure strategy of
    `optimal_strategies`; elsewhere only *safe* choices, those with ``P lower >= lower(s)``
    (``- rounding``), and among them one that decreases the rank of the attractor towards
    the value-1 states in which Player 1 uses safe choices only and Player 2 any choice
    (ties: the first within ``tolerance`` of the best safe progress choice, as in
    `optimal_strategies`). It returns None unless every state with ``lower > 0`` has such a
    rank.

    Why the strategy ``sigma`` guarantees ``lower``: fix any memoryless Player-2 strategy.
    ``lower`` is sub-harmonic on the induced chain (safe choices at Player-1 states, and
    ``lower(s) <= min_b P(s, b) lower`` at Player-2 states), so ``lower(X_t)`` is a bounded
    submartingale. A bottom SCC of the chain holding a state with ``lower > 0`` other than
    goal would contain a state of least rank, whose chosen (Player 1) or every (Player 2)
    choice leads to a smaller rank inside the SCC -- impossible. So almost every play ends
    in goal (``lower = 1``) or among states with ``lower = 0``, and the probability of
    reaching goal is at least ``E lower(X_infinity) >= lower(s0)``. Against memoryful
    Player-2 strategies the same holds (a memoryless best reply exists in the MDP of
    ``sigma``).
    """
    graph = ChoiceGraph.of(game) if graph is None else graph
    n = game.n_states
    lower = np.asarray(lower, dtype=np.float64)
    positive = np.asarray(positive, dtype=bool)
    almost_sure = np.asarray(almost_sure, dtype=bool)
    if almost_sure_ranks is None:
        almost_sure_ranks = almost_sure_attractor(game, graph, positive).ranks
    owner = graph.owner
    is_p1 = graph.existential
    starts = graph.row_start[:-1]
    # the choices of `optimal_strategies` outside the undecided states (its undecided part is
    # computed below only for the states this rule leaves to it)
    player1 = np.where(is_p1, starts, -1).astype(np.int64)
    _value_one_choices(graph, np.asarray(game.goal, dtype=bool), almost_sure, almost_sure_ranks, player1)
    q = sp.csr_array(game.matrix) @ lower
    safe = q >= lower[owner] - rounding
    allowed = safe | ~is_p1[owner]
    rank = attractor(graph, almost_sure, blocked=~positive, allowed=allowed)
    needed = (lower > 0) & ~almost_sure & ~np.asarray(game.goal, dtype=bool)
    if np.any(needed & (rank < 0)):
        return None
    big = np.iinfo(np.int64).max
    rank = np.where(rank >= 0, rank, big)
    moves = safe & (graph.min_successor(rank) < rank[owner])
    deciders = is_p1 & positive & ~almost_sure & (rank < big)
    score = np.where(moves & deciders[owner], q, -np.inf)
    top = np.maximum.reduceat(score, starts)
    chosen = first_in_group(np.isfinite(score) & (score >= (top - tolerance)[owner]), owner, n)
    if np.any(chosen[deciders] < 0):
        return None
    rest = is_p1 & positive & ~almost_sure & ~deciders
    if rest.any():
        # undecided states without a rank here (lower = 0): the tie rule's choice
        tie, _ = optimal_strategies(game, lower, positive, almost_sure, tolerance,
                                    almost_sure_ranks=almost_sure_ranks, graph=graph)
        player1[rest] = tie[rest]
    player1[deciders] = chosen[deciders]
    return player1
