"""Qualitative reach-avoid analysis of games, MDPs and Markov chains by graph fixpoints.

Implements the precomputation that every numeric algorithm of `symgame.solving` runs first
(paper section 2, specification ``P [ !bad U goal ]``; docs/semantics.md section 3: a state that is
both goal and bad counts as goal). For a `SparseGame` it decides, without any floating-point
tolerance, which states have value 0 and which have value 1:

* `positive_attractor` -- the least fixpoint ``mu X. goal | pre(X)`` where a Player-1 state
  needs SOME choice with a successor in ``X`` and a Player-2 state needs EVERY choice to have
  one; bad non-goal states never enter. Its complement is exactly the value-0 set.
* `almost_sure_attractor` -- the nested fixpoint
  ``nu Y. mu X. goal | apre(Y, X)`` (value 1), argued in its docstring.

Both return the rank of every state: the BFS layer at which it entered the (last) least
fixpoint. Ranks drive the tie-breaking of optimal strategies (`symgame.solving.strategy`).

All fixpoints are computed work-efficiently: each layer only visits the predecessor choices of
the states that entered in the previous layer (total work linear in the number of transitions
per least fixpoint), vectorised with numpy -- a Python loop runs over layers, never over states.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from symgame.bitmaps import sorted_unique
from symgame.solving.sparse import PLAYER1, PLAYER2, SparseGame


GRAPH_ENV = "SYMGAME_GRAPH"
"""Environment variable choosing the graph searches: ``auto`` (default), ``numba`` or ``numpy``."""

COMPILED_GRAPH_MIN_STATES = 50_000
"""``auto`` runs the compiled searches of `symgame.solving.graph_kernels` from this many states on
(when numba imports): below it numba's import (about 115 MB and 1-3 s per process) costs
more than it saves. Both give the same ranks and components (docs/performance.md)."""


def compiled_graph_kernels(n_states: int):
    """Return the module `symgame.solving.graph_kernels` if a graph of ``n_states`` states is searched
    by it (`GRAPH_ENV`, `COMPILED_GRAPH_MIN_STATES`, numba installed), else None."""
    wanted = os.environ.get(GRAPH_ENV, "auto").strip().lower() or "auto"
    if wanted not in ("auto", "numba", "numpy"):
        raise ValueError(f"{GRAPH_ENV} must be one of auto, numba, numpy, got {wanted!r}")
    if wanted == "numpy" or (wanted == "auto" and n_states < COMPILED_GRAPH_MIN_STATES):
        return None
    from symgame.solving import graph_kernels

    return graph_kernels if graph_kernels.AVAILABLE else None


class SolvingError(ValueError):
    """An input that the solvers of `symgame.solving` cannot handle (bad game, bad option)."""


@dataclass(frozen=True, eq=False)
class ChoiceGraph:
    """The graph structure of a game: who owns which choice, and which successors it can reach.

    ``succ_indptr``/``succ_indices`` list, per choice row, the successor states with positive
    probability (explicit zeros of the matrix are dropped); ``pred_indptr``/``pred_indices``
    list, per state, the choice rows that can reach it. ``existential[s]`` is True for
    Player-1 states (one good choice suffices) and False for Player-2 states (every choice
    must be good). Build it once with `ChoiceGraph.of` and pass it to several analyses.
    """

    row_start: np.ndarray
    owner: np.ndarray
    existential: np.ndarray
    succ_indptr: np.ndarray
    succ_indices: np.ndarray
    pred_indptr: np.ndarray
    pred_indices: np.ndarray

    @classmethod
    def of(cls, game: SparseGame) -> ChoiceGraph:
        """Return the choice graph of ``game``, checking the player and size invariants."""
        validate_game(game)
        m = sp.csr_array(game.matrix)
        positive = m.data > 0
        if not np.all(positive):
            m = sp.csr_array((m.data[positive], m.indices[positive], _filtered_indptr(m, positive)),
                             shape=m.shape)
        counts = np.diff(m.indptr)
        if np.any(counts == 0):
            row = int(np.flatnonzero(counts == 0)[0])
            raise SolvingError(f"choice row {row} has no successor with positive probability")
        structure = sp.csr_array(
            (np.ones(m.nnz, dtype=np.int8), m.indices, m.indptr), shape=m.shape
        )
        transposed = structure.tocsc()
        return cls(
            row_start=np.asarray(game.row_start, dtype=np.int64),
            owner=game.choice_owner(),
            existential=np.asarray(game.player) == PLAYER1,
            # the matrix's own index type (int32 unless it is huge): an int64 copy of every
            # index array costs more than all the fixpoints that read them
            succ_indptr=structure.indptr,
            succ_indices=structure.indices,
            pred_indptr=transposed.indptr,
            pred_indices=transposed.indices,
        )

    @property
    def n_states(self) -> int:
        """Return the number of states."""
        return int(self.existential.shape[0])

    @property
    def n_choices(self) -> int:
        """Return the number of choice rows."""
        return int(self.owner.shape[0])

    def any_successor_in(self, states: np.ndarray) -> np.ndarray:
        """Return, per choice row, whether some successor lies in the boolean set ``states``."""
        return np.logical_or.reduceat(states[self.succ_indices], self.succ_indptr[:-1])

    def min_successor(self, value: np.ndarray) -> np.ndarray:
        """Return, per choice row, the minimum of ``value`` over its successors."""
        return np.minimum.reduceat(value[self.succ_indices], self.succ_indptr[:-1])


@dataclass(frozen=True, eq=False)
class Attractor:
    """The result of a qualitative fixpoint.

    ``states`` is the fixpoint as a boolean mask; ``ranks[s]`` the layer at which ``s``
    entered the least fixpoint (0 for the target, -1 outside). ``outer_iterations`` counts
    the greatest-fixpoint rounds (1 for a plain attractor).
    """

    states: np.ndarray
    ranks: np.ndarray
    outer_iterations: int = 1


def validate_game(game: SparseGame) -> None:
    """Raise `SolvingError` unless ``game`` has consistent sizes, players and choice groups."""
    n = game.n_states
    player = np.asarray(game.player)
    if player.ndim != 1:
        raise SolvingError(f"player must be one-dimensional, got shape {player.shape}")
    wrong = ~np.isin(player, (PLAYER1, PLAYER2))
    if np.any(wrong):
        s = int(np.flatnonzero(wrong)[0])
        raise SolvingError(f"state {s} has player {player[s]}, allowed are {PLAYER1} and {PLAYER2}")
    row_start = np.asarray(game.row_start)
    if row_start.shape != (n + 1,) or row_start[0] != 0 or row_start[-1] != game.n_choices:
        raise SolvingError(
            f"row_start must have {n + 1} entries from 0 to {game.n_choices}, "
            f"got shape {row_start.shape}"
        )
    empty = np.diff(row_start) < 1
    if np.any(empty):
        s = int(np.flatnonzero(empty)[0])
        raise SolvingError(f"state {s} has no choice; every state needs at least one")
    if game.matrix.shape != (game.n_choices, n):
        raise SolvingError(f"matrix shape {game.matrix.shape} != ({game.n_choices}, {n})")
    if np.shape(game.goal) != (n,) or np.shape(game.bad) != (n,):
        raise SolvingError(f"goal and bad must have shape ({n},)")


def failing_states(game: SparseGame) -> np.ndarray:
    """Return the bad states that are not goal states (value 0; goal wins over bad)."""
    return np.asarray(game.bad, dtype=bool) & ~np.asarray(game.goal, dtype=bool)


def attractor(
    graph: ChoiceGraph,
    target: np.ndarray,
    *,
    blocked: np.ndarray | None = None,
    allowed: np.ndarray | None = None,
    existential: np.ndarray | None = None,
) -> np.ndarray:
    """Return the layer ranks of the least fixpoint ``mu X. target | pre(X)`` (-1 outside).

    ``pre(X)``: an existential (Player-1) state joins when one of its ``allowed`` choices has a
    successor in ``X``; a universal (Player-2) state joins when ALL of its choices are
    allowed and every one has a successor in ``X``. ``blocked`` states never join (but a
    blocked target state still has rank 0). Rank ``k`` means: the state entered in layer
    ``k``, so a Player-1 state of rank ``k > 0`` has an allowed choice meeting a rank
    ``< k`` and a Player-2 state has only choices meeting ranks ``< k``. ``existential``
    overrides which states choose existentially (default: the Player-1 states); passing
    the Player-2 states gives Player 2's attractor.
    """
    n = graph.n_states
    exists_at = graph.existential if existential is None else np.asarray(existential, bool)
    target = np.asarray(target, dtype=bool)
    can_join = ~target if blocked is None else ~target & ~np.asarray(blocked, dtype=bool)
    if allowed is None:
        usable = np.ones(graph.n_choices, dtype=bool)
    else:
        usable = np.asarray(allowed, dtype=bool)
        # A universal state with a forbidden choice can never satisfy "every choice".
        some_forbidden = np.logical_or.reduceat(~usable, graph.row_start[:-1])
        can_join &= exists_at | ~some_forbidden
    kernels = compiled_graph_kernels(n)
    if kernels is not None:
        rank = np.empty(n, dtype=np.int64)
        kernels.attractor_layers(graph.row_start, graph.owner, exists_at, graph.pred_indptr, graph.pred_indices,
                                 target, can_join, usable, rank)
        return rank
    rank = np.full(n, -1, dtype=np.int64)
    rank[target] = 0
    needed = np.diff(graph.row_start)
    hit_count = np.zeros(n, dtype=np.int64)
    hit = np.zeros(graph.n_choices, dtype=bool)
    frontier = np.flatnonzero(target)
    layer = 0
    while frontier.size:
        layer += 1
        choices = _gather(graph.pred_indptr, graph.pred_indices, frontier)
        # sorting one layer is cheaper than marking it in a scratch array over all states
        choices = sorted_unique(choices[~hit[choices]])
        if choices.size == 0:
            break
        hit[choices] = True
        owners = graph.owner[choices]
        exists = exists_at[owners]
        by_exists = owners[exists & usable[choices]]
        universal = owners[~exists]
        np.add.at(hit_count, universal, 1)
        by_all = universal[hit_count[universal] == needed[universal]]
        new = np.concatenate([by_exists, by_all])
        new = sorted_unique(new[can_join[new]])
        rank[new] = layer
        can_join[new] = False
        frontier = new
    return rank


def positive_attractor(game: SparseGame, graph: ChoiceGraph | None = None) -> Attractor:
    """Return the states where Player 1 reaches goal (avoiding bad) with positive probability.

    Least fixpoint ``X = goal | (not bad and pre(X))`` with ``pre`` as in `attractor`.
    Outside ``X`` Player 2 has, in every Player-2 state, a choice with all successors
    outside ``X``, and every choice of every Player-1 state outside ``X`` stays outside:
    Player 2 keeps the play surely away from goal, so the value is 0. Inside ``X``, following
    decreasing ranks reaches goal with probability at least ``p_min ** rank`` against every
    Player-2 strategy, so the value is positive.
    """
    graph = ChoiceGraph.of(game) if graph is None else graph
    goal = np.asarray(game.goal, dtype=bool)
    rank = attractor(graph, goal, blocked=failing_states(game))
    return Attractor(states=rank >= 0, ranks=rank)


def almost_sure_attractor(
    game: SparseGame,
    graph: ChoiceGraph | None = None,
    positive: np.ndarray | None = None,
) -> Attractor:
    """Return the value-1 states: Player 1 wins with probability 1 against every Player 2.

    Nested fixpoint (the standard "prob1" of turn-based stochastic games)::

        Y* = nu Y. mu X. goal | (not bad and apre(Y, X))

    where ``apre(Y, X)`` holds at a Player-1 state with SOME choice whose support lies
    within ``Y`` and meets ``X``, and at a Player-2 state whose EVERY choice has support
    within ``Y`` and meeting ``X``. The iteration starts from ``Y_1`` = the positive set
    (the inner fixpoint for ``Y = all states``) and shrinks; the returned ranks are the
    layers of the inner fixpoint of the last (stable) round. Each round also removes
    Player 2's positive attractor of the states that left ``Y``: from there Player 2 visits
    a state of value < 1 with probability bounded away from 0, so those states are not in
    ``AS`` either. Only non-``AS`` states are ever removed and the loop stops at a fixpoint
    of the outer equation, so the result is the same ``Y*`` in fewer rounds.

    Why ``Y*`` is exactly the value-1 set (``AS``):

    * ``Y* <= AS``. Let Player 1 pick, at a state of rank ``k > 0``, a choice with support
      in ``Y*`` meeting rank ``< k``. Every Player-2 choice in ``Y*`` also has support in
      ``Y*`` and meets a lower rank. So the play never leaves ``Y*`` before goal (bad
      non-goal states are never in ``Y*``) and from every state of ``Y*`` goal is reached
      within ``n`` steps with probability at least ``delta = p_min ** n > 0``, whatever
      Player 2 does (even with memory). Hence the probability of never reaching goal is at
      most ``(1 - delta) ** k`` for every ``k``, i.e. 0.
    * ``AS <= Y*``: by induction ``AS <= Y_i``. Call a choice AS-preserving when all its
      successors are in ``AS``. Every choice of a Player-2 state in ``AS`` is
      AS-preserving, and an almost-surely winning Player-1 strategy plays only
      AS-preserving choices (otherwise Player 2 reaches, with positive probability, a
      state from which he holds Player 1 below 1). Let ``X* = mu X. goal | apre(Y_i, X)``
      and suppose ``D = AS \\ X*`` is not empty. As ``AS <= Y_i``, an AS-preserving
      choice has support within ``Y_i``, so at a Player-1 state of ``D`` every
      AS-preserving choice avoids ``X*`` (leads into ``D``), and a Player-2 state of ``D``
      has a choice avoiding ``X*`` (into ``D``). Player 2 plays those choices; against an
      almost-surely winning Player-1 strategy the play then stays in ``D`` forever, and
      ``D`` holds no goal state (goal ``<= X*``) -- a contradiction.
    """
    graph = ChoiceGraph.of(game) if graph is None else graph
    goal = np.asarray(game.goal, dtype=bool)
    inside = positive_attractor(game, graph).states if positive is None else positive.copy()
    rounds = 0
    while True:
        rounds += 1
        leaves = graph.any_successor_in(~inside)
        rank = attractor(graph, goal, blocked=~inside, allowed=~leaves)
        reached = rank >= 0
        if np.array_equal(reached, inside):
            return Attractor(states=reached, ranks=rank, outer_iterations=rounds)
        # Acceleration: states from which Player 2 forces a visit outside `reached` with
        # positive probability (Player 1 universal, Player 2 existential) have value < 1
        # too; dropping them now saves the rounds that would drop them one layer at a time.
        spoiled = attractor(graph, ~reached, blocked=goal, existential=~graph.existential)
        inside = reached & (spoiled < 0)


def positive_states(game: SparseGame) -> np.ndarray:
    """Return the boolean mask of states with positive value (see `positive_attractor`)."""
    return positive_attractor(game).states


def almost_sure_states(game: SparseGame) -> np.ndarray:
    """Return the boolean mask of states with value 1 (see `almost_sure_attractor`)."""
    return almost_sure_attractor(game).states


def chain_almost_sure(graph: ChoiceGraph, goal: np.ndarray, positive: np.ndarray) -> np.ndarray:
    """Return the value-1 states of a Markov chain (one choice per state).

    In a finite chain, ``P [ !bad U goal ] = 1`` exactly at the positive states that cannot
    reach a value-0 state along a path avoiding goal: one backward search instead of the
    nested game fixpoint.
    """
    failing = ~np.asarray(positive, dtype=bool)
    can_fail = attractor(graph, failing, blocked=np.asarray(goal, dtype=bool)) >= 0
    return positive & ~can_fail


def first_in_group(mask: np.ndarray, owner: np.ndarray, n_states: int) -> np.ndarray:
    """Return, per state, the first choice row where ``mask`` holds (-1 where none does)."""
    rows = np.flatnonzero(mask)
    result = np.full(n_states, -1, dtype=np.int64)
    owners = owner[rows]
    # rows ascend, so owners are sorted: a group starts where the owner changes
    first = np.ones(rows.size, dtype=bool)
    first[1:] = owners[1:] != owners[:-1]
    result[owners[first]] = rows[first]
    return result



def _gather(indptr: np.ndarray, indices: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Return the concatenated ``indices[indptr[r]:indptr[r + 1]]`` of all ``rows``."""
    starts = indptr[rows]
    lengths = indptr[rows + 1] - starts
    total = int(lengths.sum())
    if total == 0:
        return np.empty(0, dtype=indices.dtype)
    # offset of entry j of row r = starts[r] + j, built without a loop over rows
    shift = np.repeat(starts - (np.cumsum(lengths) - lengths), lengths)
    return indices[np.arange(total, dtype=np.int64) + shift]


def _filtered_indptr(m: sp.csr_array, keep: np.ndarray) -> np.ndarray:
    """Return the row pointer of ``m`` after dropping the entries where ``keep`` is False."""
    rows = np.repeat(np.arange(m.shape[0]), np.diff(m.indptr))
    counts = np.bincount(rows[keep], minlength=m.shape[0])
    return np.concatenate([[0], np.cumsum(counts)])
