"""MTBDD value iteration for ``P [ !bad U goal ]`` on a `SymbolicModel`, with its stopping rules.

docs/symbolic_solving.md, "Value iteration" (paper section 5, symbolic solving of the
abstract game, on the collapsed game form of `symgame.symbolic.model`; docs/semantics.md
section 3: goal wins over bad). The value is the least fixpoint of

    V(x) = 1                                          x goal
    V(x) = 0                                          x bad, not goal
    V(x) = max_a min_c sum_y P(x, a, c, y) V(y)       otherwise.

`solve_symbolic` mirrors `symgame.solving.solve_game` (Jacobi variant):

1. value-0 and value-1 states exactly, by the BDD fixpoints of
   `symgame.symbolic.qualitative`;
2. value iteration from 0 on the undecided states only, with V = 1 fixed on the
   almost-sure states: one sweep applies `symgame.symbolic.operator.SymbolicBellman`, and
   the iteration stops when two iterates agree within ``tolerance`` everywhere
   (``stopping="sup-norm"``, one `Cudd_EqualSupNorm` call), or when the remaining change
   extrapolated from the last sweeps' largest changes is below ``tolerance``
   (``stopping="extrapolated"``, the rule of `symgame.solving.solve_game`; the largest
   changes, a subtraction and a max abstraction each, are computed only when
   `Cudd_EqualSupNorm` says the rule could fire). As in the explicit engine the iterates
   increase to the least fixpoint, so they are lower bounds, but neither rule bounds the
   error;
3. an optimal memoryless strategy as a BDD over ``(x, a)``, with the explicit engine's
   tie-breaking by progress (`symgame.symbolic.strategy_choice.optimal_strategy`).

No engine calls it any more (they certify by `symgame.symbolic.interval_iteration`); the
tests compare it with the explicit engine.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from symgame.solving.numeric import Extrapolation
from symgame.symbolic.add import ADD, bdd_to_add
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.operator import SymbolicBellman
from symgame.symbolic.qualitative import (
    Function,
    GameView,
    SymbolicAttractor,
    SymbolicSolvingError,
    almost_sure_attractor,
    positive_attractor,
    stored_player2,
)
from symgame.symbolic.strategy_choice import optimal_strategy, pick_one_action

__all__ = [
    "DEFAULT_MAX_ITERATIONS",
    "STOPPING_RULES",
    "SymbolicSolution",
    "evaluate_chain",
    "solve_symbolic",
]

DEFAULT_MAX_ITERATIONS = 100_000
"""Sweep limit of `solve_symbolic` unless the caller gives one."""

STOPPING_RULES = ("sup-norm", "extrapolated")
"""Allowed ``stopping`` values of `solve_symbolic`."""

INF = math.inf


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
    # the explicit engine's layers for the strategy's witnesses (None for chains and MDPs)
    player2 = stored_player2(model, view)
    almost = almost_sure_attractor(view, positive.states, player2=player2)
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
        chosen = optimal_strategy(model, view, values, positive, almost, tolerance, player2)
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
