"""Player-1 strategies read off symbolic values, as BDDs over ``(x, a)``.

docs/symbolic_solving.md, "Strategy extraction" (`optimal_strategy`, `pick_one_action`,
`fix_player1`) and docs/certified.md, "The symbolic engine" (`guaranteeing_strategy`, the
strategy whose lower bound the certified interval vouches for): the rules of
`symgame.solving.strategy` read on the collapsed game form of `symgame.symbolic.model`
(paper section 5; docs/semantics.md section 4, memoryless strategies). Every rule is a
handful of BDD/ADD operations; `pick_one_action` makes a relation a function by keeping
the smallest action encoding of each state.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from symgame.solving.strategy import TIE_FACTOR
from symgame.symbolic.add import ADD, add_to_bdd, bdd_to_add
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.qualitative import Function, GameView, StoredPlayer2, SymbolicAttractor, attractor, pick_first

__all__ = ["action_values", "fix_player1", "guaranteeing_strategy", "near_best", "optimal_strategy", "pick_one_action"]

INF = math.inf


def action_values(model: SymbolicModel, view: GameView, values: ADD) -> ADD:
    """Return ``Q(x, a) = min_c sum_y P(x, a, c, y) values(y)``, ``-inf`` where a is disabled.

    Invalid choices are ``+inf`` before the min, so Player 2 only picks valid ones.
    """
    mgr = model.adds
    x, y = model.x_bits, model.y_bits
    # q(x,a,c) = sum_y P(x,a,c,y) V(y)
    q = (model.transitions * values.swap(x, y)).exist(y)
    # Q(x,a) = min_c q, over valid c only
    per_action = bdd_to_add(mgr, view.valid).ite(q, INF).min_abstract(model.c_bits)
    return bdd_to_add(mgr, view.enabled).ite(per_action, -INF)


def pick_one_action(bdd: Any, relation: Function, a_names: tuple[str, ...]) -> Function:
    """Return the sub-relation of ``relation(x, a)`` with the smallest ``a`` of each ``x``.

    Smallest means lexicographically smallest assignment to ``a_names`` in their order
    (``a_names[0]`` most significant). One pass down the bits: where some remaining action
    of ``x`` has the bit 0, the actions with bit 1 are dropped.
    """
    return pick_first(bdd, relation, a_names)


def near_best(model: SymbolicModel, bdd: Any, q: ADD, moves: Function, tolerance: float) -> Function:
    """Return the pairs of ``moves(x, a)`` whose ``q(x, a)`` is within ``tolerance`` of the best
    move of their ``x``.

    Among them the lowest encoding is taken afterwards (`pick_one_action`), as in the
    explicit rule: rounding noise between truly tied moves must not decide.
    """
    moves_add = bdd_to_add(model.adds, moves)
    # score = Q on moves, -inf elsewhere
    score = moves_add.ite(q, -INF)
    top = score.max_abstract(model.a_bits)
    return add_to_bdd(score.greater_equal(top - tolerance) * moves_add, bdd)


def optimal_strategy(
    model: SymbolicModel,
    view: GameView,
    values: ADD,
    positive: SymbolicAttractor,
    almost_sure: SymbolicAttractor,
    tolerance: float,
    player2: StoredPlayer2 | None = None,
) -> Function:
    """Return an optimal memoryless Player-1 strategy as a BDD over ``(x, a)``.

    The rules of `symgame.solving.strategy.optimal_strategies`, read on the collapsed
    form (the argument there carries over, with Player-2 states ``(x, a)``):

    * value-1 states (almost sure, not goal): a witness action of the almost-sure
      fixpoint's last round -- every choice stays almost sure and meets a lower layer;
    * other positive states: "optimal" actions have ``Q(x, a) >= best(x) - TIE_FACTOR *
      tolerance``; the attractor towards the almost-sure set in which Player 1 may only
      use optimal actions gives witnesses (every choice meets a lower layer), and the
      lowest witness within ``tolerance`` of the highest ``Q`` is taken (rounding noise
      between truly tied witnesses must not decide); a state missing from that attractor
      (possible only through rounding) falls back to its actions of maximal ``Q``;
    * value-0, goal and bad states: any action (nothing to gain).

    Among the remaining actions of a state the smallest encoding wins (`pick_one_action`).
    With ``player2`` (`symgame.symbolic.qualitative.stored_player2`; pass the same to the
    almost-sure attractor) the layers are those of the explicit engine's stored game, so
    both engines rank, and break ties, alike (docs/symbolic.md, "Ties"); without it one
    collapsed layer covers a Player-1 and a Player-2 layer.
    """
    mgr = model.adds
    bdd = view.bdd
    q = action_values(model, view, values)
    best = q.max_abstract(model.a_bits)
    enabled = bdd_to_add(mgr, view.enabled)
    slack = TIE_FACTOR * tolerance
    # opt(x,a) = enabled & Q(x,a) >= max_a' Q(x,a') - slack
    optimal = add_to_bdd(q.greater_equal(best - slack) * enabled, bdd)
    undecided = positive.states & ~almost_sure.states
    optimal_here = optimal & undecided
    if pick_one_action(bdd, optimal_here, view.a) == optimal_here:
        # one optimal action per undecided state: the rule below would pick exactly it
        # (a witness is an optimal action, and the fallback's maximal-Q action is the
        # only optimal one), so skip the attractor
        progress = optimal_here
    else:
        toward = attractor(view, almost_sure.states, blocked=~positive.states, allowed=optimal,
                           player2=player2)
        # among the progress moves the highest Q, ties within `tolerance`
        progress = near_best(model, bdd, q, toward.witness & undecided, tolerance)
        stuck = undecided & ~toward.states
        progress |= add_to_bdd(q.greater_equal(best) * enabled, bdd) & stuck
    rest = (view.reachable & ~positive.states) | view.goal | view.fail
    choice = almost_sure.witness | progress | (view.enabled & rest)
    return pick_one_action(bdd, choice, view.a)


def fix_player1(model: SymbolicModel, strategy: Function) -> SymbolicModel:
    """Return ``model`` with Player 1 restricted to the actions of ``strategy(x, a)``.

    The action bits stay; only ``valid`` and ``transitions`` shrink. With a strategy that
    is a function, an MDP becomes a chain (evaluate it with `evaluate_chain`) and a game
    a model in which only Player 2 still chooses.
    """
    mgr = model.adds
    # every other field as it is, except the encoding and the choice representatives
    return dataclasses.replace(model, valid=model.valid & strategy,
                               transitions=model.transitions * bdd_to_add(mgr, strategy),
                               encoding=None, choice_reps=None)


def guaranteeing_strategy(
    model: SymbolicModel,
    view: GameView,
    lower: ADD,
    positive: SymbolicAttractor,
    almost_sure: SymbolicAttractor,
    tolerance: float,
    rounding: float,
    player2: StoredPlayer2 | None = None,
) -> Function | None:
    """Return a Player-1 strategy (BDD over ``(x, a)``) that guarantees ``lower`` from every
    state, or None if this rule finds none.

    ``lower`` is a lower bound of the values as an ADD over x, with the ``view`` and the
    attractors it was computed on (the certified game passes a
    `symgame.symbolic.interval_iteration.SymbolicInterval`'s fields, as the explicit rule
    takes an interval solution's arrays).

    The rule of `symgame.solving.strategy.guaranteeing_strategy` on the collapsed form: with
    ``L`` the lower ADD, *safe* actions have ``Q_L(x, a) = min_c sum_y P L >= L(x) -
    rounding``; the attractor towards the value-1 states in which Player 1 uses safe actions
    only (any Player-2 choice) must hold every undecided state with ``L > 0``, and each such
    state plays a witness action of that attractor (it enters a lower layer), the lowest
    encoding among those within ``tolerance`` of the best safe witness. ``L`` is then a
    submartingale along every play and no bottom SCC keeps ``L > 0`` outside goal, so the
    strategy reaches goal with probability at least ``L`` (the argument there). Value-1
    states play the almost-sure witness, the others any action. ``player2``: as in
    `optimal_strategy`.
    """
    mgr = model.adds
    bdd = view.bdd
    q = action_values(model, view, lower)
    enabled = bdd_to_add(mgr, view.enabled)
    # safe(x, a) = enabled & Q_L(x, a) >= L(x) - rounding
    safe = add_to_bdd(q.greater_equal(lower - rounding) * enabled, bdd)
    toward = attractor(view, almost_sure.states, blocked=~positive.states, allowed=safe, player2=player2)
    undecided = positive.states & ~almost_sure.states
    # needed(x) = undecided & L(x) > 0 (goal is almost sure already)
    needed = undecided & add_to_bdd(lower.greater(0.0), bdd)
    if needed & ~toward.states != bdd.false:
        return None
    # among the safe progress moves the highest Q_L, ties within `tolerance`
    progress = near_best(model, bdd, q, toward.witness & undecided, tolerance)
    # states the attractor did not reach have L = 0: any action guarantees that
    rest = (view.reachable & ~positive.states) | view.goal | view.fail | (undecided & ~toward.states)
    choice = almost_sure.witness | progress | (view.enabled & rest)
    return pick_one_action(bdd, choice, view.a)
