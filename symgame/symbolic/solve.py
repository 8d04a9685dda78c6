"""MTBDD value iteration for ``P [ !bad U goal ]`` on a `SymbolicModel`, and strategies.

Paper section 5 (symbolic solving of the abstract game) on the collapsed game form of
`symgame.symbolic.model` (paper section 2, Definition "Probabilistic Game"; docs/semantics.md
section 3: goal wins over bad). The value is the least fixpoint of

    V(x) = 1                                          x goal
    V(x) = 0                                          x bad, not goal
    V(x) = max_a min_c sum_y P(x, a, c, y) V(y)       otherwise.

`solve_symbolic` mirrors `symgame.solving.solve_game` (Jacobi variant):

1. value-0 and value-1 states exactly, by the BDD fixpoints of
   `symgame.symbolic.qualitative`;
2. value iteration from 0 on the undecided states only, with V = 1 fixed on the
   almost-sure states: one sweep is a handful of CUDD calls per piece of the operator
   (rename, multiply, sum over y, then min over c, max over a; `SymbolicBellman` splits
   the operator so that each intermediate ADD stays small, without changing the iterates
   by a single bit), and the iteration stops when two iterates agree within ``tolerance``
   everywhere (``stopping="sup-norm"``, one `Cudd_EqualSupNorm` call), or when the
   remaining change extrapolated from the last sweeps' largest changes is below
   ``tolerance`` (``stopping="extrapolated"``, the rule of `symgame.solving.solve_game`;
   the largest changes, a subtraction and a max abstraction each, are computed only when
   `Cudd_EqualSupNorm` says the rule could fire). As in the explicit engine the iterates
   increase to the least fixpoint, so they are lower bounds, but neither rule bounds the
   error;
3. an optimal memoryless strategy as a BDD over ``(x, a)``, with the explicit engine's
   tie-breaking by progress (`optimal_strategy`).

Invalid (state, action, choice) triples never win a min or a max: they are masked with
``+inf`` before ``min_c`` and ``-inf`` before ``max_a`` (CUDD constants; no NaN can arise
because masked entries are only ever added to 0 or compared).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

from symgame.progress import iteration_ticker
from symgame.solving.certify import Certified, certify_rounds
from symgame.solving.numeric import Extrapolation
from symgame.solving.strategy import TIE_FACTOR
from symgame.symbolic.add import ADD, add_to_bdd, bdd_to_add
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.qualitative import (
    Function,
    GameView,
    SymbolicAttractor,
    SymbolicSolvingError,
    almost_sure_attractor,
    attractor,
    positive_attractor,
)

__all__ = [
    "DEFAULT_MAX_ITERATIONS",
    "STOPPING_RULES",
    "BellmanGroup",
    "BellmanPiece",
    "SymbolicBellman",
    "ChainInterval",
    "SymbolicSolution",
    "action_values",
    "certify_chain",
    "evaluate_chain",
    "fix_player1",
    "optimal_strategy",
    "pick_one_action",
    "solve_symbolic",
]

DEFAULT_MAX_ITERATIONS = 100_000
"""Sweep limit of `solve_symbolic` unless the caller gives one."""

STOPPING_RULES = ("sup-norm", "extrapolated")
"""Allowed ``stopping`` values of `solve_symbolic`."""

INF = math.inf

REPLY_EVERY = 8
"""A stalled upper ADD whose Player-2 reply did not change looks for a new one this many sweeps later."""


@dataclass(frozen=True, eq=False)
class SymbolicSolution:
    """The result of `solve_symbolic`.

    ``values`` is an ADD over the x bits: exactly 1 on ``almost_sure``, exactly 0 outside
    ``positive`` and outside ``reachable``, a lower approximation of the value elsewhere.
    ``initial_value`` is its minimum over the initial states. ``strategy`` is a BDD over
    ``(x, a)`` giving exactly one action to every reachable state that has one (None if
    not requested). ``positive`` and ``almost_sure`` carry their BFS layers and
    witnesses. ``statistics`` holds node counts (``*_nodes``), layer and round counts;
    ``timings`` the seconds per phase, ``seconds`` the total.
    """

    values: ADD
    initial_value: float
    iterations: int
    converged: bool
    stopping_rule: str
    strategy: Function | None
    positive: SymbolicAttractor
    almost_sure: SymbolicAttractor
    statistics: dict[str, int | float] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def positive_states(self) -> Function:
        """Return the BDD of the states with positive value."""
        return self.positive.states

    @property
    def almost_sure_states(self) -> Function:
        """Return the BDD of the states with value 1."""
        return self.almost_sure.states


@dataclass(frozen=True, eq=False)
class BellmanPiece:
    """One part of the transition relation, prepared for the product with ``V(y)``.

    Next-state bits fall into three kinds on the part: *constant* (``fixed`` maps their x
    bit to the value at which ``V`` is cofactored), *copied* (equal to their x bit, so
    ``V`` reads the x bit) and *free* (``to_next`` swaps their x and y bits, and
    ``free_cube`` sums them out). ``transitions`` is ``P`` on the part over ``x``, ``a``,
    the group's ``c`` and the free y bits only; the constant and copied bits are summed out
    of it, exactly, because only one of their branches is nonzero. Then on the part

        sum_y P(x, a, c, y) V(y) = sum_free transitions * V|fixed(swapped on free bits).
    """

    transitions: ADD
    fixed: dict[int, bool]
    to_next: dict[int, int]
    free_cube: ADD

    def key(self) -> tuple[Any, ...]:
        """Return what determines the renamed ``V`` (pieces with equal keys share it)."""
        return (tuple(sorted(self.fixed.items())), tuple(sorted(self.to_next.items())))


@dataclass(frozen=True, eq=False)
class BellmanGroup:
    """The pieces of either the single-choice or the multi-choice Player-2 states.

    ``offset`` is added to the summed pieces; ``c_bits`` are minimised over afterwards
    (empty for the single-choice group, whose choice bits are summed out of the pieces).
    """

    pieces: tuple[BellmanPiece, ...]
    offset: ADD
    c_bits: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class SymbolicBellman:
    """The Bellman operator on the undecided states ``U``, as ADDs.

    For ``V`` over the x bits and zero outside ``U``, with ``P`` restricted to valid
    triples and ``x, y in U``, and ``b(x, a, c) = sum_y P(x, a, c, y) [y almost sure]``::

        V'(x) = max_a min_c (sum_y P(x, a, c, y) V(y) + b(x, a, c))

    on ``U`` (0 elsewhere). Invalid choices are ``+inf`` before ``min_c`` and disabled
    actions ``-inf`` before ``max_a``. The ADDs are split so that each intermediate stays
    small, without changing a single floating-point operation on a nonzero term:

    * Player-2 states ``(x, a)`` with one valid choice (visible movers, chains, MDPs, ...)
      form the ``single`` group: the choice bits are summed out of ``P`` (one nonzero
      term), so neither the product nor ``min_c`` sees them. The others form the ``multi``
      group. ``Q = min(Q_single, Q_multi)``, each ``+inf`` on the other's pairs.
    * Player 2 keeps only ``model.choice_reps`` (one choice per distinct distribution,
      identical sums, so ``min_c`` is unchanged), which moves more pairs into ``single``.
    * Each group is split by the model's relation parts (``model.parts``, e.g. R's turn
      and each mover's turn, disjoint on ``(x, a, c)``) into `BellmanPiece` s: next-state
      bits that are constant or copied from ``x`` on a part are dropped from its product.

    Sums over ``y`` run over the same nonzero terms in the same (level) order as one
    ``exist`` over the whole ``P * V(y)``: the dropped bits only ever add 0. ``info``
    counts what the split found: the relation parts used, the multi-choice pairs and the
    valid choices left out as non-representatives.
    """

    groups: tuple[BellmanGroup, ...]
    a_bits: tuple[int, ...]
    info: dict[str, int]

    @classmethod
    def build(
        cls, model: SymbolicModel, view: GameView, undecided: Function, one: ADD
    ) -> SymbolicBellman:
        """Return the operator on ``undecided`` with V = 1 on the 0/1 ADD ``one``."""
        mgr = model.adds
        bdd = view.bdd
        x, y = model.x_bits, model.y_bits
        # P restricted to valid triples (the model promises it; masking is cheap)
        p = model.transitions * bdd_to_add(mgr, view.valid)
        # b(x,a,c) = sum_y P(x,a,c,y) * one(y)
        b = (p * one.swap(x, y)).exist(y)
        valid = view.valid & undecided
        enabled = view.enabled & undecided
        reps = _choice_reps(model, view, valid, enabled)
        valid = valid & reps
        # (x, a) with two or more valid choices: some valid choice is not the first one
        first = pick_one_action(bdd, valid, view.c)
        multi_pairs = bdd.exist(view.c, valid & ~first)
        single = valid & ~multi_pairs
        multi = valid & multi_pairs
        edges = view.edges & valid & bdd.let(view.to_next, undecided)
        parts = _relation_parts(model, view, edges)
        inside = bdd_to_add(mgr, undecided)
        # every group: +inf on the enabled pairs it does not hold (their value comes from the
        # other group; for the multi group also its invalid choices), -inf on disabled
        # actions, 0 outside U
        masks = bdd_to_add(mgr, enabled).ite(INF, inside.ite(-INF, 0.0))
        groups = []
        if single != bdd.false:
            single_pairs = bdd_to_add(mgr, bdd.exist(view.c, single))
            # exactly one term per pair in the sum over c
            b_single = (b * bdd_to_add(mgr, single)).exist(model.c_bits)
            offset = single_pairs.ite(b_single, masks)
            pieces = _pieces(model, view, p, edges & single, parts, sum_choices=True)
            groups.append(BellmanGroup(pieces, offset, ()))
        if multi != bdd.false:
            offset = bdd_to_add(mgr, multi).ite(b, masks)
            pieces = _pieces(model, view, p, edges & multi, parts, sum_choices=False)
            groups.append(BellmanGroup(pieces, offset, model.c_bits))
        info = {
            "relation_parts": len(parts),
            "multi_choice_pairs": int(bdd.count(multi_pairs & enabled, nvars=len(x) + len(view.a)))
            if multi != bdd.false else 0,
            "dropped_choices": int(bdd.count(view.valid & undecided & ~reps,
                                             nvars=len(x) + len(view.a) + len(view.c))),
        }
        return cls(groups=tuple(groups), a_bits=model.a_bits, info=info)

    @property
    def transition_nodes(self) -> int:
        """Return the summed DAG sizes of the pieces' transition ADDs."""
        return sum(piece.transitions.dag_size() for g in self.groups for piece in g.pieces)

    @property
    def offset_nodes(self) -> int:
        """Return the summed DAG sizes of the groups' offsets."""
        return sum(g.offset.dag_size() for g in self.groups)

    def apply(self, v: ADD) -> ADD:
        """Return one Jacobi sweep from ``v`` (an ADD over the x bits, zero outside U)."""
        q = self.q_values(v)
        if q is None:  # no undecided state
            return v.manager.zero
        # V(x) = max_a Q(x,a): -inf (disabled) never wins
        return q.max_abstract(self.a_bits)

    def q_values(self, v: ADD) -> ADD | None:
        """Return ``Q(x, a) = min_c (sum_y P(x, a, c, y) v(y) + b(x, a, c))`` on U (``-inf`` on disabled
        actions, 0 outside U), or None without undecided pairs; `apply` is its max over ``a``."""
        renamed: dict[tuple[Any, ...], ADD] = {}
        best: ADD | None = None
        for group in self.groups:
            q: ADD | None = None
            for piece in group.pieces:
                key = piece.key()
                if key not in renamed:
                    fixed = v.cofactor(piece.fixed) if piece.fixed else v
                    renamed[key] = fixed.permute(piece.to_next)
                # q(x,a,c) = sum_y P(x,a,c,y) V(y), on this piece's part
                term = (piece.transitions * renamed[key]).exist(piece.free_cube)
                q = term if q is None else q + term
            # Q(x,a) = min_c (q + offset): +inf never wins, b adds the almost-sure part
            # (no pieces: every successor of the group lies outside U, q = 0)
            value = group.offset if q is None else q + group.offset
            value = value.min_abstract(group.c_bits)
            best = value if best is None else best.minimum(value)
        return best


def _choice_reps(model: SymbolicModel, view: GameView, valid: Function, enabled: Function) -> Function:
    """Return ``model.choice_reps`` if it keeps a choice of every enabled pair, else true."""
    bdd = view.bdd
    reps = getattr(model, "choice_reps", None)
    if reps is None:
        return bdd.true
    # a representative set that drops every choice of a pair would change the value
    if bdd.exist(view.c, valid & reps) != enabled:
        return bdd.true
    return reps


def _relation_parts(model: SymbolicModel, view: GameView, edges: Function) -> list[Function]:
    """Return the model's relation parts on ``edges``, or ``[edges]``.

    The parts (``model.parts``: BDD, probability) are used only if they cover
    ``edges`` and are disjoint on ``(x, a, c)``, so that every sum over ``y`` stays within
    one part.
    """
    bdd = view.bdd
    raw = model.parts
    if not raw:
        return [edges]
    parts = [rel & edges for rel, _ in raw]
    parts = [part for part in parts if part != bdd.false]
    covered = bdd.false
    seen = bdd.false
    for part in parts:
        domain = bdd.exist(view.y, part)
        if domain & seen != bdd.false:
            return [edges]
        seen |= domain
        covered |= part
    if covered != edges:
        return [edges]
    return parts


def _pieces(
    model: SymbolicModel,
    view: GameView,
    p: ADD,
    edges: Function,
    parts: list[Function],
    sum_choices: bool,
) -> tuple[BellmanPiece, ...]:
    """Return the `BellmanPiece` s of ``P`` on ``edges``, one per nonempty part."""
    mgr = model.adds
    bdd = view.bdd
    pieces = []
    for part in parts:
        rel = part & edges
        if rel == bdd.false:
            continue
        t = p * bdd_to_add(mgr, rel)
        if sum_choices:
            t = t.exist(model.c_bits)  # one valid choice per pair: one nonzero term
        fixed: dict[int, bool] = {}
        dropped: list[int] = []
        free: list[tuple[int, int]] = []
        for xi, yi, xn, yn in zip(model.x_bits, model.y_bits, view.x, view.y):
            cur, nxt = bdd.var(xn), bdd.var(yn)
            if rel & ~nxt == bdd.false or rel & nxt == bdd.false:
                # y_i constant on the part: read V at that value of x_i
                fixed[xi] = (rel & ~nxt) == bdd.false
                dropped.append(yi)
            elif rel & ((cur & ~nxt) | (~cur & nxt)) == bdd.false:
                dropped.append(yi)  # y_i = x_i on the part: V keeps reading x_i
            else:
                free.append((xi, yi))
        if dropped:
            t = t.exist(dropped)  # one nonzero branch per dropped bit: exact
        pieces.append(BellmanPiece(
            transitions=t,
            fixed=fixed,
            # x <-> y on the free bits, as one Cudd_addPermute
            to_next={**dict(free), **{yi: xi for xi, yi in free}},
            free_cube=mgr.cube([yi for _, yi in free]),
        ))
    return tuple(pieces)


def solve_symbolic(
    model: SymbolicModel,
    *,
    tolerance: float = 1e-8,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    strategy: bool = True,
    stopping: str = "extrapolated",
) -> SymbolicSolution:
    """Return the values of ``P [ !bad U goal ]`` and an optimal Player-1 strategy.

    Works for every kind (``"game"``, ``"mdp"``, ``"chain"``): without c or a bits the
    abstractions over them are the identity. Jacobi iteration from 0 on the undecided
    states until the ``stopping`` rule (module docstring) fires with the absolute
    ``tolerance``, or ``max_iterations`` sweeps. ``strategy=False`` skips the strategy.
    """
    start = time.perf_counter()
    if not tolerance > 0:
        raise SymbolicSolvingError(f"tolerance must be > 0, got {tolerance}")
    if max_iterations < 0:
        raise SymbolicSolvingError(f"max_iterations must be >= 0, got {max_iterations}")
    if stopping not in STOPPING_RULES:
        raise SymbolicSolvingError(
            f"unknown stopping rule {stopping!r}, allowed are {STOPPING_RULES}"
        )
    mgr = model.adds
    bdd = model.bdd
    view = GameView.of(model)
    initial = model.initial & view.reachable
    if initial == bdd.false:
        raise SymbolicSolvingError("the model has no reachable initial state")
    t_view = time.perf_counter()
    positive = positive_attractor(view)
    almost = almost_sure_attractor(view, positive.states)
    undecided = positive.states & ~almost.states
    t_qualitative = time.perf_counter()
    one = bdd_to_add(mgr, almost.states)
    stats: dict[str, int | float] = {
        "transition_nodes": model.transitions.dag_size(),
        "positive_nodes": positive.states.dag_size,
        "almost_sure_nodes": almost.states.dag_size,
        "positive_layers": positive.n_layers,
        "almost_sure_layers": almost.n_layers,
        "almost_sure_rounds": almost.outer_iterations,
        "undecided_states": bdd.count(undecided, nvars=len(model.x_bits)),
    }
    iterations, converged = 0, True
    v = mgr.zero
    if undecided == bdd.false:
        rule = "no undecided states: every value was decided exactly by graph analysis"
        t_setup = t_iterate = time.perf_counter()
    else:
        system = SymbolicBellman.build(model, view, undecided, one)
        stats["undecided_transition_nodes"] = system.transition_nodes
        stats["offset_nodes"] = system.offset_nodes
        stats.update(system.info)
        t_setup = time.perf_counter()
        v, iterations, converged, change, peak = _iterate(
            system, v, tolerance, max_iterations, stopping
        )
        t_iterate = time.perf_counter()
        stats["peak_value_nodes"] = peak
        what = ("the largest change between two sweeps" if stopping == "sup-norm" else
                "the remaining change, extrapolated geometrically from the last sweeps,")
        if converged:
            rule = (f"stopped after {iterations} sweeps when {what} was {change:.3g} < "
                    f"{tolerance:g} (absolute); values are lower bounds, the change is not a "
                    "sound bound on their error")
        else:
            rule = (f"not converged: after sweep {iterations} (the limit) {what} was "
                    f"{change:.3g} >= {tolerance:g} (absolute); values are lower bounds")
    values = one + v
    stats["value_nodes"] = values.dag_size()
    stats["value_leaves"] = values.count_leaves()
    initial_value = bdd_to_add(mgr, initial).ite(values, INF).min_value()
    chosen = None
    if strategy:
        chosen = optimal_strategy(model, view, values, positive, almost, tolerance)
        stats["strategy_nodes"] = chosen.dag_size
    end = time.perf_counter()
    if iterations:
        stats["seconds_per_iteration"] = (t_iterate - t_setup) / iterations
    return SymbolicSolution(
        values=values,
        initial_value=initial_value,
        iterations=iterations,
        converged=converged,
        stopping_rule=rule,
        strategy=chosen,
        positive=positive,
        almost_sure=almost,
        statistics=stats,
        timings={
            "view": t_view - start,
            "qualitative": t_qualitative - t_view,
            "setup": t_setup - t_qualitative,
            "iteration": t_iterate - t_setup,
            "strategy": end - t_iterate,
        },
        seconds=end - start,
    )


def _iterate(
    system: SymbolicBellman, v: ADD, tolerance: float, max_iterations: int, stopping: str
) -> tuple[ADD, int, bool, float, int]:
    """Return ``(v, sweeps, converged, change, peak nodes)`` of Jacobi iteration from ``v``.

    ``change`` is the last sweep's largest change (``"sup-norm"``) or the extrapolated
    remaining change (``"extrapolated"``).
    """
    peak = v.dag_size()
    previous = v
    changes = _Changes(Extrapolation(tolerance).window + 1)
    for sweep in range(1, max_iterations + 1):
        previous, v = v, system.apply(v)
        peak = max(peak, v.dag_size())
        # |V_new - V_old| < tolerance everywhere: one Cudd_EqualSupNorm, which stops at
        # the first point where it fails
        close = v.equal_sup_norm(previous, tolerance)
        if stopping == "sup-norm":
            if close:
                return v, sweep, True, _largest_change(v, previous), peak
            continue
        changes.record(v, previous)
        # a change >= tolerance never stops the extrapolated rule (its estimate is at
        # least the change): the largest changes are only computed when it might stop
        if close:
            estimator, done = changes.replay(tolerance)
            if done:
                return v, sweep, True, float(estimator.estimate), peak
    if max_iterations == 0:
        return v, 0, False, INF, peak
    if stopping == "sup-norm":
        return v, max_iterations, False, _largest_change(v, previous), peak
    return v, max_iterations, False, float(changes.replay(tolerance)[0].estimate), peak


def _largest_change(v: ADD, previous: ADD) -> float:
    """Return ``max |v - previous|``."""
    return (v - previous).abs().max_value()


class _Changes:
    """The last sweeps' iterates, with their largest changes computed on demand.

    `Extrapolation` looks only at the last ``window + 1`` changes (``window`` ratios), so
    a fresh estimator fed with those reaches the same decision and estimate as one fed
    with every sweep (`test_lazy_extrapolated_stopping_matches_the_rule_on_every_sweep`
    fails if `Extrapolation` starts looking further back).
    """

    def __init__(self, keep: int) -> None:
        self.keep = keep
        self.iterates: list[tuple[ADD, ADD]] = []
        self.known: list[float | None] = []

    def record(self, v: ADD, previous: ADD) -> None:
        """Remember the sweep from ``previous`` to ``v``."""
        self.iterates.append((v, previous))
        self.known.append(None)
        del self.iterates[:-self.keep], self.known[:-self.keep]

    def replay(self, tolerance: float) -> tuple[Extrapolation, bool]:
        """Return an `Extrapolation` fed with the recorded sweeps, and its last ``done``."""
        estimator = Extrapolation(tolerance)
        done = False
        for k, (v, previous) in enumerate(self.iterates):
            change = self.known[k]
            if change is None:
                change = self.known[k] = _largest_change(v, previous)
            done = estimator.done(change)
        return estimator, done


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
    for name in a_names:
        bit = bdd.var(name)
        # zero(x) = \E a: relation(x, a) & ~bit  (earlier bits are already unique per x)
        zero = bdd.exist(a_names, relation & ~bit)
        relation &= ~bit | ~zero
    return relation


def optimal_strategy(
    model: SymbolicModel,
    view: GameView,
    values: ADD,
    positive: SymbolicAttractor,
    almost_sure: SymbolicAttractor,
    tolerance: float,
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
    Layers differ from the explicit engine's (one collapsed layer is a Player-1 and a
    Player-2 layer there), so the two engines may pick different, equally optimal actions.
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
        toward = attractor(view, almost_sure.states, blocked=~positive.states, allowed=optimal)
        moves = toward.witness & undecided
        # among progress moves the highest Q: score = Q on moves, -inf elsewhere
        moves_add = bdd_to_add(mgr, moves)
        score = moves_add.ite(q, -INF)
        top = score.max_abstract(model.a_bits)
        # the lowest of the moves within `tolerance` of the best (as the explicit rule):
        # rounding noise between truly tied moves must not decide
        progress = add_to_bdd(score.greater_equal(top - tolerance) * moves_add, bdd)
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
    return SymbolicModel(
        bdd=model.bdd,
        adds=mgr,
        x_bits=model.x_bits,
        y_bits=model.y_bits,
        a_bits=model.a_bits,
        c_bits=model.c_bits,
        reachable=model.reachable,
        initial=model.initial,
        goal=model.goal,
        bad=model.bad,
        valid=model.valid & strategy,
        transitions=model.transitions * bdd_to_add(mgr, strategy),
        absorbing=model.absorbing,
        kind=model.kind,
        x_vars=model.x_vars,
        a_vars=model.a_vars,
        c_vars=model.c_vars,
        relation=model.relation,
        parts=model.parts,
        layers=model.layers,
    )


def evaluate_chain(
    model: SymbolicModel,
    *,
    tolerance: float = 1e-8,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> SymbolicSolution:
    """Return ``P [ !bad U goal ]`` of a model in which nobody chooses.

    Accepts a ``"chain"`` and any model whose reachable states each have at most one
    valid ``(a, c)`` (e.g. `fix_player1` of an MDP); the same code path as
    `solve_symbolic`.
    """
    view = GameView.of(model)
    single = pick_one_action(view.bdd, view.valid, view.a + view.c)
    if single != view.valid:
        extra = view.bdd.pick(view.valid & ~single)
        raise SymbolicSolvingError(
            f"evaluate_chain needs at most one (action, choice) per state; the valid "
            f"triple {extra} is a second one"
        )
    return solve_symbolic(model, tolerance=tolerance, max_iterations=max_iterations)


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


def _precompute(model: SymbolicModel, view: GameView) -> tuple[Any, Any, Any, Any, ADD, ADD]:
    """Return what every interval iteration computes first (docs/certified.md).

    ``(initial, positive, almost, undecided, one, at_initial)``: the reachable initial
    states, the positive and almost-sure attractors of the goal (BDD fixpoints), the
    undecided states ``positive & ~almost`` that are iterated, the ADD ``[almost]`` (value 1)
    and the ADD ``[initial]``. Raises `SymbolicSolvingError` without a reachable initial state.
    """
    initial = model.initial & view.reachable
    if initial == model.bdd.false:
        raise SymbolicSolvingError("the model has no reachable initial state")
    positive = positive_attractor(view)
    almost = almost_sure_attractor(view, positive.states)
    undecided = positive.states & ~almost.states
    return (initial, positive, almost, undecided, bdd_to_add(model.adds, almost.states),
            bdd_to_add(model.adds, initial))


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


# ---------------------------------------------------------------------------------------------
# Interval iteration for games and MDPs: a lower and an upper ADD (symgame.solving.interval)
# ---------------------------------------------------------------------------------------------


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
    candidates = view.valid & _choice_reps(model, view, view.valid, view.enabled)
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
    (``upper_sweeps`` over all Player-2 replies, ``replies``); ``end_components`` the MECs
    deflated (over all replies).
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
    * ``U`` from 1 on the undecided states, ``U <- min(F'(U), cap)`` with ``F'`` the operator
      of Player 1's MDP against a Player-2 reply to ``L`` (`player2_reply`; the model itself
      for an MDP or chain) and ``cap`` the deflation of that MDP's MECs
      (`SymbolicDeflation`; a chain has none). Every such ``U`` bounds the value from above.
      In a game the reply is taken once ``L`` changes by at most ``precision`` in a sweep,
      and taken again from the improved ``L`` when ``U`` stalls (changes by at most
      ``precision / 4``) while the interval is still too wide; the least ``U`` is kept.
    """
    from symgame.solving.interval import ROUNDING_SLACK

    start = time.perf_counter()
    if not precision > 0:
        raise SymbolicSolvingError(f"precision must be > 0, got {precision}")
    if max_iterations < 0:
        raise SymbolicSolvingError(f"max_iterations must be >= 0, got {max_iterations}")
    mgr, bdd = model.adds, model.bdd
    view = GameView.of(model)
    initial, positive, almost, undecided, one, at_initial = _precompute(model, view)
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
        if game:
            # a reply to L = 0 is arbitrary: let L find its shape first (|F(L) - L| <= precision)
            while lower_sweeps < max_iterations:
                previous, low = low, system.apply(low)
                lower_sweeps += 1
                if low.equal_sup_norm(previous, precision):
                    break
                if ticker is not None and ticker.due():
                    ticker.report(lower_sweeps, at_start(low), 1.0)

        def upper_for(target: SymbolicModel) -> tuple[SymbolicBellman, SymbolicDeflation | None]:
            if chain:
                return system, None
            tview = GameView.of(target) if game else view
            operator = SymbolicBellman.build(target, tview, undecided, one) if game else system
            return operator, SymbolicDeflation.of(target, tview, undecided)

        start_up = bdd_to_add(mgr, undecided)  # U = 1 on the undecided states, 0 outside
        target = player2_reply(model, view, one + low) if game else model
        upper_op, deflation = upper_for(target)
        next_reply = 0  # the upper sweep from which a stalled U may look for a new reply
        replies = 1 if game else 0
        n_mecs = 0 if deflation is None else len(deflation.components)
        up, kept = start_up, None  # kept: the least upper iterate of earlier replies
        lo, hi = at_start(low), at_start(up)
        while hi - lo > goal and lower_sweeps < max_iterations:
            # L <- F(L)
            low = system.apply(low)
            lower_sweeps += 1
            # U <- max_a Q_U(x, a) with Q_U of the reply's MDP, then deflated:
            # U(s) <- min(U(s), max(0, max_{(t,a) exit of MEC(s)} Q_U(t, a)))
            q = upper_op.q_values(up)
            new = q.max_abstract(upper_op.a_bits)
            bound = None if deflation is None else deflation.cap(q)
            if bound is not None:
                new = new.minimum(bound)
            upper_sweeps += 1
            stalled = game and new.equal_sup_norm(up, precision / 4)
            up = new
            lo = at_start(low)
            hi = at_start(up if kept is None else up.minimum(kept))
            if ticker is not None and ticker.due():
                ticker.report(lower_sweeps, lo, hi)
            if stalled and hi - lo > goal and upper_sweeps >= next_reply:
                # U has (nearly) reached the value of the MDP against this reply, still too
                # high: reply again to the improved L (every reply's U is sound; keep the least).
                # An unchanged reply keeps U; the reply is then looked at again REPLY_EVERY sweeps later
                again = player2_reply(model, view, one + low)
                if again.valid == target.valid:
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
        converged = hi - lo <= goal
        what = f"{lower_sweeps} lower sweeps, {upper_sweeps} upper sweeps"
        if game:
            what += f", {replies} Player-2 repl{'y' if replies == 1 else 'ies'}"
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
        view=view, statistics=stats, seconds=time.perf_counter() - start)


def guaranteeing_strategy(
    model: SymbolicModel, run: SymbolicInterval, tolerance: float, rounding: float,
) -> Function | None:
    """Return a Player-1 strategy (BDD over ``(x, a)``) that guarantees ``run.lower_values`` from
    every state, or None if this rule finds none.

    The rule of `symgame.solving.strategy.guaranteeing_strategy` on the collapsed form: with
    ``L`` the lower ADD, *safe* actions have ``Q_L(x, a) = min_c sum_y P L >= L(x) -
    rounding``; the attractor towards the value-1 states in which Player 1 uses safe actions
    only (any Player-2 choice) must hold every undecided state with ``L > 0``, and each such
    state plays a witness action of that attractor (it enters a lower layer), the lowest
    encoding among those within ``tolerance`` of the best safe witness. ``L`` is then a
    submartingale along every play and no bottom SCC keeps ``L > 0`` outside goal, so the
    strategy reaches goal with probability at least ``L`` (the argument there). Value-1
    states play the almost-sure witness, the others any action.
    """
    mgr = model.adds
    view = run.view
    bdd = view.bdd
    lower = run.lower_values
    positive, almost = run.positive, run.almost_sure
    q = action_values(model, view, lower)
    enabled = bdd_to_add(mgr, view.enabled)
    # safe(x, a) = enabled & Q_L(x, a) >= L(x) - rounding
    safe = add_to_bdd(q.greater_equal(lower - rounding) * enabled, bdd)
    toward = attractor(view, almost.states, blocked=~positive.states, allowed=safe)
    undecided = positive.states & ~almost.states
    # needed(x) = undecided & L(x) > 0 (goal is almost sure already)
    needed = undecided & add_to_bdd(lower.greater(0.0), bdd)
    if needed & ~toward.states != bdd.false:
        return None
    moves = toward.witness & undecided
    moves_add = bdd_to_add(mgr, moves)
    # among the safe progress moves the highest Q_L, ties within `tolerance`
    score = moves_add.ite(q, -INF)
    top = score.max_abstract(model.a_bits)
    progress = add_to_bdd(score.greater_equal(top - tolerance) * moves_add, bdd)
    # states the attractor did not reach have L = 0: any action guarantees that
    rest = (view.reachable & ~positive.states) | view.goal | view.fail | (undecided & ~toward.states)
    choice = almost.witness | progress | (view.enabled & rest)
    return pick_one_action(bdd, choice, view.a)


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
        guarantee=lambda run, eps: guaranteeing_strategy(model, run, eps, ROUNDING_PER_SWEEP),
        tie=lambda run, eps: optimal_strategy(model, run.view, run.lower_values, run.positive, run.almost_sure, eps),
        evaluate=lambda tie: interval_symbolic(fix_player1(model, tie), precision=precision / 2,
                                               max_iterations=max_iterations))
