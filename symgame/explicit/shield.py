"""Safety shields from the explicit abstract game (docs/semantics.md sections 6 to 8).

A shield tells an agent, in every block of the (refined) abstract game at R's turn, which
movements it may take. Its guarantee is the value of the game in which **Player 1 plays
against itself**: at R's turn the *worst* allowed movement is taken (an agent that obeys
the shield but is otherwise arbitrary, including one that loops), and Player 2 still picks
the concrete state. Writing ``A(b)`` for the allowed set of block ``b`` and ``W`` for the
least fixpoint of::

    W(b) = min_{a in A(b)} Q_W(b, a)              b at R's turn
    W(s) = min_c sum_s' P(s, c, s') W(s')          s a Player-2 state (as in the game)
    Q_W(b, a) = sum_s' P(b, a, s') W(s')

``W(b0)`` at the initial block is a lower bound on ``P [ !collision U goal ]`` of every
agent that obeys the shield on the world POMDP (the abstraction's soundness argument of
docs/semantics.md section 8 applies to every strategy that picks its movements inside
``A``, memoryful or randomised, because each of them is one Player-1 behaviour of the
game restricted to ``A``, and the minimum over ``A`` is below all of them).

The allowed sets are the fixpoint of `shield_sets` for an internal threshold ``tau``:

1. ``A_0(b) = {a : Q_V(b, a) >= tau} & C(b)``, plus ``sigma(b)``, with ``V`` the game
   value; the start rule picks ``C``: ``value`` every movement, ``route`` (the default)
   the movements that shorten R's route to the goal (`route_rows`: they form no cycle,
   where ``value`` lets nearly every block lie on a cycle of turns, so that its fixpoint
   keeps little more than ``sigma``);
2. solve the game above for ``A_k``, giving ``W_k``;
3. ``A_{k+1}(b) = {a in A_k(b) : Q_{W_k}(b, a) >= tau}``; where this is empty, the
   fallback ``{sigma(b)}``, the game strategy's own movement (a best one, and it
   progresses: its Player-1-only play attains ``V``);
4. repeat until stable (the sets only shrink).

Turning in place forever is caught in step 2: a cycle of allowed turns has value 0 in the
least fixpoint, so the turns that close it drop out. With ``tau = p`` the result can still
fall short of ``p`` at ``b0``: an allowed movement of value ``>= p`` may lead to blocks
whose permissive sets lower their value below what that movement needed. `compute_shield`
then raises ``tau`` (bisection in ``[p, 1]``) until ``W(b0) >= p``; at ``tau > 1`` every
set is the fallback, so ``W = V`` and the search ends whenever ``V(b0) >= p``. An allowed
movement that is not a fallback has ``Q_V >= Q_W >= tau >= p``; a fallback is a best
movement of its block.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from symgame.explicit.controllers import _observation_of_key, _observation_radix
from symgame.explicit.game import AbstractGame, is_absorbing
from symgame.model import Refinement, Scenario
from symgame.shield_tables import ShieldTables
from symgame.results import InternalError, ModelTooLarge, UnsupportedError
from symgame.solving import PLAYER2, SparseGame, solve_game
from symgame.world import World
from symgame.world.routes import robot_distances

COMPARE_SLACK = 1e-9
"""Values within this of the threshold count as reaching it (value iteration's rounding)."""

BISECTION_STEPS = 12
"""Steps of the search for the internal threshold (``1 / 2**12`` of ``[p, 1]``)."""


@dataclass(frozen=True, eq=False)
class ShieldSets:
    """The allowed sets of one threshold: a mask over the game's choice rows, and its values.

    ``allowed[r]`` is meaningful for the rows of R's decisions (``decision_row``);
    ``worst`` is ``W`` per game state, ``q_worst`` is ``Q_W`` per row and ``fallback``
    marks the blocks whose set is the strategy's movement alone.
    """

    threshold: float
    allowed: np.ndarray
    worst: np.ndarray
    q_worst: np.ndarray
    fallback: np.ndarray
    iterations: int


@dataclass(frozen=True, eq=False)
class ShieldResult:
    """Everything a `symgame.shield_tables.ShieldTables` is made of, per block of the game."""

    sets: ShieldSets
    threshold: float
    game_value: float
    guaranteed: float
    q_game: np.ndarray
    decision_row: np.ndarray
    strategy_row: np.ndarray


def decision_rows(abstract: AbstractGame, world: World) -> np.ndarray:
    """Return a mask over choice rows: the rows of R's movements in non-absorbing blocks."""
    game = abstract.game
    p, t, status = abstract.space.decode(abstract.block_keys)
    goal, collision = is_absorbing(world, abstract.space, p, status)
    decide = np.zeros(game.n_states, dtype=bool)
    decide[: abstract.n_blocks] = (t == 0) & ~goal & ~collision
    return decide[game.choice_owner()]


def _restricted(game: SparseGame, keep: np.ndarray, decision_state: np.ndarray) -> SparseGame:
    """Return the game with only the rows ``keep`` and R's decisions played by the minimiser."""
    owner = game.choice_owner()
    rows = np.flatnonzero(keep)
    counts = np.bincount(owner[rows], minlength=game.n_states)
    row_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    player = np.where(decision_state, PLAYER2, game.player).astype(np.int8)
    label = None if game.choice_label is None else game.choice_label[rows]
    return SparseGame(player=player, row_start=row_start, matrix=game.matrix[rows], goal=game.goal, bad=game.bad,
                      initial=game.initial, choice_label=label)


def shield_sets(game: SparseGame, decision: np.ndarray, strategy_row: np.ndarray, q_game: np.ndarray, tau: float,
                tolerance: float = 1e-8, max_rounds: int = 1000, candidates: np.ndarray | None = None) -> ShieldSets:
    """Return the fixpoint of allowed sets for internal threshold ``tau`` (module docstring, steps 1-4).

    ``decision`` masks R's decision rows, ``strategy_row`` marks the strategy's row of each
    decision (the fallback), ``q_game`` is ``Q_V`` per row. ``candidates`` (a row mask)
    narrows step 1 to those rows and the strategy's (the ``route`` rule); ``None``: every row.
    """
    owner = game.choice_owner()
    decision_state = np.zeros(game.n_states, dtype=bool)
    decision_state[owner[decision]] = True
    allowed = decision & (q_game >= tau - COMPARE_SLACK)
    if candidates is not None:
        allowed &= candidates | strategy_row
    allowed = _with_fallback(allowed, decision, strategy_row, owner, game.n_states)
    for rounds in range(1, max_rounds + 1):
        sol = solve_game(_restricted(game, allowed | ~decision, decision_state), tolerance=tolerance,
                         method="gauss-seidel")
        q_worst = game.matrix @ sol.values  # Q_W(b, a) = sum_s' P(b, a, s') W(s')
        keep = allowed & (q_worst >= tau - COMPARE_SLACK)
        keep = _with_fallback(keep, decision, strategy_row, owner, game.n_states)
        if np.array_equal(keep, allowed):
            counts = np.bincount(owner[allowed & ~strategy_row], minlength=game.n_states)
            only_strategy = decision_state & (counts == 0)
            # a fallback is a set that the threshold emptied: its one movement is below tau
            below = np.bincount(owner[allowed & (q_worst < tau - COMPARE_SLACK)], minlength=game.n_states) > 0
            return ShieldSets(threshold=tau, allowed=allowed, worst=sol.values, q_worst=q_worst,
                              fallback=only_strategy & below, iterations=rounds)
        allowed = keep
    raise InternalError(f"the shield fixpoint did not stabilise in {max_rounds} rounds")


def _with_fallback(allowed: np.ndarray, decision: np.ndarray, strategy_row: np.ndarray, owner: np.ndarray,
                   n_states: int) -> np.ndarray:
    """Return ``allowed`` where every decision left without a row gets the strategy's row."""
    has = np.bincount(owner[allowed], minlength=n_states) > 0
    return allowed | (decision & strategy_row & ~has[owner])


def route_rows(abstract: AbstractGame, world: World) -> np.ndarray:
    """Return a mask over choice rows: R's movements that shorten its route to the goal.

    Distances are `symgame.world.routes.robot_distances` (R's world graph, movers ignored).
    Every such movement lowers the distance by one, so no cycle of blocks consists of them.
    """
    game = abstract.game
    owner = game.choice_owner()
    rows = np.flatnonzero(owner < abstract.n_blocks)
    p, _, _ = abstract.space.decode(abstract.block_keys[owner[rows]])
    label = game.choice_label[rows]
    ok = (label >= 0) & (label < world.robot.succ.shape[1])
    nxt = np.where(ok, world.robot.succ[p, np.where(ok, label, 0)], -1)
    dist = robot_distances(world)
    out = np.zeros(game.n_choices, dtype=bool)
    out[rows] = ok & (nxt >= 0) & (dist[p] > 0) & (dist[np.maximum(nxt, 0)] == dist[p] - 1)
    return out


RULES = ("route", "value")
"""Start sets of the fixpoint: ``route`` (default) or ``value`` (every movement of value >= p)."""


def compute_shield(abstract: AbstractGame, world: World, threshold: float, tolerance: float = 1e-8,
                   rule: str = "route") -> ShieldResult:
    """Return the shield of ``abstract`` for threshold ``threshold`` (module docstring).

    ``rule``: the start set of the fixpoint, ``"route"`` (movements of value >= p that
    shorten R's route, and the strategy's movement) or ``"value"`` (every movement of
    value >= p, and the strategy's movement).
    """
    if not 0.0 <= threshold <= 1.0:
        raise ValueError(f"threshold {threshold} outside [0, 1]")
    if rule not in RULES:
        raise ValueError(f"unknown shield rule {rule!r}, expected one of {', '.join(RULES)}")
    game = abstract.game
    sol = solve_game(game, tolerance=tolerance, method="gauss-seidel")
    q_game = game.matrix @ sol.values  # Q_V(b, a)
    decision = decision_rows(abstract, world)
    strategy_row = np.zeros(game.n_choices, dtype=bool)
    chosen = sol.player1_strategy[: abstract.n_blocks]
    chosen = chosen[chosen >= 0]
    strategy_row[chosen] = True
    strategy_row &= decision
    owner = game.choice_owner()
    if np.any(np.bincount(owner[strategy_row], minlength=game.n_states)[owner[decision]] != 1):
        raise InternalError("the game strategy does not pick exactly one movement per decision")
    b0 = game.initial
    value = float(sol.values[b0])
    cand = route_rows(abstract, world) if rule == "route" and threshold > 0 else None
    sets = shield_sets(game, decision, strategy_row, q_game, threshold, tolerance, candidates=cand)
    if sets.worst[b0] < threshold - COMPARE_SLACK and value >= threshold - COMPARE_SLACK:
        # raise the internal threshold until the guarantee holds (module docstring)
        lo, hi = threshold, 1.0 + 1e-6
        best = shield_sets(game, decision, strategy_row, q_game, hi, tolerance, candidates=cand)
        for _ in range(BISECTION_STEPS):
            mid = (lo + hi) / 2
            trial = shield_sets(game, decision, strategy_row, q_game, mid, tolerance, candidates=cand)
            if trial.worst[b0] >= threshold - COMPARE_SLACK:
                hi, best = mid, trial
            else:
                lo = mid
        sets = best
    return ShieldResult(sets=sets, threshold=threshold, game_value=value, guaranteed=float(sets.worst[b0]),
                        q_game=q_game, decision_row=decision, strategy_row=strategy_row)


def shield_tables(abstract: AbstractGame, world: World, result: ShieldResult):
    """Return the `symgame.shield_tables.ShieldTables` of a computed shield (memory = block)."""
    game, nb = abstract.game, abstract.n_blocks
    space = abstract.space
    F = space.n_cells
    p, t, status = space.decode(abstract.block_keys)
    seen = np.where(status < F, status, F)  # known-but-invisible and far both look "far"
    okeys = _observation_radix(world).encode(p, t, *seen.T)
    ukeys, block_obs = np.unique(okeys, return_inverse=True)
    observations = [_observation_of_key(world, int(k)) for k in ukeys]  # output formatting only
    # successor blocks of every row; a relay row leads to a Player-2 state whose rows lead to blocks
    m = game.matrix
    owner = game.choice_owner()
    row_of_entry = np.repeat(np.arange(game.n_choices), np.diff(m.indptr))
    dst = m.indices.astype(np.int64)
    relay = dst >= nb
    which, inner_rows = _ranges(game.row_start[dst[relay]], game.row_start[dst[relay] + 1])
    which2, inner_entries = _ranges(m.indptr[inner_rows], m.indptr[inner_rows + 1])
    e_row = np.concatenate([row_of_entry[~relay], row_of_entry[relay][which][which2]])
    e_dst = np.concatenate([dst[~relay], m.indices[inner_entries].astype(np.int64)])
    if np.any(e_dst >= nb):
        raise InternalError("a Player-2 state leads to another Player-2 state")
    e_src = owner[e_row]
    in_blocks = e_src < nb
    e_row, e_src, e_dst = e_row[in_blocks], e_src[in_blocks], e_dst[in_blocks]
    label = game.choice_label[e_row]
    goal, collision = is_absorbing(world, space, p, status)
    active = ~(goal | collision)
    robot = active[e_src] & (t[e_src] == 0)
    mover = active[e_src] & (t[e_src] > 0)
    robot_update = _unique_function(np.stack([e_src[robot], label[robot], block_obs[e_dst[robot]], e_dst[robot]], 1))
    mover_update = _unique_function(np.stack([e_src[mover], block_obs[e_dst[mover]], e_dst[mover]], 1))
    sets = result.sets
    dec = np.flatnonzero(result.decision_row)
    d_block, d_action = owner[dec], game.choice_label[dec]
    return ShieldTables(
        observations=observations, block_observation=block_obs.astype(np.int64),
        initial_memory=int(game.initial),
        decisions=np.stack([d_block, d_action], 1).astype(np.int64),
        decision_allowed=sets.allowed[dec], decision_strategy=result.strategy_row[dec],
        decision_value=result.q_game[dec], decision_worst=sets.q_worst[dec],
        fallback=np.flatnonzero(sets.fallback[:nb]).astype(np.int64),
        robot_update=robot_update, mover_update=mover_update,
        movements=world.robot.actions, width=world.scenario.width, height=world.scenario.height,
        threshold=result.threshold, internal_threshold=sets.threshold, game_value=result.game_value,
        guaranteed=result.guaranteed, refinement=abstract.refinement.value,
    )


def _ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(i, j)``: every ``j`` in ``lo[i] .. hi[i] - 1``, for every ``i``."""
    counts = (hi - lo).astype(np.int64)
    i = np.repeat(np.arange(lo.size, dtype=np.int64), counts)
    j = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(lo, counts)
    return i, j


def _unique_function(rows: np.ndarray) -> np.ndarray:
    """Return the distinct rows ``(key..., value)``, checking that the key determines the value."""
    if rows.shape[0] == 0:
        return rows.astype(np.int64)
    rows = np.unique(rows.astype(np.int64), axis=0)
    keys = rows[:, :-1]
    if np.unique(keys, axis=0).shape[0] != keys.shape[0]:
        raise InternalError("the next block is not a function of the block, the movement and the observation")
    return rows


def build_shield_tables(path_or_scenario: Any, threshold: float, *, constants: Mapping[str, int | str] | None = None,
                        refinement: str | Refinement | None = None, history_cap: int | None = None,
                        tolerance: float = 1e-8, rule: str = "route", max_states: int | None = None):
    """Return the `symgame.shield_tables.ShieldTables` of a scenario file or `Scenario` (embedding the scenario).

    Raises `symgame.results.UnsupportedError` for a bad threshold, refinement or rule and
    `symgame.results.ModelTooLarge` when the game has more than ``max_states`` blocks.
    """
    import lang
    from symgame.explicit.explore import TooManyStates
    from symgame.explicit.game import build_abstract_game
    from symgame.world import build_world
    from symgame.world.cells import cell_tables

    scenario = (path_or_scenario if isinstance(path_or_scenario, Scenario)
                else lang.load_file(path_or_scenario, constants))
    if isinstance(refinement, str):
        try:
            refinement = Refinement(refinement)
        except ValueError:
            raise UnsupportedError(f"unknown refinement {refinement!r}, expected one of "
                                   f"{', '.join(r.value for r in Refinement)}") from None
    refinement = refinement or scenario.refinement or Refinement.ONE_STEP
    if not 0.0 <= threshold <= 1.0:
        raise UnsupportedError(f"threshold {threshold:g}: expected a probability in [0, 1]")
    if rule not in RULES:
        raise UnsupportedError(f"unknown shield rule {rule!r}, expected one of {', '.join(RULES)}")
    world = build_world(scenario)
    tables = cell_tables(world)
    cap = history_cap if history_cap is not None else scenario.history_cap
    try:
        abstract = build_abstract_game(world, tables, refinement, max_blocks=max_states,
                                       **({"history_cap": cap} if cap is not None else {}))
    except TooManyStates:
        raise ModelTooLarge(f"the {refinement.value} game has more than {max_states:,} blocks") from None
    result = compute_shield(abstract, world, threshold, tolerance, rule)
    out = shield_tables(abstract, world, result)
    out.scenario = lang.format_scenario(scenario)
    return out


__all__ = ["build_shield_tables", "ShieldResult", "ShieldSets", "compute_shield", "decision_rows", "shield_sets", "shield_tables"]
