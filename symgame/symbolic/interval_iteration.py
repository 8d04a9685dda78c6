"""Certified bounds of ``P [ !bad U goal ]`` by MTBDD interval iteration: a lower and an upper ADD.

docs/certified.md, "The symbolic engine", and docs/symbolic_solving.md, "Interval
iteration": the method of `symgame.solving.interval` (paper section 5, on the collapsed game
form of `symgame.symbolic.model`) with Jacobi sweeps of
`symgame.symbolic.operator.SymbolicBellman`. `certify_chain` iterates a chain from 0 and
from 1; `interval_symbolic` serves every kind: a game in which no play can stay undecided
forever (`can_stay`) iterates its upper ADD by its own operator, the others by the MDP
against Player 2's reply to the lower iterate (`player2_reply`) with the deflation of end
components (`SymbolicDeflation`). Both bounds are sound throughout, and widened outwards by
the float64 allowance of `symgame.solving.interval.ROUNDING_SLACK`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

from symgame.progress import iteration_ticker
from symgame.symbolic.add import ADD, add_to_bdd, bdd_to_add
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.operator import SymbolicBellman, choice_representatives
from symgame.symbolic.qualitative import (
    Function,
    GameView,
    SymbolicAttractor,
    SymbolicSolvingError,
    StoredPlayer2,
    almost_sure_attractor,
    positive_attractor,
    stored_player2,
)
from symgame.symbolic.strategy_choice import pick_one_action
from symgame.symbolic.value_iteration import DEFAULT_MAX_ITERATIONS

__all__ = [
    "ChainInterval",
    "SymbolicDeflation",
    "SymbolicInterval",
    "certify_chain",
    "interval_symbolic",
    "player2_reply",
]

INF = math.inf

REPLY_EVERY = 8
"""A stalled upper ADD whose Player-2 reply did not change looks for a new one this many sweeps later."""

GAME_WINDOW = 32
"""A game's own upper ADD counts as stalled when the gap at the initial state did not halve in this
many sweeps (it then converges to a greater fixpoint than the value, or too slowly)."""


@dataclass(frozen=True, eq=False)
class ChainInterval:
    """Certified bounds of a chain's ``P [ !bad U goal ]`` at its initial states (`certify_chain`).

    ``lower <= value <= upper`` (the minimum over the initial states, as
    `SymbolicSolution.initial_value`); ``lower_values`` is the lower ADD over the x bits.
    """

    lower: float
    upper: float
    iterations: int
    lower_values: ADD
    seconds: float


def _precompute(model: SymbolicModel, view: GameView,
                player2: StoredPlayer2 | None = None) -> tuple[Any, Any, Any, Any, ADD, ADD]:
    """Return what every interval iteration computes first (docs/certified.md).

    ``(initial, positive, almost, undecided, one, at_initial)``: the reachable initial
    states, the positive and almost-sure attractors of the goal (BDD fixpoints), the
    undecided states ``positive & ~almost`` that are iterated, the ADD ``[almost]`` (value 1)
    and the ADD ``[initial]``. The almost-sure witnesses are layered by ``player2``
    (`stored_player2`, the explicit engine's Player-2 states; None: collapsed). Raises
    `SymbolicSolvingError` without a reachable initial state.
    """
    initial = model.initial & view.reachable
    if initial == model.bdd.false:
        raise SymbolicSolvingError("the model has no reachable initial state")
    positive = positive_attractor(view)
    almost = almost_sure_attractor(view, positive.states, player2=player2)
    undecided = positive.states & ~almost.states
    return (initial, positive, almost, undecided, bdd_to_add(model.adds, almost.states),
            bdd_to_add(model.adds, initial))


def can_stay(view: GameView, states: Function) -> bool:
    """Return whether some play can stay in ``states`` forever: an end component of the game
    with both players as one (choices ``(x, a, c)``) lies inside ``states``.

    The peeling of `symgame.symbolic.qualitative.end_components` alone: keep the choices of
    ``states`` whose successors all have a kept choice, until nothing changes; a nonempty
    rest holds an end component (its bottom components), an empty one none.
    """
    bdd = view.bdd
    choices = view.stays_in(states) & states
    while choices != bdd.false:
        alive = bdd.exist(view.a + view.c, choices)
        kept = choices & view.stays_in(alive)
        if kept == choices:
            return True
        choices = kept
    return False


def certify_chain(
    model: SymbolicModel, *, precision: float, max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> ChainInterval:
    """Return interval iteration on a chain with a lower and an upper ADD until they are
    ``precision`` apart at the initial states.

    As for explicit chains (`symgame.solving.interval`): after the BDD fixpoints no
    undecided state lies in a bottom SCC, so the Bellman operator has one fixpoint on the
    undecided states, and the iterates from 0 (``L``) and from 1 on the undecided states
    (``U``) both converge to it; every ``L <= value <= U``. The bounds are widened outwards
    by the same float64 rounding allowance as the explicit ones.
    """
    from symgame.solving.interval import ROUNDING_SLACK

    start = time.perf_counter()
    if not precision > 0:
        raise SymbolicSolvingError(f"precision must be > 0, got {precision}")
    view = GameView.of(model)
    single = pick_one_action(view.bdd, view.valid, view.a + view.c)
    if single != view.valid:
        raise SymbolicSolvingError("certify_chain needs at most one (action, choice) per state")
    mgr, bdd = model.adds, model.bdd
    initial, positive, almost, undecided, one, at_initial = _precompute(model, view)

    def initial_value(v: ADD) -> float:
        # min over the initial states of (1 on the almost-sure states) + v
        return at_initial.ite(one + v, INF).min_value()

    low = mgr.zero
    sweeps = 0
    if undecided == bdd.false:
        lo = hi = initial_value(low)
    else:
        system = SymbolicBellman.build(model, view, undecided, one)
        up = bdd_to_add(mgr, undecided)
        lo, hi = initial_value(low), initial_value(up)
        goal = max(precision - 2 * ROUNDING_SLACK, precision / 2)  # room for the widening
        ticker = iteration_ticker()
        while hi - lo > goal and sweeps < max_iterations:
            # L <- F(L) from 0, U <- F(U) from 1: both monotone, L <= value <= U throughout
            low, up = system.apply(low), system.apply(up)
            sweeps += 1
            lo, hi = initial_value(low), initial_value(up)
            if ticker is not None and ticker.due():
                ticker.report(sweeps, lo, hi)
    slack = ROUNDING_SLACK
    return ChainInterval(lower=max(lo - slack, 0.0), upper=min(hi + slack, 1.0), iterations=sweeps,
                         lower_values=one + low, seconds=time.perf_counter() - start)


@dataclass(frozen=True, eq=False)
class SymbolicDeflation:
    """Deflation of the MECs of a Player-1 view (an MDP, or a game against a fixed Player-2 reply).

    Per MEC ``C`` (`symgame.symbolic.qualitative.end_components`) its members as a 0/1 ADD over
    x and its exits, the enabled pairs ``(x, a)`` of ``C`` that are not among its own
    choices, as a 0/1 ADD over ``(x, a)``. `cap` gives, from the Q-values of one sweep,
    the bound ``max(0, max_{(t, a) exit of C} Q(t, a))`` on every state of ``C`` and
    ``+inf`` elsewhere: a play that never takes an exit stays in ``C`` without goal.
    """

    components: tuple[tuple[ADD, ADD], ...]
    members: Function

    @classmethod
    def of(cls, model: SymbolicModel, view: GameView, undecided: Function) -> SymbolicDeflation:
        """Return the deflation of the MECs inside ``undecided`` (one Player-2 choice per pair in ``view``)."""
        from symgame.symbolic.qualitative import end_components

        mgr, bdd = model.adds, view.bdd
        parts = []
        members = bdd.false
        for ec in end_components(view, undecided):
            # exits(x, a) = C(x) & enabled(x, a) & ~\E c: staying(x, a, c)
            exits = ec.states & view.enabled & ~bdd.exist(view.c, ec.staying)
            parts.append((bdd_to_add(mgr, ec.states), bdd_to_add(mgr, exits)))
            members |= ec.states
        return cls(components=tuple(parts), members=members)

    def cap(self, q: ADD) -> ADD | None:
        """Return the deflation bound from the Q-values ``q(x, a)`` of the current upper iterate
        (None without MECs)."""
        if not self.components:
            return None
        mgr = q.manager
        bound = mgr.constant(INF)
        for members, exits in self.components:
            # e_C = max over the exits (t, a) of C of Q(t, a); -inf without exit (value 0)
            best = exits.ite(q, -INF).max_value()
            # bound(x) = max(0, e_C) on C
            bound = members.ite(max(best, 0.0), bound)
        return bound


def player2_reply(model: SymbolicModel, view: GameView, values: ADD) -> SymbolicModel:
    """Return ``model`` with Player 2 fixed to the first choice minimising ``sum_y P(x, a, c, y) values(y)``.

    ``values`` is an ADD over x (e.g. the lower iterate, 1 on the almost-sure states). Only
    choices of ``model.choice_reps`` are taken when it keeps a choice of every pair (the same
    value). The result has one valid choice per enabled pair: Player 1's MDP against this
    memoryless reply, whose value bounds the game's from above.
    """
    mgr, bdd = model.adds, view.bdd
    candidates = view.valid & choice_representatives(model, view, view.valid, view.enabled)
    # q(x,a,c) = sum_y P(x,a,c,y) V(y)
    q = (model.transitions * values.swap(model.x_bits, model.y_bits)).exist(model.y_bits)
    # only candidate choices compete: +inf elsewhere
    masked = bdd_to_add(mgr, candidates).ite(q, INF)
    # argmin(x,a,c) = candidate & q(x,a,c) <= min_c' q(x,a,c')
    argmin = add_to_bdd(masked.less_equal(masked.min_abstract(model.c_bits)), bdd) & candidates
    reply = pick_one_action(bdd, argmin, view.c)
    # the relation and its parts stay as they are: the solver meets them with `valid` only
    return dataclasses.replace(model, valid=model.valid & reply,
                               transitions=model.transitions * bdd_to_add(mgr, reply), choice_reps=None)


@dataclass(frozen=True, eq=False)
class SymbolicInterval:
    """Certified bounds of ``P [ !bad U goal ]`` by symbolic interval iteration (`interval_symbolic`).

    ``lower <= value <= upper`` at the initial states (the minimum over them, as
    `SymbolicSolution.initial_value`), widened outwards by the float64 allowance of
    `symgame.solving.interval.ROUNDING_SLACK`; ``lower_values`` and ``upper_values`` are the
    lower and upper ADDs over x (exact 1 on the almost-sure states, 0 outside the positive
    ones). ``lower_sweeps`` / ``upper_sweeps`` count the Jacobi sweeps of each iterate
    (``upper_sweeps`` over the game's own operator and all Player-2 replies, ``replies``,
    0 when the game's own upper ADD met ``L``); ``end_components`` the MECs deflated (over
    all replies).
    """

    lower: float
    upper: float
    lower_values: ADD
    upper_values: ADD
    lower_sweeps: int
    upper_sweeps: int
    replies: int
    end_components: int
    converged: bool
    stopping_rule: str
    positive: SymbolicAttractor
    almost_sure: SymbolicAttractor
    view: GameView
    statistics: dict[str, int | float] = field(default_factory=dict)
    seconds: float = 0.0
    player2: StoredPlayer2 | None = None
    """The stored Player-2 states the witnesses were layered by (`stored_player2`; None: collapsed)."""

    @property
    def gap(self) -> float:
        """Return ``upper - lower`` at the initial states."""
        return self.upper - self.lower


def interval_symbolic(
    model: SymbolicModel, *, precision: float, max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> SymbolicInterval:
    """Return interval iteration with a lower and an upper ADD until they are ``precision`` apart
    at the initial states (or ``max_iterations`` lower sweeps).

    The method of `symgame.solving.interval` with Jacobi sweeps of `SymbolicBellman`:

    * ``L`` from 0 on the undecided states (value 0 and 1 decided by the BDD fixpoints),
      ``L <- F(L)``, increasing to the value;
    * ``U`` from 1 on the undecided states. In a game in which no play can stay among them
      forever (`can_stay` false: the operator has one fixpoint there) ``U`` iterates the
      game's own operator, ``U <- F(U)`` (sound: ``U >= value`` is kept by every sweep), in
      step with ``L`` from the first sweep on. Elsewhere, and should that ``U`` converge
      too slowly (the gap at the initial state did not halve in `GAME_WINDOW` sweeps; the
      least ``U`` is kept), ``U <- min(F'(U), cap)`` with ``F'`` the operator of Player 1's
      MDP against a Player-2 reply to ``L`` (`player2_reply`; the model itself for an MDP or
      chain) and ``cap`` the deflation of that MDP's MECs (`SymbolicDeflation`; a chain has
      none). Every such ``U`` bounds the value from above. In a game the reply is taken once
      ``L`` changes by at most ``precision`` in a sweep, and taken again from the improved
      ``L`` when ``U`` stalls (changes by at most ``precision / 4``) while the interval is
      still too wide; the least ``U`` is kept.
    """
    from symgame.solving.interval import ROUNDING_SLACK

    start = time.perf_counter()
    if not precision > 0:
        raise SymbolicSolvingError(f"precision must be > 0, got {precision}")
    if max_iterations < 0:
        raise SymbolicSolvingError(f"max_iterations must be >= 0, got {max_iterations}")
    mgr, bdd = model.adds, model.bdd
    view = GameView.of(model)
    # the explicit engine's layers for the strategy's witnesses (None for chains and MDPs)
    player2 = stored_player2(model, view)
    initial, positive, almost, undecided, one, at_initial = _precompute(model, view, player2)
    game = bool(model.c_bits) and model.kind == "game"
    chain = model.kind == "chain"

    def at_start(v: ADD) -> float:
        # min over the initial states of (1 on the almost-sure states) + v
        return at_initial.ite(one + v, INF).min_value()

    low = mgr.zero
    lower_sweeps = upper_sweeps = replies = n_mecs = 0
    stats: dict[str, int | float] = {"undecided_states": bdd.count(undecided, nvars=len(model.x_bits))}
    if undecided == bdd.false:
        lo = hi = at_start(low)
        up = low
        rule = "no undecided states: every value was decided exactly by graph analysis"
        converged = True
    else:
        system = SymbolicBellman.build(model, view, undecided, one)
        goal = max(precision - 2 * ROUNDING_SLACK, precision / 2)  # room for the final widening
        ticker = iteration_ticker()

        def upper_for(target: SymbolicModel) -> tuple[SymbolicBellman, SymbolicDeflation | None]:
            if chain:
                return system, None
            tview = GameView.of(target) if game else view
            operator = SymbolicBellman.build(target, tview, undecided, one) if game else system
            return operator, SymbolicDeflation.of(target, tview, undecided)

        start_up = bdd_to_add(mgr, undecided)  # U = 1 on the undecided states, 0 outside
        target: SymbolicModel | None = None
        upper_op: SymbolicBellman | None = None
        deflation: SymbolicDeflation | None = None
        # a game's U: "own" (where no play can stay undecided forever the operator has one
        # fixpoint there: U <- F(U) with the operator of L, U >= F(U) >= F(value) = value from
        # U = 1 on, sound throughout, no reply), "wait" (L alone until a sweep changes it by at
        # most `precision`: a reply to L = 0 would be arbitrary; then a reply to L), "reply"
        # (the MDP against the reply, deflated on its MECs)
        if game and not can_stay(view, undecided):
            mode, upper_op = "own", system
        else:
            if game:
                # a reply to L = 0 is arbitrary: let L find its shape first (|F(L) - L| <= precision)
                while lower_sweeps < max_iterations:
                    previous, low = low, system.apply(low)
                    lower_sweeps += 1
                    if low.equal_sup_norm(previous, precision):
                        break
                    if ticker is not None and ticker.due():
                        ticker.report(lower_sweeps, at_start(low), 1.0)
                replies = 1
            mode, target = "reply", player2_reply(model, view, one + low) if game else model
            upper_op, deflation = upper_for(target)
        next_reply = 0  # the upper sweep from which a stalled U may look for a new reply
        n_mecs = 0 if deflation is None else len(deflation.components)
        up, kept = start_up, None  # kept: the least upper iterate of earlier replies
        lo, hi = at_start(low), at_start(up)
        window_gap = hi - lo  # the gap GAME_WINDOW sweeps ago (the game's own U)
        while hi - lo > goal and lower_sweeps < max_iterations:
            # L <- F(L)
            previous, low = low, system.apply(low)
            lower_sweeps += 1
            if mode == "wait":
                if low.equal_sup_norm(previous, precision):
                    target = player2_reply(model, view, one + low)
                    upper_op, deflation = upper_for(target)
                    n_mecs += 0 if deflation is None else len(deflation.components)
                    replies += 1
                    mode = "reply"
                elif ticker is not None and ticker.due():
                    ticker.report(lower_sweeps, at_start(low), hi)
                continue
            # U <- max_a Q_U(x, a) with Q_U of the game (or of the reply's MDP, then deflated:
            # U(s) <- min(U(s), max(0, max_{(t,a) exit of MEC(s)} Q_U(t, a))))
            assert upper_op is not None
            q = upper_op.q_values(up)
            new = q.max_abstract(upper_op.a_bits)
            bound = None if deflation is None else deflation.cap(q)
            if bound is not None:
                new = new.minimum(bound)
            upper_sweeps += 1
            stalled = game and mode == "reply" and new.equal_sup_norm(up, precision / 4)
            up = new
            lo = at_start(low)
            hi = at_start(up if kept is None else up.minimum(kept))
            if ticker is not None and ticker.due():
                ticker.report(lower_sweeps, lo, hi)
            if mode == "own":
                # the game's own U stalls when the gap did not halve in GAME_WINDOW sweeps
                if upper_sweeps % GAME_WINDOW == 0:
                    if hi - lo > max(goal, window_gap / 2):
                        kept, up, mode = up, start_up, "wait"
                    window_gap = hi - lo
                continue
            if stalled and hi - lo > goal and upper_sweeps >= next_reply:
                # U has (nearly) reached the value of the MDP against this reply, still too
                # high: reply again to the improved L (every reply's U is sound; keep the least).
                # An unchanged reply keeps U; the reply is then looked at again REPLY_EVERY sweeps later
                again = player2_reply(model, view, one + low)
                if target is not None and again.valid == target.valid:
                    next_reply = upper_sweeps + REPLY_EVERY
                    continue
                target = again
                kept = up if kept is None else up.minimum(kept)
                upper_op, deflation = upper_for(target)
                n_mecs += 0 if deflation is None else len(deflation.components)
                replies += 1
                up = start_up
        if kept is not None:
            up = up.minimum(kept)
        if mode == "wait":  # L was not measured at the initial state while it ran alone
            lo = at_start(low)
        converged = hi - lo <= goal
        what = f"{lower_sweeps} lower sweeps, {upper_sweeps} upper sweeps"
        if game:
            what += (", the game's own upper ADD" if not replies
                     else f", {replies} Player-2 repl{'y' if replies == 1 else 'ies'}")
        if not chain:
            what += f", {n_mecs} end components deflated"
        if converged:
            rule = (f"interval iteration (MTBDD): stopped when upper - lower = {hi - lo:.3g} <= {precision:g} "
                    f"at the initial state ({what}); both bounds are sound")
        else:
            rule = (f"not converged: upper - lower = {hi - lo:.3g} > {precision:g} at the initial state after "
                    f"{what} (the limit); both bounds are still sound")
        stats["lower_value_nodes"] = low.dag_size()
        stats["upper_value_nodes"] = up.dag_size()
    slack = ROUNDING_SLACK
    lower, upper = max(lo - slack, 0.0), min(hi + slack, 1.0)
    return SymbolicInterval(
        lower=lower, upper=upper, lower_values=one + low, upper_values=one + up,
        lower_sweeps=lower_sweeps, upper_sweeps=upper_sweeps, replies=replies, end_components=n_mecs,
        converged=upper - lower <= precision, stopping_rule=rule, positive=positive, almost_sure=almost,
        view=view, statistics=stats, seconds=time.perf_counter() - start,
        player2=player2)
